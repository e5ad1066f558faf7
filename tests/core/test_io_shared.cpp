// Loading the shared real meshes: the bunny in three formats, assimp's test models, Collada
// units and instancing, the Robotiq gripper. Expected values come from the files' own numbers,
// parsed here with a few lines of independent code (positions, facet counts, float arrays).
#include <catch2/catch.hpp>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "checkers.hpp"
#include "safehull/io.hpp"
#include "shared_data.hpp"

using namespace safehull;

namespace {

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

LoadOptions no_weld() {
  LoadOptions o;
  o.weld_tolerance = -1.0;
  return o;
}

Box box_of(const std::vector<Vec3>& points) {
  Mesh m;
  m.vertices = points;
  return bounding_box(m);
}

bool boxes_agree(const Box& a, const Box& b, double tolerance) {
  return (a.min - b.min).cwiseAbs().maxCoeff() <= tolerance &&
         (a.max - b.max).cwiseAbs().maxCoeff() <= tolerance;
}

// Lines starting with `keyword` and the numbers after it (OBJ "v", ASCII STL "vertex").
std::vector<Vec3> keyword_points(const std::string& path, const std::string& keyword) {
  std::ifstream in(path);
  std::vector<Vec3> points;
  std::string line, word;
  while (std::getline(in, line)) {
    std::istringstream s(line);
    Vec3 p;
    if (s >> word && word == keyword && s >> p.x() >> p.y() >> p.z()) points.push_back(p);
  }
  return points;
}

std::size_t count_lines_starting(const std::string& path, const std::string& keyword) {
  std::ifstream in(path);
  std::size_t n = 0;
  std::string line, word;
  while (std::getline(in, line)) {
    std::istringstream s(line);
    n += s >> word && word == keyword;
  }
  return n;
}

// Numbers of a Collada <float_array id="...">.
std::vector<double> dae_float_array(const std::string& path, const std::string& id) {
  const std::string text = read_bytes(path);
  const std::size_t at = text.find("<float_array id=\"" + id + "\"");
  REQUIRE(at != std::string::npos);
  const std::size_t begin = text.find('>', at) + 1, end = text.find("</float_array>", begin);
  std::istringstream s(text.substr(begin, end - begin));
  std::vector<double> values;
  for (double v; s >> v;) values.push_back(v);
  return values;
}

}  // namespace

TEST_CASE("the bunny in OBJ, PLY and STL welds to the same closed mesh", "[io][shared]") {
  const std::string obj = test::shared_path("meshes/bunny/bunny.obj");
  const std::string ply = test::shared_path("meshes/bunny/bunny.ply");
  const std::string stl = test::shared_path("meshes/bunny/bunny.stl");
  if (obj.empty() || ply.empty() || stl.empty()) return;
  const std::vector<Vec3> positions = keyword_points(obj, "v");
  const std::size_t faces = count_lines_starting(obj, "f");
  REQUIRE(positions.size() == 1839);
  const Box reference = box_of(positions);
  double volume = 0.0;
  for (const std::string& path : {obj, ply, stl}) {
    INFO(path);
    const Mesh m = load_mesh(path);
    CHECK(m.vertices.size() == positions.size());
    CHECK(m.triangles.size() == faces);
    CHECK(analyse_topology(m).closed_manifold());
    CHECK(analyse_topology(m).components == 1);
    CHECK(boxes_agree(bounding_box(m), reference, 1e-6 * reference.diagonal()));
    if (volume == 0.0) volume = signed_volume(m);
    CHECK(signed_volume(m) > 0.0);
    CHECK(signed_volume(m) == Approx(volume).epsilon(1e-6));
  }
  // OBJ and PLY are read exactly: the same doubles as strtod gives.
  CHECK(load_mesh(obj).vertices == positions);
  CHECK(load_mesh(ply).vertices == positions);
}

