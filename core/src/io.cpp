// Mesh files in and out. Loading goes through assimp (every format a robot description ships);
// saving writes the four formats safehull emits itself, byte-for-byte deterministic.
#include "safehull/io.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <assimp/config.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <algorithm>
#include <assimp/Importer.hpp>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <string_view>
#include <utility>
#include <vector>

#include "safehull/error.hpp"

namespace safehull {

namespace fs = std::filesystem;

static std::string lower_extension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

// ---------------------------------------------------------------------------------------------
// Loading through assimp

using Matrix4 = Eigen::Matrix4d;

static Matrix4 to_eigen(const aiMatrix4x4& m) {
  Matrix4 r;
  r << m.a1, m.a2, m.a3, m.a4, m.b1, m.b2, m.b3, m.b4, m.c1, m.c2, m.c3, m.c4, m.d1, m.d2, m.d3,
      m.d4;
  return r;
}

// Appends the triangles of one mesh instance, baked through `transform`. Only vertices used by
// triangles are kept (in their order in the file), so the points and lines of mixed meshes do
// not widen the bounding box.
static void append_instance(const std::string& path, const aiMesh& in, const Matrix4& transform,
                            Mesh& out) {
  if (in.mNumFaces > 0 && !in.mVertices) throw Error(path, "mesh without vertex positions");
  std::vector<int> index(in.mNumVertices, -1);
  for (unsigned f = 0; f < in.mNumFaces; ++f) {
    const aiFace& face = in.mFaces[f];
    if (face.mNumIndices != 3) continue;  // points and lines (triangulation already ran)
    for (int k = 0; k < 3; ++k) {
      if (face.mIndices[k] >= in.mNumVertices) throw Error(path, "face index out of range");
      index[face.mIndices[k]] = 0;
    }
  }
  for (unsigned v = 0; v < in.mNumVertices; ++v) {
    if (index[v] < 0) continue;
    const aiVector3D& p = in.mVertices[v];
    const Eigen::Vector4d q = transform * Eigen::Vector4d(p.x, p.y, p.z, 1.0);
    index[v] = static_cast<int>(out.vertices.size());
    out.vertices.push_back(q.head<3>() / q.w());
  }
  for (unsigned f = 0; f < in.mNumFaces; ++f) {
    const aiFace& face = in.mFaces[f];
    if (face.mNumIndices == 3)
      out.triangles.push_back(
          {index[face.mIndices[0]], index[face.mIndices[1]], index[face.mIndices[2]]});
  }
}

static Mesh mesh_from_scene(const std::string& path, const aiScene& scene) {
  Mesh mesh;
  if (!scene.mRootNode) return mesh;
  // Depth-first in child order, so the triangle order is a function of the file alone. An
  // instanced mesh (a node reused under several parents) gives one copy per instance.
  std::vector<std::pair<const aiNode*, Matrix4>> stack{{scene.mRootNode, Matrix4::Identity()}};
  std::size_t visited = 0;
  while (!stack.empty()) {
    auto [node, parent] = stack.back();
    stack.pop_back();
    if (++visited > 10000000) throw Error(path, "node hierarchy too large");
    const Matrix4 global = parent * to_eigen(node->mTransformation);
    for (unsigned i = 0; i < node->mNumMeshes; ++i) {
      const unsigned m = node->mMeshes[i];
      if (m >= scene.mNumMeshes || !scene.mMeshes[m]) throw Error(path, "mesh index out of range");
      append_instance(path, *scene.mMeshes[m], global, mesh);
    }
    for (unsigned c = node->mNumChildren; c-- > 0;)
      if (node->mChildren[c]) stack.emplace_back(node->mChildren[c], global);
  }
  return mesh;
}

// ---------------------------------------------------------------------------------------------
// Exact readers for OBJ, OFF and PLY. assimp keeps coordinates as float: a double-precision file
// (safehull's own output among them) would come back moved by up to half a float ulp, and an
// enclosing mesh could then cut its input. These readers parse doubles, correctly rounded, for
// the triangle-only subset of each format; for anything else (polygons, free-form geometry,
// format variants, malformed files) they return false and assimp takes over.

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

// Lines without their comment (from `comment` on) and without surrounding blanks; empty lines
// are skipped.
class Lines {
 public:
  Lines(std::string_view text, char comment) : text_(text), comment_(comment) {}
  bool next(std::string_view& line) {
    while (pos_ < text_.size()) {
      std::size_t end = text_.find('\n', pos_);
      if (end == std::string_view::npos) end = text_.size();
      line = text_.substr(pos_, end - pos_);
      pos_ = end + 1;
      const std::size_t hash = line.find(comment_);
      if (hash != std::string_view::npos) line = line.substr(0, hash);
      while (!line.empty() && space(line.front())) line.remove_prefix(1);
      while (!line.empty() && space(line.back())) line.remove_suffix(1);
      if (!line.empty()) return true;
    }
    return false;
  }

