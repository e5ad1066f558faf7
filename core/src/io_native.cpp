// Exact readers for OBJ, OFF and PLY (see io_native.hpp for why they exist).
#include "io_native.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

#include "safehull/error.hpp"

namespace safehull::detail {

namespace {

bool space(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f';
}

// Whitespace-separated tokens of one line or of a whole text.
class Tokens {
 public:
  explicit Tokens(std::string_view text) : text_(text) {}
  bool next(std::string_view& token) {
    while (pos_ < text_.size() && (space(text_[pos_]) || text_[pos_] == '\n')) ++pos_;
    if (pos_ >= text_.size()) return false;
    const std::size_t begin = pos_;
    while (pos_ < text_.size() && !space(text_[pos_]) && text_[pos_] != '\n') ++pos_;
    token = text_.substr(begin, pos_ - begin);
    return true;
  }

 private:
  std::string_view text_;
  std::size_t pos_ = 0;
};

// Non-empty lines, cut at `comment` (none when '\0') and trimmed, with their line numbers.
class Lines {
 public:
  Lines(std::string_view text, char comment) : text_(text), comment_(comment) {}
  bool next(std::string_view& line) {
    while (pos_ < text_.size()) {
      std::size_t end = text_.find('\n', pos_);
      if (end == std::string_view::npos) end = text_.size();
      line = text_.substr(pos_, end - pos_);
      pos_ = end + 1;
      ++number_;
      const std::size_t cut = comment_ ? line.find(comment_) : std::string_view::npos;
      if (cut != std::string_view::npos) line = line.substr(0, cut);
      while (!line.empty() && space(line.front())) line.remove_prefix(1);
      while (!line.empty() && space(line.back())) line.remove_suffix(1);
      if (!line.empty()) return true;
    }
    return false;
  }
  std::string where() const { return " (line " + std::to_string(number_) + ")"; }

 private:
  std::string_view text_;
  char comment_;
  std::size_t pos_ = 0;
  std::size_t number_ = 0;
};

// std::from_chars: locale-independent and correctly rounded; accepts "nan" and "inf", which
// load_mesh then rejects with a clear message.
template <typename T>
bool parse(std::string_view token, T& value) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  const auto result = std::from_chars(token.data(), token.data() + token.size(), value);
  return result.ec == std::errc() && result.ptr == token.data() + token.size();
}

bool parse_point(Tokens& tokens, Vec3& p) {
  std::string_view t;
  for (int k = 0; k < 3; ++k)
    if (!tokens.next(t) || !parse(t, p[k])) return false;
  return true;
}

void check_indices(const std::string& path, const char* format, const Mesh& mesh) {
  const int n = static_cast<int>(mesh.vertices.size());
  for (const Triangle& t : mesh.triangles)
    for (int v : t)
      if (v < 0 || v >= n)
        throw Error(path, std::string("malformed ") + format + ": face index " + std::to_string(v) +
                              " out of range (" + std::to_string(n) + " vertices)");
}

bool little_endian_host() {
  const std::uint16_t probe = 1;
  unsigned char first;
  std::memcpy(&first, &probe, 1);
  return first == 1;
}

template <typename T>
T load_le(const char* p) {
  char b[sizeof(T)];
  std::memcpy(b, p, sizeof(T));
  if (!little_endian_host()) std::reverse(b, b + sizeof(T));
  T v;
  std::memcpy(&v, b, sizeof(T));
  return v;
}

// Polygon (c0, c1, ..., cn-1) as the fan (c0, ci, ci+1): exact for convex polygons, which is
// what OFF and PLY writers produce; points and segments give nothing.
void add_fan(const std::vector<int>& corners, Mesh& mesh) {
  for (std::size_t i = 2; i < corners.size(); ++i)
    mesh.triangles.push_back({corners[0], corners[i - 1], corners[i]});
}

}  // namespace