TEST_CASE("assimp's test models load with the geometry their files hold", "[io][shared]") {
  const std::string root = test::shared_path("meshes/assimp_testmodels/models");
  if (root.empty()) return;
  SECTION("ASCII STL: triangle count and bounding box from its own text; binary twin agrees") {
    const std::string ascii = root + "/STL/Spider_ascii.stl",
                      binary = root + "/STL/Spider_binary.stl";
    const std::vector<Vec3> corners = keyword_points(ascii, "vertex");
    const Box reference = box_of(corners);
    const Mesh a = load_mesh(ascii, no_weld()), b = load_mesh(binary, no_weld());
    CHECK(a.triangles.size() == corners.size() / 3);
    CHECK(b.triangles.size() == a.triangles.size());
    CHECK(boxes_agree(bounding_box(a), reference, 1e-6 * reference.diagonal()));
    CHECK(boxes_agree(bounding_box(b), reference, 1e-5 * reference.diagonal()));
  }
  SECTION("upper-case binary STL: triangle count from its header") {
    const std::string path = root + "/STL/3DSMaxExport.STL";
    const std::string bytes = read_bytes(path);
    std::uint32_t n;
    std::memcpy(&n, bytes.data() + 80, 4);
    CHECK(load_mesh(path, no_weld()).triangles.size() == n);
  }
  SECTION("two solids in one ASCII STL, a sphere with a hole") {
    CHECK(load_mesh(root + "/STL/triangle_with_two_solids.stl").triangles.size() ==
          count_lines_starting(root + "/STL/triangle_with_two_solids.stl", "facet"));
    CHECK(analyse_topology(load_mesh(root + "/STL/sphereWithHole.stl")).boundary_edges > 0);
  }
  SECTION("quad OBJ files (through assimp): closed unit boxes") {
    for (const char* name : {"/OBJ/box.obj", "/OBJ/testmixed.obj"}) {
      INFO(name);
      const Box reference = box_of(keyword_points(root + name, "v"));
      const Mesh m = load_mesh(root + name);
      CHECK(analyse_topology(m).closed_manifold());
      CHECK(boxes_agree(bounding_box(m), reference, 1e-6 * reference.diagonal()));
      CHECK(signed_volume(m) == Approx(reference.size().prod()));
    }
  }
  SECTION("PLY, ASCII and binary: the same closed cube") {
    const Mesh a = load_mesh(root + "/PLY/cube.ply"), b = load_mesh(root + "/PLY/cube_binary.ply");
    CHECK(analyse_topology(a).closed_manifold());
    CHECK(a.vertices == b.vertices);
    CHECK(a.triangles == b.triangles);
    CHECK(signed_volume(a) == Approx(bounding_box(a).size().prod()));
  }
  SECTION("Collada triangle strips: a closed box spanning its float array") {
    const std::string path = root + "/Collada/cube_tristrips.dae";
    const std::vector<double> v = dae_float_array(path, "BlueSG-positions-array");
    std::vector<Vec3> points;
    for (std::size_t i = 0; i + 2 < v.size(); i += 3)
      points.push_back(Vec3(v[i], v[i + 1], v[i + 2]));
    const Box reference = box_of(points);
    const Mesh m = load_mesh(path);
    CHECK(analyse_topology(m).closed_manifold());
    CHECK(boxes_agree(bounding_box(m), reference, 1e-6 * reference.diagonal()));
    CHECK(signed_volume(m) == Approx(reference.size().prod()).epsilon(1e-5));
  }
  SECTION("Collada instance_node: one copy per instance, each through its node chain, in inches") {
    const std::string path = root + "/Collada/teapot_instancenodes.DAE";
    const std::vector<double> v = dae_float_array(path, "Teapot01-mesh-positions-array");
    // Node Teapot01 translates by t1; node "hansong" (t2) instantiates Teapot01 again.
    const Vec3 t1(-3.80132, 2.58064, 0), t2(-120.80132, 2.58064, 0);
    std::vector<Vec3> expected;
    for (std::size_t i = 0; i + 2 < v.size(); i += 3) {
      const Vec3 p(v[i], v[i + 1], v[i + 2]);
      expected.push_back(0.0254 * (p + t1));
      expected.push_back(0.0254 * (p + t1 + t2));
    }
    const Box reference = box_of(expected);
    const Mesh m = load_mesh(path, no_weld());
    // A single instance would miss the left half of the box; every vertex is one of the copies.
    CHECK(boxes_agree(bounding_box(m), reference, 1e-6 * reference.diagonal()));
    CHECK(test::near_some(m.vertices, expected, 1e-6 * reference.diagonal()));
    const std::string text = read_bytes(path);
    const std::size_t at = text.find("count=\"", text.find("<triangles "));
    REQUIRE(at != std::string::npos);
    CHECK(m.triangles.size() == 2 * std::stoul(text.substr(at + 7)));
  }
  SECTION("Collada polylist (duck) loads closed") {
    CHECK(analyse_topology(load_mesh(root + "/Collada/duck.dae")).closed_manifold());
  }
}

TEST_CASE("an inch Collada file comes out in metres, like its STL twin", "[io][shared][dae]") {
  const std::string base =
      "meshes/edge_cases/kuka_kr210_inch_units/kuka_kr210_support/meshes/kr210l150/";
  const std::string dae_path = test::shared_path(base + "visual/base_link.dae");
  const std::string stl_path = test::shared_path(base + "collision/base_link.stl");
  if (dae_path.empty() || stl_path.empty()) return;
  const Box visual = bounding_box(load_mesh(dae_path)),
            collision = bounding_box(load_mesh(stl_path));
  CHECK(boxes_agree(visual, collision, 0.01 * collision.diagonal()));
  // And not by accident: the file's raw numbers are in inches, 39 times larger.
  CHECK(read_bytes(dae_path).find("meter=\"0.0254\"") != std::string::npos);
}

TEST_CASE("Robotiq 2F-85: Z_UP visual and Y_UP collision DAEs land in the same frame",
          "[io][shared][dae]") {
  const std::string root =
      test::shared_path("robots/robotiq_2f85/robotiq_2f_85_gripper_visualization/meshes");
  if (root.empty()) return;
  for (const char* link : {"inner_finger", "inner_knuckle", "outer_finger", "outer_knuckle"}) {
    INFO(link);
    const std::string name = std::string("/robotiq_arg2f_85_") + link + ".dae";
    const Mesh visual = load_mesh(root + "/visual" + name);
    const Mesh collision = load_mesh(root + "/collision" + name);
    CHECK(analyse_topology(collision).closed_manifold());
    const Box c = bounding_box(collision);
    CHECK(boxes_agree(bounding_box(visual), c, 1e-3 * c.diagonal()));
  }
  // Base link: millimetre DAE (no <unit>; the URDF scales by 0.001) against a metre STL.
  Mesh visual = load_mesh(root + "/visual/robotiq_arg2f_85_base_link.dae");
  for (Vec3& p : visual.vertices) p *= 0.001;
  const Box c = bounding_box(load_mesh(root + "/collision/robotiq_arg2f_base_link.stl"));
  CHECK(boxes_agree(bounding_box(visual), c, 0.02 * c.diagonal()));
}