 private:
  std::string_view text_;
  char comment_;
  std::size_t pos_ = 0;
};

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

bool indices_valid(const Mesh& mesh) {
  const int n = static_cast<int>(mesh.vertices.size());
  for (const Triangle& t : mesh.triangles)
    for (int v : t)
      if (v < 0 || v >= n) return false;
  return true;
}

bool read_obj(std::string_view text, Mesh& mesh) {
  Lines lines(text, '#');
  std::string_view line, keyword, t;
  while (lines.next(line)) {
    if (line.back() == '\\') return false;  // continuation lines
    Tokens tokens(line);
    tokens.next(keyword);
    if (keyword == "v") {
      Vec3 p;
      if (!parse_point(tokens, p)) return false;
      mesh.vertices.push_back(p);
    } else if (keyword == "f") {
      Triangle tri;
      int k = 0;
      for (; tokens.next(t); ++k) {
        long long index = 0;
        if (k >= 3 || !parse(t.substr(0, t.find('/')), index) || index == 0) return false;
        const long long n = static_cast<long long>(mesh.vertices.size());
        index = index < 0 ? n + index : index - 1;
        if (index < 0 || index > std::numeric_limits<int>::max()) return false;
        tri[k] = static_cast<int>(index);
      }
      if (k == 3) mesh.triangles.push_back(tri);  // faces of one or two vertices are points
    } else if (keyword != "vn" && keyword != "vt" && keyword != "o" && keyword != "g" &&
               keyword != "s" && keyword != "usemtl" && keyword != "mtllib" && keyword != "l" &&
               keyword != "p") {
      return false;
    }
  }
  return indices_valid(mesh);
}

bool read_off(std::string_view text, Mesh& mesh) {
  Lines lines(text, '#');
  std::string_view line, t;
  if (!lines.next(line)) return false;
  Tokens header(line);
  if (!header.next(t) || t != "OFF") return false;  // COFF, NOFF, 4OFF, binary OFF: assimp's
  std::size_t nv = 0, nf = 0;
  if (!header.next(t)) {
    if (!lines.next(line)) return false;
    header = Tokens(line);
    if (!header.next(t)) return false;
  }
  if (!parse(t, nv) || !header.next(t) || !parse(t, nf)) return false;
  if (nv > text.size() || nf > text.size()) return false;
  mesh.vertices.resize(nv);
  for (Vec3& p : mesh.vertices) {
    if (!lines.next(line)) return false;
    Tokens tokens(line);
    if (!parse_point(tokens, p)) return false;
  }
  for (std::size_t f = 0; f < nf; ++f) {
    if (!lines.next(line)) return false;
    Tokens tokens(line);
    int n = 0;
    if (!tokens.next(t) || !parse(t, n) || n > 3) return false;
    Triangle tri;
    for (int k = 0; k < n; ++k)
      if (!tokens.next(t) || !parse(t, tri[k])) return false;
    if (n == 3) mesh.triangles.push_back(tri);
  }
  return indices_valid(mesh);
}

// PLY scalar types by their two names.
int ply_size(std::string_view type) {
  if (type == "char" || type == "uchar" || type == "int8" || type == "uint8") return 1;
  if (type == "short" || type == "ushort" || type == "int16" || type == "uint16") return 2;
  if (type == "int" || type == "uint" || type == "int32" || type == "uint32" || type == "float" ||
      type == "float32")
    return 4;
  if (type == "double" || type == "float64") return 8;
  return 0;
}

struct PlyProperty {
  std::string name, type, count_type;  // count_type non-empty for lists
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
  bool read(const std::string& type, double& value) {
    if (format_ == 0) {
      std::string_view t;
      return tokens_.next(t) && parse(t, value);
    }
    const int size = ply_size(type);
    if (pos_ + size > body_.size()) return false;
    unsigned char b[8];
    std::memcpy(b, body_.data() + pos_, size);
    pos_ += size;
    const std::uint16_t probe = 1;
    unsigned char host_little;
    std::memcpy(&host_little, &probe, 1);
    if ((format_ == 1) != (host_little == 1)) std::reverse(b, b + size);
    const char c = type[0] == 'u' ? 'u' : type[0];  // 'c', 's', 'i', 'u' (unsigned), 'f', 'd'
    if (type == "float" || type == "float32") return value = load<float>(b), true;
    if (type == "double" || type == "float64") return value = load<double>(b), true;
    if (c == 'u') {
      if (size == 1) return value = b[0], true;
      if (size == 2) return value = load<std::uint16_t>(b), true;
      return value = load<std::uint32_t>(b), true;
    }
    if (size == 1) return value = static_cast<signed char>(b[0]), true;
    if (size == 2) return value = load<std::int16_t>(b), true;
    return value = load<std::int32_t>(b), true;
  }
  std::size_t remaining() const { return body_.size() - (format_ == 0 ? 0 : pos_); }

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

bool read_ply(std::string_view text, Mesh& mesh) {
  if (text.substr(0, 4) != "ply\n" && text.substr(0, 5) != "ply\r\n") return false;
  const std::size_t end = text.find("end_header");
  if (end == std::string_view::npos) return false;
  std::size_t body = text.find('\n', end);
  if (body == std::string_view::npos) return false;
  int format = -1;
  std::vector<PlyElement> elements;
  Lines header(text.substr(0, end), '\0');
  std::string_view line, t;
  header.next(line);  // "ply"
  while (header.next(line)) {
    Tokens tokens(line);
    std::string_view keyword, a, b, c, d;
    tokens.next(keyword);
    if (keyword == "format") {
      if (!tokens.next(a)) return false;
      format = a == "ascii"                  ? 0
               : a == "binary_little_endian" ? 1
               : a == "binary_big_endian"    ? 2
                                             : -1;
    } else if (keyword == "element") {
      PlyElement e;
      if (!tokens.next(a) || !tokens.next(b) || !parse(b, e.count)) return false;
      e.name = std::string(a);
      elements.push_back(e);
    } else if (keyword == "property") {
      if (elements.empty() || !tokens.next(a) || !tokens.next(b)) return false;
      PlyProperty p;
      if (a == "list") {
        if (!tokens.next(c) || !tokens.next(d) || !ply_size(b) || !ply_size(c)) return false;
        p = {std::string(d), std::string(c), std::string(b)};
      } else {
        if (!ply_size(a)) return false;
        p = {std::string(b), std::string(a), ""};
      }
      elements.back().properties.push_back(p);
    } else if (keyword != "comment" && keyword != "obj_info") {
      return false;
    }
  }
  if (format < 0) return false;
  PlyBody values(text.substr(body + 1), format);
  bool has_faces = false;
  for (const PlyElement& e : elements) {
    // Every instance takes at least one byte (binary) or two characters (ASCII).
    if (e.count > values.remaining() && !e.properties.empty()) return false;
    const bool vertex = e.name == "vertex", face = e.name == "face";
    int axis[3] = {-1, -1, -1}, list = -1;
    for (std::size_t i = 0; i < e.properties.size(); ++i) {
      const PlyProperty& p = e.properties[i];
      if (vertex && p.count_type.empty() && p.name.size() == 1 && p.name[0] >= 'x' &&
          p.name[0] <= 'z')
        axis[p.name[0] - 'x'] = static_cast<int>(i);
      if (face && !p.count_type.empty() && (p.name == "vertex_indices" || p.name == "vertex_index"))
        list = static_cast<int>(i);
    }
    if (vertex && (axis[0] < 0 || axis[1] < 0 || axis[2] < 0)) return false;
    if (face && list < 0) return false;
    has_faces |= face;
    for (std::size_t n = 0; n < e.count; ++n) {
      Vec3 p = Vec3::Zero();
      for (std::size_t i = 0; i < e.properties.size(); ++i) {
        const PlyProperty& prop = e.properties[i];
        double value = 0.0;
        if (prop.count_type.empty()) {
          if (!values.read(prop.type, value)) return false;
          for (int k = 0; k < 3; ++k)
            if (axis[k] == static_cast<int>(i)) p[k] = value;
          continue;
        }
        double count = 0.0;
        if (!values.read(prop.count_type, count) || count < 0 || count > values.remaining())
          return false;
        if (static_cast<int>(i) == list && count > 3) return false;  // polygons: assimp's
        Triangle tri;
        for (int k = 0; k < static_cast<int>(count); ++k) {
          if (!values.read(prop.type, value)) return false;
          if (static_cast<int>(i) == list) {
            if (!(value >= 0 && value <= std::numeric_limits<int>::max())) return false;
            tri[k] = static_cast<int>(value);
          }
        }
        if (static_cast<int>(i) == list && count == 3) mesh.triangles.push_back(tri);
      }
      if (vertex) mesh.vertices.push_back(p);
    }
  }
  return has_faces && indices_valid(mesh);
}

// Drops vertices no triangle uses, keeping the others in their order.
void drop_unreferenced(Mesh& mesh) {
  std::vector<int> index(mesh.vertices.size(), -1);
  for (const Triangle& t : mesh.triangles)
    for (int v : t) index[v] = 0;
  std::size_t n = 0;
  for (std::size_t v = 0; v < mesh.vertices.size(); ++v)
    if (index[v] == 0) {
      index[v] = static_cast<int>(n);
      mesh.vertices[n++] = mesh.vertices[v];
    }
  mesh.vertices.resize(n);
  for (Triangle& t : mesh.triangles)
    for (int& v : t) v = index[v];
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string text;
  if (in) text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  if (!in && !in.eof()) throw Error(path, std::string("cannot read: ") + std::strerror(errno));
  return text;
}

}  // namespace

static Mesh load_with_assimp(const std::string& path) {
  Assimp::Importer importer;
  // ROS tools (RViz, MoveIt, geometric_shapes) ignore the Collada up-axis; so do we, so that a
  // Z_UP DAE lands in the same frame as its STL twin. The <unit> is still applied by assimp.
  importer.SetPropertyBool(AI_CONFIG_IMPORT_COLLADA_IGNORE_UP_DIRECTION, true);
  // No aiProcess_FindDegenerates: it turns zero-area triangles into lines, which would then be
  // dropped and open the mesh. Degenerate triangles are removed by welding instead.
  const aiScene* scene = importer.ReadFile(path, aiProcess_Triangulate);
  if (!scene) {
    std::string message = importer.GetErrorString();
    throw Error(path, message.empty() ? "cannot read the file" : "cannot read: " + message);
  }
  return mesh_from_scene(path, *scene);
}

Mesh load_mesh(const std::string& path, const LoadOptions& options) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw Error(path, "no such file");
  if (!fs::is_regular_file(path, ec)) throw Error(path, "not a regular file");

