// Loading and saving meshes on synthetic files written byte by byte in the test (round trips,
// STL header traps, glTF/GLB, Collada units and nodes, PLY/OFF variants, errors). The shared
// real meshes are in test_io_shared.cpp.
#include <unistd.h>

#include <array>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "checkers.hpp"
#include "safehull/error.hpp"
#include "safehull/io.hpp"
#include "shared_data.hpp"

using namespace safehull;
namespace fs = std::filesystem;

namespace {

struct TempDir {
  fs::path path;
  TempDir() {
    std::string pattern = (fs::temp_directory_path() / "safehull-test-io-XXXXXX").string();
    REQUIRE(::mkdtemp(pattern.data()) != nullptr);
    path = pattern;
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  std::string file(const std::string& name) const { return (path / name).string(); }
  std::size_t entries() const {
    return static_cast<std::size_t>(std::distance(fs::directory_iterator(path), {}));
  }
};

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out << bytes;
  REQUIRE(out.good());
}

LoadOptions no_weld() {
  LoadOptions o;
  o.weld_tolerance = -1.0;
  return o;
}

template <typename T>
void put(std::string& out, T value) {
  char b[sizeof(T)];
  std::memcpy(b, &value, sizeof(T));  // the test machine is little-endian, as the formats are
  out.append(b, sizeof(T));
}

// A binary STL written by hand: `header` (padded to 80 bytes), then the triangles.
std::string binary_stl(const std::string& header, const std::vector<std::array<Vec3, 3>>& tris) {
  std::string out = header;
  out.resize(80, ' ');
  put<std::uint32_t>(out, static_cast<std::uint32_t>(tris.size()));
  for (const auto& t : tris) {
    for (int k = 0; k < 3; ++k) put<float>(out, 0.0f);
    for (const Vec3& p : t)
      for (int k = 0; k < 3; ++k) put<float>(out, static_cast<float>(p[k]));
    put<std::uint16_t>(out, 0);
  }
  return out;
}

const std::vector<Vec3> tet = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)};
const std::vector<Triangle> tet_triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};

bool same_point_sets(const std::vector<Vec3>& a, const std::vector<Vec3>& b, double tol) {
  return test::near_some(a, b, tol) && test::near_some(b, a, tol);
}

// A closed mesh with coordinates that do not survive float or short decimal printing.
Mesh awkward_mesh() {
  Mesh m;
  const double c[] = {1.0 / 3.0,          1e8 + 1.0 / 7.0,         -2.5e-12,   0.1,
                      123456.78901234567, 4.9406564584124654e-324, -7.0 / 9.0, 2.0 / 3.0e5};
  for (int i = 0; i < 4; ++i)
    m.vertices.push_back(tet[i] * 1000.0 + Vec3(c[i], c[(i + 3) % 8], c[(i + 5) % 8]));
  m.triangles = tet_triangles;
  return m;
}

}  // namespace

TEST_CASE("OBJ, OFF and PLY round-trip exactly and deterministically", "[io]") {
  TempDir dir;
  const Mesh m = awkward_mesh();
  for (const char* name : {"a.obj", "a.off", "a.ply", "UPPER.OBJ", "UPPER.OFF", "UPPER.PLY"}) {
    INFO(name);
    const std::string path = dir.file(name);
    save_mesh(path, m);
    const Mesh back = load_mesh(path, no_weld());
    CHECK(back.vertices == m.vertices);
    CHECK(back.triangles == m.triangles);
    const Mesh welded = load_mesh(path);  // default welding leaves far-apart vertices alone
    CHECK(welded.vertices == m.vertices);
    // Same mesh, same bytes: nothing time- or path-dependent in the file.
    const std::string again = dir.file(std::string("again_") + name);
    save_mesh(again, m);
    CHECK(read_bytes(path) == read_bytes(again));
  }
  CHECK(dir.entries() == 12);  // no temporary files left behind
}