bool read_obj(const std::string& path, std::string_view text, Mesh& mesh) {
  Lines lines(text, '#');
  std::string_view line, keyword, t;
  while (lines.next(line)) {
    if (line.back() == '\\') return false;  // continuation lines
    Tokens tokens(line);
    tokens.next(keyword);
    if (keyword == "v") {
      Vec3 p;
      if (!parse_point(tokens, p)) throw Error(path, "malformed OBJ vertex" + lines.where());
      mesh.vertices.push_back(p);
    } else if (keyword == "f") {
      Triangle tri;
      int k = 0;
      for (; tokens.next(t); ++k) {
        if (k >= 3) return false;  // polygon: assimp triangulates concave ones properly
        long long index = 0;
        if (!parse(t.substr(0, t.find('/')), index) || index == 0)
          throw Error(path, "malformed OBJ face" + lines.where());
        const long long n = static_cast<long long>(mesh.vertices.size());
        index = index < 0 ? n + index : index - 1;
        if (index < 0 || index > std::numeric_limits<int>::max())
          throw Error(path, "malformed OBJ: face index out of range" + lines.where());
        tri[k] = static_cast<int>(index);
      }
      if (k == 3) mesh.triangles.push_back(tri);  // one or two corners: a point or a segment
    } else if (keyword != "vn" && keyword != "vt" && keyword != "o" && keyword != "g" &&
               keyword != "s" && keyword != "usemtl" && keyword != "mtllib" && keyword != "l" &&
               keyword != "p") {
      return false;
    }
  }
  check_indices(path, "OBJ", mesh);
  return true;
}

void read_off(const std::string& path, std::string_view text, Mesh& mesh) {
  Lines lines(text, '#');
  std::string_view line, t;
  auto fail = [&](const std::string& what) {
    throw Error(path, "malformed OFF: " + what + lines.where());
  };
  if (!lines.next(line)) throw Error(path, "empty OFF file");
  Tokens header(line);
  header.next(t);
  // [ST][C][N][4][n]OFF: colours, normals and texture coordinates follow the position and are
  // skipped; 4OFF (homogeneous) and nOFF (any dimension) are not 3D positions.
  const bool off = t.size() >= 3 && t.substr(t.size() - 3) == "OFF";
  if (!off) fail("no OFF header");
  if (t.find('4') != std::string_view::npos || t.find('n') != std::string_view::npos)
    throw Error(path, "unsupported OFF variant '" + std::string(t) + "'");
  std::string_view counts;
  if (!header.next(counts)) {
    if (!lines.next(line)) fail("no counts");
    header = Tokens(line);
    header.next(counts);
  }
  if (counts == "BINARY") throw Error(path, "binary OFF is not supported");
  std::size_t nv = 0, nf = 0;
  if (!parse(counts, nv) || !header.next(t) || !parse(t, nf)) fail("bad counts");
  if (nv > text.size() || nf > text.size()) fail("counts larger than the file");
  mesh.vertices.resize(nv);
  for (Vec3& p : mesh.vertices) {
    if (!lines.next(line)) fail("fewer vertices than announced");
    Tokens tokens(line);
    if (!parse_point(tokens, p)) fail("bad vertex");
  }
  std::vector<int> corners;
  for (std::size_t f = 0; f < nf; ++f) {
    if (!lines.next(line)) fail("fewer faces than announced");
    Tokens tokens(line);
    std::size_t n = 0;
    if (!tokens.next(t) || !parse(t, n) || n > line.size()) fail("bad face");
    corners.resize(n);
    for (int& c : corners)
      if (!tokens.next(t) || !parse(t, c)) fail("bad face");
    add_fan(corners, mesh);
  }
  check_indices(path, "OFF", mesh);
}

// ---------------------------------------------------------------------------------------------
// STL