  const std::string ext = lower_extension(path);
  Mesh mesh;
  bool exact = false;
  if (ext == ".obj" || ext == ".off" || ext == ".ply") {
    const std::string text = read_file(path);
    exact = ext == ".obj"   ? read_obj(text, mesh)
            : ext == ".off" ? read_off(text, mesh)
                            : read_ply(text, mesh);
    if (exact)
      drop_unreferenced(mesh);
    else
      mesh = Mesh();
  }
  if (!exact) mesh = load_with_assimp(path);
  for (const Vec3& p : mesh.vertices)
    if (!std::isfinite(p.x()) || !std::isfinite(p.y()) || !std::isfinite(p.z()))
      throw Error(path, "vertex with a non-finite coordinate (NaN or infinity)");
  if (mesh.triangles.empty()) throw Error(path, "no triangles in the file");
  if (options.weld_tolerance >= 0.0) weld_vertices(mesh, options.weld_tolerance * diagonal(mesh));
  if (mesh.triangles.empty()) throw Error(path, "only degenerate triangles in the file");
  return mesh;
}

// ---------------------------------------------------------------------------------------------
// Saving

// "%.17g" without the C locale's say: always a '.' decimal point.
static void append_number(std::string& out, double value) {
  char buffer[40];
  const auto result =
      std::to_chars(buffer, buffer + sizeof buffer, value, std::chars_format::general, 17);
  out.append(buffer, result.ptr);
}