TEST_CASE("binary STL round-trips at float precision", "[io][stl]") {
  TempDir dir;
  const Mesh m = awkward_mesh();
  for (const char* name : {"a.stl", "A.STL"}) {
    const std::string path = dir.file(name);
    save_mesh(path, m);
    const std::string bytes = read_bytes(path);
    REQUIRE(bytes.size() == 84 + 50 * m.triangles.size());
    CHECK(bytes.compare(0, 5, "solid") != 0);
    const Mesh back = load_mesh(path, no_weld());
    REQUIRE(back.triangles.size() == m.triangles.size());
    for (std::size_t t = 0; t < m.triangles.size(); ++t) {
      for (int k = 0; k < 3; ++k) {
        const Vec3& p = m.vertices[m.triangles[t][k]];
        // Component by component: Eigen's nested cast<float>().cast<double>() may skip the
        // rounding when optimised.
        Vec3 expected;
        for (int i = 0; i < 3; ++i) expected[i] = static_cast<double>(static_cast<float>(p[i]));
        CHECK(back.vertices[back.triangles[t][k]] == expected);
      }
      // The stored normal is the unit normal of the triangle.
      float n[3];
      std::memcpy(n, bytes.data() + 84 + 50 * t, sizeof n);
      const Vec3& a = m.vertices[m.triangles[t][0]];
      const Vec3 normal =
          (m.vertices[m.triangles[t][1]] - a).cross(m.vertices[m.triangles[t][2]] - a).normalized();
      CHECK(Vec3(n[0], n[1], n[2]).dot(normal) == Approx(1.0).epsilon(1e-6));
    }
    CHECK(load_mesh(path).vertices.size() == m.vertices.size());
    CHECK(analyse_topology(load_mesh(path)).closed_manifold());
  }
}

TEST_CASE("binary STL with a 'solid' or 'COLOR=' header, and ASCII STL", "[io][stl]") {
  TempDir dir;
  std::vector<std::array<Vec3, 3>> tris;
  for (const Triangle& t : tet_triangles) tris.push_back({tet[t[0]], tet[t[1]], tet[t[2]]});
  for (const char* header :
       {"solid trap: binary despite the first word", "COLOR=\xff\x00\x00\x7f"}) {
    INFO(header);
    const std::string path = dir.file("trap.stl");
    write_bytes(path, binary_stl(header, tris));
    const Mesh m = load_mesh(path);
    CHECK(m.vertices.size() == 4);
    CHECK(m.triangles.size() == 4);
    CHECK(analyse_topology(m).closed_manifold());
    CHECK(signed_volume(m) == Approx(1.0 / 6.0));
  }
  const std::string trailing = dir.file("trailing.stl");  // padding after the triangles
  write_bytes(trailing, binary_stl("exported", tris) + std::string(7, '\0'));
  CHECK(load_mesh(trailing).triangles.size() == 4);
  std::string ascii = "solid one\n";
  for (const auto& t : tris) {
    ascii += " facet normal 0 0 0\n  outer loop\n";
    for (const Vec3& p : t)
      ascii += "   vertex " + std::to_string(p.x() * 2) + " " + std::to_string(p.y() * 2) + " " +
               std::to_string(p.z() * 2) + "\n";
    ascii += "  endloop\n endfacet\n";
  }
  ascii += "endsolid one\n";
  const std::string path = dir.file("ascii.STL");
  write_bytes(path, ascii);
  const Mesh m = load_mesh(path);
  CHECK(m.triangles.size() == 4);
  CHECK(signed_volume(m) == Approx(8.0 / 6.0));
}

TEST_CASE("glTF and GLB: node transforms baked, lines dropped", "[io][gltf]") {
  TempDir dir;
  // Buffer: 4 float32 positions, then 12 uint16 indices (tetrahedron).
  std::string buffer;
  for (const Vec3& p : tet)
    for (int k = 0; k < 3; ++k) put<float>(buffer, static_cast<float>(p[k]));
  for (const Triangle& t : tet_triangles)
    for (int v : t) put<std::uint16_t>(buffer, static_cast<std::uint16_t>(v));
  REQUIRE(buffer.size() == 72);
  auto json = [](const std::string& buffer_entry) {
    // Node 0: translate (10,0,0), rotate 90 degrees about z; child node 1: scale 2.
    return std::string(R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],)") +
           R"("nodes":[{"translation":[10,0,0],"rotation":[0,0,0.70710678118654752,0.70710678118654752],"children":[1]},)" +
           R"({"scale":[2,2,2],"mesh":0}],)" +
           R"("meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1,"mode":4},)" +
           R"({"attributes":{"POSITION":0},"mode":1}]}],)" + R"("buffers":[)" + buffer_entry +
           R"(],"bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":48},)" +
           R"({"buffer":0,"byteOffset":48,"byteLength":24}],)" +
           R"("accessors":[{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3",)" +
           R"("min":[0,0,0],"max":[1,1,1]},)" +
           R"({"bufferView":1,"componentType":5123,"count":12,"type":"SCALAR"}]})";
  };
  static const char* b64 = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string encoded;
  for (std::size_t i = 0; i < buffer.size(); i += 3) {
    const std::uint32_t n = static_cast<unsigned char>(buffer[i]) << 16 |
                            static_cast<unsigned char>(buffer[i + 1]) << 8 |
                            static_cast<unsigned char>(buffer[i + 2]);
    for (int k = 3; k >= 0; --k) encoded += b64[(n >> (6 * k)) & 63];
  }
  write_bytes(
      dir.file("tet.gltf"),
      json(R"({"byteLength":72,"uri":"data:application/octet-stream;base64,)" + encoded + "\"}"));
  std::string chunk = json(R"({"byteLength":72})");
  while (chunk.size() % 4) chunk += ' ';
  std::string glb = "glTF";
  put<std::uint32_t>(glb, 2);
  put<std::uint32_t>(glb, static_cast<std::uint32_t>(12 + 8 + chunk.size() + 8 + buffer.size()));
  put<std::uint32_t>(glb, static_cast<std::uint32_t>(chunk.size()));
  glb += "JSON" + chunk;
  put<std::uint32_t>(glb, static_cast<std::uint32_t>(buffer.size()));
  glb += std::string("BIN\0", 4) + buffer;
  write_bytes(dir.file("tet.GLB"), glb);

  std::vector<Vec3> expected;  // T * R * S: (x, y, z) -> (10 - 2y, 2x, 2z)
  for (const Vec3& p : tet) expected.push_back(Vec3(10 - 2 * p.y(), 2 * p.x(), 2 * p.z()));
  for (const char* name : {"tet.gltf", "tet.GLB"}) {
    INFO(name);
    const Mesh m = load_mesh(dir.file(name));
    CHECK(m.triangles.size() == 4);
    CHECK(same_point_sets(m.vertices, expected, 1e-6));
    CHECK(signed_volume(m) == Approx(8.0 / 6.0).epsilon(1e-6));
    CHECK(analyse_topology(m).closed_manifold());
  }
}