void read_stl(const std::string& path, std::string_view text, Mesh& mesh) {
  // Binary or ASCII is decided by the size (84 + 50 n bytes), never by the first bytes: binary
  // files whose 80-byte header starts with "solid" are common.
  const std::uint32_t n = text.size() >= 84 ? load_le<std::uint32_t>(text.data() + 80) : 0;
  const std::uint64_t binary_size = 84 + 50 * static_cast<std::uint64_t>(n);
  std::size_t first = 0;
  while (first < text.size() && (space(text[first]) || text[first] == '\n')) ++first;
  const bool ascii_magic = text.substr(first, 5) == "solid";
  if (text.size() >= 84 &&
      (text.size() == binary_size || (!ascii_magic && text.size() > binary_size))) {
    // Trailing bytes after the triangles (seen in the wild) are ignored.
    if (n > static_cast<std::uint32_t>(std::numeric_limits<int>::max() / 3))
      throw Error(path, "too many triangles");
    mesh.vertices.reserve(3 * static_cast<std::size_t>(n));
    for (std::uint32_t t = 0; t < n; ++t) {
      const char* record = text.data() + 84 + 50 * static_cast<std::size_t>(t);
      const int base = static_cast<int>(mesh.vertices.size());
      for (int k = 0; k < 3; ++k) {
        const char* xyz = record + 12 + 12 * k;  // after the normal
        mesh.vertices.emplace_back(load_le<float>(xyz), load_le<float>(xyz + 4),
                                   load_le<float>(xyz + 8));
      }
      mesh.triangles.push_back({base, base + 1, base + 2});
    }
    return;
  }
  if (!ascii_magic) {
    if (text.size() >= 84 && text.size() < binary_size)
      throw Error(path, "truncated binary STL (" + std::to_string(n) + " triangles announced, " +
                            std::to_string(text.size()) + " bytes)");
    throw Error(path, "not an STL file (neither 84 + 50 n bytes nor ASCII 'solid')");
  }
  // ASCII: the vertices of each facet's loop; loops with more than three form a fan.
  Lines lines(text, '\0');
  std::string_view line, keyword, t;
  std::vector<int> loop;
  bool in_facet = false;
  while (lines.next(line)) {
    Tokens tokens(line);
    tokens.next(keyword);
    if (keyword == "facet") {
      if (in_facet) throw Error(path, "malformed ASCII STL: facet inside a facet" + lines.where());
      in_facet = true;
      loop.clear();
    } else if (keyword == "vertex") {
      Vec3 p;
      if (!in_facet || !parse_point(tokens, p))
        throw Error(path, "malformed ASCII STL vertex" + lines.where());
      loop.push_back(static_cast<int>(mesh.vertices.size()));
      mesh.vertices.push_back(p);
    } else if (keyword == "endfacet") {
      if (!in_facet)
        throw Error(path, "malformed ASCII STL: endfacet outside a facet" + lines.where());
      in_facet = false;
      add_fan(loop, mesh);
    } else if (keyword != "solid" && keyword != "endsolid" && keyword != "outer" &&
               keyword != "endloop") {
      throw Error(path,
                  "malformed ASCII STL: unexpected '" + std::string(keyword) + "'" + lines.where());
    }
  }
  if (in_facet) throw Error(path, "malformed ASCII STL: truncated facet");
}

// ---------------------------------------------------------------------------------------------
// PLY

namespace {

enum class PlyType { none, i8, u8, i16, u16, i32, u32, f32, f64 };

PlyType ply_type(std::string_view name) {
  if (name == "char" || name == "int8") return PlyType::i8;
  if (name == "uchar" || name == "uint8") return PlyType::u8;
  if (name == "short" || name == "int16") return PlyType::i16;
  if (name == "ushort" || name == "uint16") return PlyType::u16;
  if (name == "int" || name == "int32") return PlyType::i32;
  if (name == "uint" || name == "uint32") return PlyType::u32;
  if (name == "float" || name == "float32") return PlyType::f32;
  if (name == "double" || name == "float64") return PlyType::f64;
  return PlyType::none;
}

std::size_t ply_size(PlyType type) {
  switch (type) {
    case PlyType::i8:
    case PlyType::u8:
      return 1;
    case PlyType::i16:
    case PlyType::u16:
      return 2;
    case PlyType::i32:
    case PlyType::u32:
    case PlyType::f32:
      return 4;
    case PlyType::f64:
      return 8;
    default:
      return 0;
  }
}

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::none;
  PlyType count_type = PlyType::none;  // not none for lists
};