static void append_int(std::string& out, long long value) {
  char buffer[24];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  out.append(buffer, result.ptr);
}

template <typename T>
static void append_le(std::string& out, T value) {
  unsigned char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  // Little-endian on every host: the byte order is the file format's, not the machine's.
  const std::uint16_t probe = 1;
  unsigned char first;
  std::memcpy(&first, &probe, 1);
  if (first == 0)
    for (std::size_t i = 0; i < sizeof(T); ++i)
      out.push_back(static_cast<char>(bytes[sizeof(T) - 1 - i]));
  else
    out.append(reinterpret_cast<const char*>(bytes), sizeof(T));
}

static std::string encode_obj(const Mesh& mesh) {
  std::string out = "# safehull\n";
  for (const Vec3& p : mesh.vertices) {
    out += "v ";
    append_number(out, p.x());
    out += ' ';
    append_number(out, p.y());
    out += ' ';
    append_number(out, p.z());
    out += '\n';
  }
  for (const Triangle& t : mesh.triangles) {
    out += 'f';
    for (int v : t) {
      out += ' ';
      append_int(out, static_cast<long long>(v) + 1);
    }
    out += '\n';
  }
  return out;
}

static std::string encode_off(const Mesh& mesh) {
  std::string out = "OFF\n";
  append_int(out, static_cast<long long>(mesh.vertices.size()));
  out += ' ';
  append_int(out, static_cast<long long>(mesh.triangles.size()));
  out += " 0\n";
  for (const Vec3& p : mesh.vertices) {
    append_number(out, p.x());
    out += ' ';
    append_number(out, p.y());
    out += ' ';
    append_number(out, p.z());
    out += '\n';
  }
  for (const Triangle& t : mesh.triangles) {
    out += '3';
    for (int v : t) {
      out += ' ';
      append_int(out, v);
    }
    out += '\n';
  }
  return out;
}