static std::string dae(const std::string& unit, const std::string& primitives,
                       const std::string& nodes) {
  return R"(<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
<asset>)" +
         unit +
         R"(<up_axis>Z_UP</up_axis></asset>
<library_geometries><geometry id="tet"><mesh>
<source id="tet-pos"><float_array id="tet-pos-array" count="12">0 0 0 1 0 0 0 1 0 0 0 1</float_array>
<technique_common><accessor source="#tet-pos-array" count="4" stride="3"><param name="X" type="float"/>
<param name="Y" type="float"/><param name="Z" type="float"/></accessor></technique_common></source>
<vertices id="tet-vtx"><input semantic="POSITION" source="#tet-pos"/></vertices>)" +
         primitives + R"(</mesh></geometry></library_geometries>
<library_visual_scenes><visual_scene id="scene">)" +
         nodes + R"(</visual_scene></library_visual_scenes>
<scene><instance_visual_scene url="#scene"/></scene></COLLADA>
)";
}

TEST_CASE("Collada: units, nested node transforms, up-axis ignored, lines dropped", "[io][dae]") {
  TempDir dir;
  const std::string triangles =
      R"(<triangles count="4"><input semantic="VERTEX" source="#tet-vtx" offset="0"/>)"
      R"(<p>0 2 1 0 1 3 0 3 2 1 2 3</p></triangles>)";
  const std::string lines =
      R"(<lines count="2"><input semantic="VERTEX" source="#tet-vtx" offset="0"/><p>0 1 2 3</p></lines>)";
  const std::string nodes = R"(
<node id="outer"><translate>100 0 0</translate><rotate>0 0 1 90</rotate>
  <node id="inner"><scale>2 2 2</scale><instance_geometry url="#tet"/></node></node>
<node id="second"><matrix>1 0 0 0 0 1 0 50 0 0 1 0 0 0 0 1</matrix><instance_geometry url="#tet"/></node>)";
  const std::string path = dir.file("scene.DAE");
  write_bytes(path, dae(R"(<unit meter="0.001" name="millimetre"/>)", triangles + lines, nodes));
  std::vector<Vec3> expected;
  for (const Vec3& p : tet) expected.push_back(0.001 * Vec3(100 - 2 * p.y(), 2 * p.x(), 2 * p.z()));
  for (const Vec3& p : tet) expected.push_back(0.001 * Vec3(p.x(), p.y() + 50, p.z()));
  const Mesh m = load_mesh(path);
  CHECK(m.triangles.size() == 8);
  // assimp keeps positions and node matrices in float: about 1e-7 relative error.
  CHECK(same_point_sets(m.vertices, expected, 1e-7));
  CHECK(signed_volume(m) == Approx(1e-9 * (8.0 + 1.0) / 6.0).epsilon(1e-6));
  const Topology t = analyse_topology(m);
  CHECK(t.components == 2);
  CHECK(t.boundary_edges == 0);

  const std::string only_lines = dir.file("lines.dae");
  write_bytes(only_lines, dae("", lines, R"(<node id="n"><instance_geometry url="#tet"/></node>)"));
  CHECK_THROWS_AS(load_mesh(only_lines), Error);
}

TEST_CASE("load errors name the file", "[io][errors]") {
  TempDir dir;
  auto expect_error = [](const std::string& path, const std::string& words) {
    INFO(path);
    try {
      load_mesh(path);
      FAIL("no error");
    } catch (const Error& e) {
      CHECK(e.file() == path);
      CHECK(std::string(e.what()).find(path) != std::string::npos);
      CHECK(std::string(e.what()).find(words) != std::string::npos);
    }
  };
  expect_error(dir.file("missing.stl"), "no such file");
  expect_error(dir.path.string(), "not a regular file");
  const std::string nan_obj = dir.file("nan.obj");
  write_bytes(nan_obj, "v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n");
  expect_error(nan_obj, "non-finite");
  const std::string nan_quads = dir.file("nan_quads.obj");  // through assimp
  write_bytes(nan_quads, "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 inf 0\nf 1 2 3 4\n");
  expect_error(nan_quads, "");
  const std::string inf_off = dir.file("inf.off");
  write_bytes(inf_off, "OFF\n3 1 0\n0 0 0\n1 0 0\n0 -inf 0\n3 0 1 2\n");
  expect_error(inf_off, "non-finite");
  // Finite but so large that products of coordinates could overflow: a wrong unit, refused.
  const std::string huge = dir.file("huge.obj");
  write_bytes(huge, "v 0 0 0\nv 1 0 0\nv 0 2e19 0\nf 1 2 3\n");
  expect_error(huge, "beyond 1e18");
  const std::string lines = dir.file("lines.obj");
  write_bytes(lines, "v 0 0 0\nv 1 0 0\nv 0 1 0\nl 1 2 3\np 1\n");
  expect_error(lines, "no triangles");
  const std::string degenerate = dir.file("degenerate.obj");
  write_bytes(degenerate, "v 0 0 0\nv 1 0 0\nv 0 0 0\nf 1 2 3\n");
  expect_error(degenerate, "degenerate");
  const std::string garbage = dir.file("garbage.stl");
  write_bytes(garbage, "this is not a mesh\n");
  expect_error(garbage, "not an STL");
  const std::string root = test::shared_path("meshes/assimp_testmodels/models/invalid");
  if (root.empty()) return;
  expect_error(root + "/empty.ply", "empty");
  expect_error(root + "/malformed.obj", "cannot read");
}

TEST_CASE("malformed OFF and PLY files are errors, never hangs", "[io][errors]") {
  TempDir dir;
  const std::vector<std::pair<std::string, std::string>> cases = {
      // assimp 5.2.5 loops forever on this one: it must never reach assimp.
      {"truncated_header.ply", "ply\nformat ascii 1.0\nelement vertex 8\n"},
      {"bad_format.ply", "ply\nformat text 1.0\nelement vertex 0\nend_header\n"},
      {"short_body.ply",
       "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
       "property float y\nproperty float z\nend_header\n\1\2\3"},
      {"huge_count.ply",
       "ply\nformat ascii 1.0\nelement vertex 4000000000\nproperty float x\nproperty float y\n"
       "property float z\nend_header\n0 0 0\n"},
      {"bad_index.ply",
       "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
       "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
       "0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n"},
      {"truncated_binary.stl",
       std::string(80, 'x') + std::string("\x02\0\0\0", 4) + std::string(60, '\0')},
      {"truncated_ascii.stl", "solid a\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\n"},
      {"bad_ascii.stl", "solid a\nfacet normal 0 0 1\nouter loop\nvertex 0 0 zero\n"},
      {"nan_ascii.stl",
       "solid a\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
       "vertex nan 1 0\nendloop\nendfacet\nendsolid a\n"},
      {"no_header.off", "3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"},
      {"short.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n"},
      {"huge.off", "OFF\n999999999999 1 0\n0 0 0\n"},
      {"bad_index.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 -1\n"},
      {"binary.off", "OFF BINARY\n"},
      {"bad_vertex.obj", "v 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"},
      {"bad_face.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n"},
      {"out_of_range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n"},
  };
  for (const auto& [name, text] : cases) {
    INFO(name);
    const std::string path = dir.file(name);
    write_bytes(path, text);
    try {
      load_mesh(path);
      FAIL("no error");
    } catch (const Error& e) {
      CHECK(e.file() == path);
    }
  }
}

TEST_CASE("PLY and OFF variants: polygons, strips, big-endian, colours", "[io]") {
  TempDir dir;
  // A unit cube as six quads: fans give 12 triangles, closed, volume 1.
  const std::string cube_vertices = "0 0 0\n1 0 0\n1 1 0\n0 1 0\n0 0 1\n1 0 1\n1 1 1\n0 1 1\n";
  const std::string quads = "4 0 3 2 1\n4 4 5 6 7\n4 0 1 5 4\n4 2 3 7 6\n4 1 2 6 5\n4 0 4 7 3\n";
  const std::string ply = dir.file("quads.ply");
  write_bytes(ply,
              "ply\nformat ascii 1.0\ncomment cube\nelement vertex 8\nproperty double x\n"
              "property double y\nproperty double z\nelement face 6\n"
              "property list uchar int vertex_indices\nend_header\n" +
                  cube_vertices + quads);
  const std::string off = dir.file("quads.off");
  std::string coff_vertices;
  for (std::istringstream s(cube_vertices); s;) {  // COFF: a colour after each position
    std::string line;
    if (std::getline(s, line)) coff_vertices += line + " 255 0 0 255\n";
  }
  write_bytes(off, "COFF\n# comment\n8 6 12\n" + coff_vertices + quads);
  for (const std::string& path : {ply, off}) {
    INFO(path);
    const Mesh m = load_mesh(path);
    CHECK(m.triangles.size() == 12);
    CHECK(analyse_topology(m).closed_manifold());
    CHECK(signed_volume(m) == Approx(1.0));
  }
  // Big-endian binary with float32 positions, an extra property and uint16 strip indices: the
  // tetrahedron as one strip 2 0 1 3 2 0 (triangles 201, 103 flipped, 132, 320 flipped).
  std::string be =
      "ply\nformat binary_big_endian 1.0\nelement vertex 4\nproperty float x\n"
      "property uchar flag\nproperty float y\nproperty float z\n"
      "element tristrips 1\nproperty list int ushort vertex_indices\nend_header\n";
  auto put_be = [&be](const void* data, std::size_t size) {
    const char* b = static_cast<const char*>(data);
    for (std::size_t i = size; i-- > 0;) be.push_back(b[i]);
  };
  for (const Vec3& p : tet) {
    const float x = static_cast<float>(p.x()), y = static_cast<float>(p.y()),
                z = static_cast<float>(p.z());
    put_be(&x, 4);
    be.push_back('\x07');
    put_be(&y, 4);
    put_be(&z, 4);
  }
  const std::int32_t strip_length = 6;
  put_be(&strip_length, 4);
  for (std::uint16_t v : {2, 0, 1, 3, 2, 0}) put_be(&v, 2);
  const std::string strips = dir.file("strips.ply");
  write_bytes(strips, be);
  const Mesh m = load_mesh(strips, no_weld());
  CHECK(m.vertices == tet);
  CHECK(m.triangles.size() == 4);
  CHECK(analyse_topology(m).closed_manifold());
  CHECK(std::abs(signed_volume(m)) == Approx(1.0 / 6.0));
}

TEST_CASE("save errors leave no file behind", "[io][errors]") {
  TempDir dir;
  Mesh m;
  m.vertices = tet;
  m.triangles = tet_triangles;
  CHECK_THROWS_AS(save_mesh(dir.file("mesh.xyz"), m), Error);
  CHECK_THROWS_AS(save_mesh(dir.file("noextension"), m), Error);
  CHECK_THROWS_AS(save_mesh(dir.file("missing/dir/mesh.obj"), m), Error);
  Mesh broken = m;
  broken.triangles.push_back({0, 1, 7});
  CHECK_THROWS_AS(save_mesh(dir.file("broken.stl"), broken), Error);
  CHECK(dir.entries() == 0);
  // A directory where the file should go: the rename fails and the temporary file is removed.
  fs::create_directory(dir.path / "taken.obj");
  fs::create_directory(dir.path / "taken.obj" / "child");
  CHECK_THROWS_AS(save_mesh(dir.file("taken.obj"), m), Error);
  CHECK(dir.entries() == 1);
}

TEST_CASE("write_file_atomic replaces the whole file", "[io]") {
  TempDir dir;
  const std::string path = dir.file("out.txt");
  write_file_atomic(path, std::string(10000, 'x'));
  write_file_atomic(path, "short");
  CHECK(read_bytes(path) == "short");
  CHECK(dir.entries() == 1);
  CHECK((fs::status(path).permissions() & fs::perms::owner_read) != fs::perms::none);
  CHECK((fs::status(path).permissions() & fs::perms::others_read) != fs::perms::none);
}