struct PlyElement {
  std::string name;
  std::size_t count = 0;
  std::vector<PlyProperty> properties;
};

// Values of a PLY body, ASCII or binary, one at a time.
class PlyBody {
 public:
  PlyBody(std::string_view body, int format) : body_(body), tokens_(body), format_(format) {}

  bool read(PlyType type, double& value) {
    if (format_ == 0) {
      std::string_view t;
      return tokens_.next(t) && parse(t, value);
    }
    const std::size_t size = ply_size(type);
    if (size > body_.size() - pos_) return false;
    unsigned char b[8];
    std::memcpy(b, body_.data() + pos_, size);
    pos_ += size;
    if ((format_ == 1) != little_endian_host()) std::reverse(b, b + size);
    switch (type) {
      case PlyType::i8:
        value = static_cast<signed char>(b[0]);
        break;
      case PlyType::u8:
        value = b[0];
        break;
      case PlyType::i16:
        value = load<std::int16_t>(b);
        break;
      case PlyType::u16:
        value = load<std::uint16_t>(b);
        break;
      case PlyType::i32:
        value = load<std::int32_t>(b);
        break;
      case PlyType::u32:
        value = load<std::uint32_t>(b);
        break;
      case PlyType::f32:
        value = load<float>(b);
        break;
      case PlyType::f64:
        value = load<double>(b);
        break;
      default:
        return false;
    }
    return true;
  }
  // An upper bound on the number of values left (each takes a byte, or two characters).
  std::size_t remaining() const { return format_ == 0 ? body_.size() : body_.size() - pos_; }

 private:
  template <typename T>
  static T load(const unsigned char* b) {
    T v;
    std::memcpy(&v, b, sizeof v);
    return v;
  }
  std::string_view body_;
  Tokens tokens_;
  int format_;  // 0 ascii, 1 little-endian, 2 big-endian
  std::size_t pos_ = 0;
};

bool integral_index(double value) {
  return value >= 0 && value <= std::numeric_limits<int>::max() && value == std::floor(value);
}

std::vector<PlyElement> read_ply_header(const std::string& path, std::string_view header,
                                        int& format) {
  auto fail = [&](const std::string& what) { throw Error(path, "malformed PLY header: " + what); };
  std::vector<PlyElement> elements;
  Lines lines(header, '\0');
  std::string_view line;
  lines.next(line);  // "ply"
  format = -1;
  while (lines.next(line)) {
    Tokens tokens(line);
    std::string_view keyword, a, b, c, d;
    tokens.next(keyword);
    if (keyword == "format") {
      tokens.next(a);
      format = a == "ascii"                  ? 0
               : a == "binary_little_endian" ? 1
               : a == "binary_big_endian"    ? 2
                                             : -1;
      if (format < 0) fail("unknown format '" + std::string(a) + "'");
    } else if (keyword == "element") {
      PlyElement e;
      if (!tokens.next(a) || !tokens.next(b) || !parse(b, e.count)) fail("bad element");
      e.name = std::string(a);
      elements.push_back(e);
    } else if (keyword == "property") {
      if (elements.empty() || !tokens.next(a) || !tokens.next(b)) fail("bad property");
      PlyProperty p;
      if (a == "list") {
        if (!tokens.next(c) || !tokens.next(d)) fail("bad list property");
        p.count_type = ply_type(b);
        p.type = ply_type(c);
        p.name = std::string(d);
        if (p.count_type == PlyType::none || p.type == PlyType::none) fail("unknown list type");
      } else {
        p.type = ply_type(a);
        p.name = std::string(b);
        if (p.type == PlyType::none) fail("unknown type '" + std::string(a) + "'");
      }
      elements.back().properties.push_back(p);
    } else if (keyword != "comment" && keyword != "obj_info") {
      fail("unknown keyword '" + std::string(keyword) + "'");
    }
  }
  if (format < 0) fail("no format line");
  return elements;
}

}  // namespace