static std::string encode_ply(const Mesh& mesh) {
  std::string out = "ply\nformat binary_little_endian 1.0\ncomment safehull\nelement vertex " +
                    std::to_string(mesh.vertices.size()) +
                    "\nproperty double x\nproperty double y\nproperty double z\nelement face " +
                    std::to_string(mesh.triangles.size()) +
                    "\nproperty list uchar int vertex_indices\nend_header\n";
  out.reserve(out.size() + 24 * mesh.vertices.size() + 13 * mesh.triangles.size());
  for (const Vec3& p : mesh.vertices)
    for (int k = 0; k < 3; ++k) append_le<double>(out, p[k]);
  for (const Triangle& t : mesh.triangles) {
    out.push_back(3);
    for (int v : t) append_le<std::int32_t>(out, v);
  }
  return out;
}

static std::string encode_stl(const std::string& path, const Mesh& mesh) {
  if (mesh.triangles.size() > 0xFFFFFFFFull) throw Error(path, "too many triangles for STL");
  // The header must not start with "solid": some readers take such files for ASCII STL.
  std::string out(80, '\0');
  const char header[] = "binary STL written by safehull";
  std::memcpy(&out[0], header, sizeof header - 1);
  append_le<std::uint32_t>(out, static_cast<std::uint32_t>(mesh.triangles.size()));
  out.reserve(out.size() + 50 * mesh.triangles.size());
  for (const Triangle& t : mesh.triangles) {
    const Vec3 &a = mesh.vertices[t[0]], &b = mesh.vertices[t[1]], &c = mesh.vertices[t[2]];
    Vec3 n = (b - a).cross(c - a);
    const double length = n.norm();
    n = length > 0.0 && std::isfinite(length) ? Vec3(n / length) : Vec3::Zero();
    for (int k = 0; k < 3; ++k) append_le<float>(out, static_cast<float>(n[k]));
    for (const Vec3* p : {&a, &b, &c})
      for (int k = 0; k < 3; ++k) append_le<float>(out, static_cast<float>((*p)[k]));
    append_le<std::uint16_t>(out, 0);
  }
  return out;
}

