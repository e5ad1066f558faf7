// Mesh files in and out. STL, OBJ, OFF and PLY are read by io_native.cpp in double precision,
// every other format (DAE, glTF, ...) through assimp; saving writes the four formats safehull
// emits itself, byte-for-byte deterministic.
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
#include <limits>
#include <utility>
#include <vector>

#include "io_native.hpp"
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
  // Instancing can multiply a small file into a huge mesh; indices are int.
  if (in.mNumVertices >
          static_cast<unsigned>(std::numeric_limits<int>::max()) - out.vertices.size() ||
      out.triangles.size() > 100000000)
    throw Error(path, "too many vertices (instanced geometry)");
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

namespace {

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
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw Error(path, std::string("cannot open: ") + std::strerror(errno));
  const std::streamoff size = in.tellg();
  if (size < 0) throw Error(path, "cannot read: unknown size");
  std::string text(static_cast<std::size_t>(size), '\0');
  in.seekg(0);
  if (!in.read(text.data(), size))
    throw Error(path, std::string("cannot read: ") + std::strerror(errno));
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

  // STL, OBJ, OFF and PLY are read by io_native.cpp (exact doubles; malformed files never reach
  // assimp, whose PLY reader hangs on some); only OBJ files with polygons or free-form geometry
  // go to assimp.
  const std::string ext = lower_extension(path);
  Mesh mesh;
  bool native = false;
  if (ext == ".obj" || ext == ".off" || ext == ".ply" || ext == ".stl") {
    const std::string text = read_file(path);
    if (ext == ".obj") {
      native = detail::read_obj(path, text, mesh);
    } else {
      (ext == ".off"   ? detail::read_off
       : ext == ".ply" ? detail::read_ply
                       : detail::read_stl)(path, text, mesh);
      native = true;
    }
  }
  if (native)
    drop_unreferenced(mesh);
  else
    mesh = load_with_assimp(path);
  check_coordinates(mesh, path);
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

// "x y z\n" with round-trip precision, shared by the OBJ and OFF writers.
static void append_point(std::string& out, const Vec3& p) {
  append_number(out, p.x());
  out += ' ';
  append_number(out, p.y());
  out += ' ';
  append_number(out, p.z());
  out += '\n';
}

static std::string encode_obj(const Mesh& mesh) {
  std::string out = "# safehull\n";
  for (const Vec3& p : mesh.vertices) {
    out += "v ";
    append_point(out, p);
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
    append_point(out, p);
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