void read_ply(const std::string& path, std::string_view text, Mesh& mesh) {
  if (text.empty()) throw Error(path, "empty PLY file");
  if (text.substr(0, 4) != "ply\n" && text.substr(0, 5) != "ply\r\n")
    throw Error(path, "not a PLY file (no 'ply' magic line)");
  const std::size_t end = text.find("\nend_header");
  const std::size_t body = end == std::string_view::npos ? end : text.find('\n', end + 1);
  if (body == std::string_view::npos) throw Error(path, "malformed PLY: no end_header line");
  int format = -1;
  const std::vector<PlyElement> elements = read_ply_header(path, text.substr(0, end), format);
  auto fail = [&](const std::string& what) { throw Error(path, "malformed PLY: " + what); };

  PlyBody values(text.substr(body + 1), format);
  std::vector<int> corners;
  for (const PlyElement& e : elements) {
    if (!e.properties.empty() && e.count > values.remaining())
      fail("element '" + e.name + "' larger than the file");
    const bool vertex = e.name == "vertex";
    const bool face = e.name == "face", strips = e.name == "tristrips";
    int axis[3] = {-1, -1, -1}, list = -1;
    for (std::size_t i = 0; i < e.properties.size(); ++i) {
      const PlyProperty& p = e.properties[i];
      const bool scalar = p.count_type == PlyType::none;
      if (vertex && scalar && (p.name == "x" || p.name == "y" || p.name == "z"))
        axis[p.name[0] - 'x'] = static_cast<int>(i);
      if ((face || strips) && !scalar && (p.name == "vertex_indices" || p.name == "vertex_index"))
        list = static_cast<int>(i);
    }
    if (vertex && (axis[0] < 0 || axis[1] < 0 || axis[2] < 0)) fail("vertex without x, y, z");
    if (vertex) mesh.vertices.reserve(e.count);
    for (std::size_t n = 0; n < e.count; ++n) {
      Vec3 p = Vec3::Zero();
      for (std::size_t i = 0; i < e.properties.size(); ++i) {
        const PlyProperty& prop = e.properties[i];
        const bool wanted = static_cast<int>(i) == list;
        double value = 0.0;
        if (prop.count_type == PlyType::none) {
          if (!values.read(prop.type, value)) fail("truncated or bad value in '" + e.name + "'");
          for (int k = 0; k < 3; ++k)
            if (axis[k] == static_cast<int>(i)) p[k] = value;
          continue;
        }
        double count = 0.0;
        if (!values.read(prop.count_type, count) || !integral_index(count) ||
            count > values.remaining())
          fail("bad list length in '" + e.name + "'");
        corners.clear();
        for (std::size_t k = 0; k < static_cast<std::size_t>(count); ++k) {
          if (!values.read(prop.type, value)) fail("truncated list in '" + e.name + "'");
          if (!wanted) continue;
          if (strips && value < 0) {  // -1 ends a strip
            corners.push_back(-1);
            continue;
          }
          if (!integral_index(value)) fail("bad vertex index in '" + e.name + "'");
          corners.push_back(static_cast<int>(value));
        }
        if (wanted && face) add_fan(corners, mesh);
        if (wanted && strips) {
          // Strip triangles alternate orientation; repeated corners stitch strips together.
          std::size_t start = 0;
          for (std::size_t k = 0; k < corners.size(); ++k) {
            if (corners[k] < 0) {
              start = k + 1;
              continue;
            }
            if (k < start + 2) continue;
            const int a = corners[k - 2], b = corners[k - 1], c = corners[k];
            if (a == b || b == c || a == c) continue;
            if ((k - start) % 2 == 0)
              mesh.triangles.push_back({a, b, c});
            else
              mesh.triangles.push_back({b, a, c});
          }
        }
      }
      if (vertex) mesh.vertices.push_back(p);
    }
  }
  check_indices(path, "PLY", mesh);
}

}  // namespace safehull::detail