void save_mesh(const std::string& path, const Mesh& mesh) {
  const int n = static_cast<int>(mesh.vertices.size());
  for (const Triangle& t : mesh.triangles)
    for (int v : t)
      if (v < 0 || v >= n) throw Error(path, "cannot save: triangle index out of range");
  const std::string ext = lower_extension(path);
  std::string contents;
  if (ext == ".stl")
    contents = encode_stl(path, mesh);
  else if (ext == ".obj")
    contents = encode_obj(mesh);
  else if (ext == ".off")
    contents = encode_off(mesh);
  else if (ext == ".ply")
    contents = encode_ply(mesh);
  else
    throw Error(path,
                "cannot save: unknown extension '" + ext + "' (use .stl, .obj, .off or .ply)");
  write_file_atomic(path, contents);
}

void write_file_atomic(const std::string& path, const std::string& contents) {
  const fs::path target(path);
  if (target.filename().empty()) throw Error(path, "cannot write: not a file name");
  // Same folder as the target, so that rename() is atomic and never crosses file systems.
  std::string temp =
      (target.parent_path() / ("." + target.filename().string() + ".tmp-XXXXXX")).string();
  const int fd = ::mkstemp(temp.data());
  if (fd < 0) throw Error(path, std::string("cannot write: ") + std::strerror(errno));
  auto fail = [&](const char* what, int error) {
    ::close(fd);
    ::unlink(temp.c_str());
    throw Error(path, std::string("cannot write: ") + what + std::strerror(error));
  };
  std::size_t done = 0;
  while (done < contents.size()) {
    const ssize_t w = ::write(fd, contents.data() + done, contents.size() - done);
    if (w < 0) {
      if (errno == EINTR) continue;
      fail("", errno);
    }
    done += static_cast<std::size_t>(w);
  }
  // mkstemp creates 0600; output files are ordinary, readable files.
  if (::fchmod(fd, 0644) != 0) fail("", errno);
  if (::close(fd) != 0) {
    const int error = errno;
    ::unlink(temp.c_str());
    throw Error(path, std::string("cannot write: ") + std::strerror(error));
  }
  if (::rename(temp.c_str(), path.c_str()) != 0) {
    const int error = errno;
    ::unlink(temp.c_str());
    throw Error(path, std::string("cannot write: ") + std::strerror(error));
  }
}

}  // namespace safehull
