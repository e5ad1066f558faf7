// read_robot, resolve_mesh_path, load_geometry_mesh: URDF parsing as urdfdom does it, mesh
// resolution as ROS tools do it, on files the tests write and on the shared robots.
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "safehull/error.hpp"
#include "safehull/robot.hpp"
#include "shared_data.hpp"
#include "temp_dir.hpp"

namespace fs = std::filesystem;
using namespace safehull;

namespace {

using TempDir = safehull::test::TempDir;

void write(const fs::path& p, const std::string& text) {
  safehull::test::write_text(p, text);
}

// A closed unit tetrahedron as ASCII STL: enough to load.
const char* kTetra =
    "solid t\n"
    "facet normal 0 0 0\nouter loop\nvertex 0 0 0\nvertex 0 1 0\nvertex 1 0 0\nendloop\nendfacet\n"
    "facet normal 0 0 0\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 0 1\nendloop\nendfacet\n"
    "facet normal 0 0 0\nouter loop\nvertex 0 0 0\nvertex 0 0 1\nvertex 0 1 0\nendloop\nendfacet\n"
    "facet normal 0 0 0\nouter loop\nvertex 1 0 0\nvertex 0 1 0\nvertex 0 0 1\nendloop\nendfacet\n"
    "endsolid t\n";

std::string urdf_with(const std::string& collision_geometry, const std::string& extra = "") {
  return "<?xml version=\"1.0\"?>\n<robot name=\"r\">\n  <link name=\"a\">\n    <collision>\n"
         "      <geometry>" +
         collision_geometry + "</geometry>\n    </collision>\n" + extra + "  </link>\n</robot>\n";
}

std::string error_of(const std::string& urdf, const ResolveOptions& o = {}) {
  try {
    read_robot(urdf, o);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("resolve_mesh_path: relative, absolute, file:// with %-escapes", "[urdf][resolve]") {
  TempDir dir("safehull_test_robot");
  write(dir.path / "meshes" / "a b.stl", kTetra);
  const std::string urdf = (dir.path / "urdf" / "r.urdf").string();
  write(urdf, "<robot name=\"r\"/>");
  const std::string expected = fs::canonical(dir.path / "meshes" / "a b.stl").string();
  auto same = [&](const std::string& p) { return fs::equivalent(p, expected); };
  CHECK(same(resolve_mesh_path("../meshes/a b.stl", urdf, {})));
  CHECK(same(resolve_mesh_path(expected, urdf, {})));
  CHECK(
      same(resolve_mesh_path("file://" + (dir.path / "meshes").string() + "/a%20b.stl", urdf, {})));
  CHECK_THROWS_AS(resolve_mesh_path("../meshes/nothere.stl", urdf, {}), Error);
  try {
    resolve_mesh_path("../meshes/nothere.stl", urdf, {});
  } catch (const Error& e) {
    CHECK(std::string(e.what()).find("nothere.stl") != std::string::npos);
    CHECK(e.file() == urdf);
  }
}

TEST_CASE("resolve_mesh_path: package:// by map, environment, upward search", "[urdf][resolve]") {
  TempDir dir("safehull_test_robot");
  write(dir.path / "ws" / "src" / "pkg_a" / "package.xml", "<package><name>pkg_a</name></package>");
  write(dir.path / "ws" / "src" / "pkg_a" / "m" / "x.stl", kTetra);
  write(dir.path / "map" / "m" / "x.stl", kTetra);
  write(dir.path / "ament" / "share" / "pkg_b" / "m" / "x.stl", kTetra);
  const std::string urdf = (dir.path / "ws" / "src" / "pkg_a" / "urdf" / "r.urdf").string();
  write(urdf, "<robot name=\"r\"/>");
  const std::string elsewhere = (dir.path / "other.urdf").string();
  write(elsewhere, "<robot name=\"r\"/>");

  ::unsetenv("ROS_PACKAGE_PATH");
  ::unsetenv("AMENT_PREFIX_PATH");
  // Upward search: a folder pkg_a holding package.xml above the URDF.
  CHECK(fs::equivalent(resolve_mesh_path("package://pkg_a/m/x.stl", urdf, {}),
                       dir.path / "ws" / "src" / "pkg_a" / "m" / "x.stl"));
  ResolveOptions no_search;
  no_search.search_upward = false;
  CHECK_THROWS_AS(resolve_mesh_path("package://pkg_a/m/x.stl", urdf, no_search), Error);
  // An explicit map comes first.
  ResolveOptions mapped;
  mapped.package_paths = {{"pkg_a", (dir.path / "map").string()}};
  CHECK(fs::equivalent(resolve_mesh_path("package://pkg_a/m/x.stl", urdf, mapped),
                       dir.path / "map" / "m" / "x.stl"));
  // ROS_PACKAGE_PATH is crawled for package.xml; AMENT_PREFIX_PATH is <prefix>/share/NAME.
  ::setenv("ROS_PACKAGE_PATH", (dir.path / "ws").string().c_str(), 1);
  CHECK(fs::equivalent(resolve_mesh_path("package://pkg_a/m/x.stl", elsewhere, {}),
                       dir.path / "ws" / "src" / "pkg_a" / "m" / "x.stl"));
  ::setenv("AMENT_PREFIX_PATH", ("/nonexistent:" + (dir.path / "ament").string()).c_str(), 1);
  CHECK(fs::equivalent(resolve_mesh_path("package://pkg_b/m/x.stl", elsewhere, {}),
                       dir.path / "ament" / "share" / "pkg_b" / "m" / "x.stl"));
  ResolveOptions no_env;
  no_env.use_environment = false;
  CHECK_THROWS_AS(resolve_mesh_path("package://pkg_b/m/x.stl", elsewhere, no_env), Error);
  ::unsetenv("ROS_PACKAGE_PATH");
  ::unsetenv("AMENT_PREFIX_PATH");
  CHECK_THROWS_AS(resolve_mesh_path("package://pkg_b/m/x.stl", elsewhere, {}), Error);
  CHECK_THROWS_AS(resolve_mesh_path("package://", elsewhere, {}), Error);
}

TEST_CASE("read_robot: origins, scale, primitives, classic-locale numbers", "[urdf][read]") {
  TempDir dir("safehull_test_robot");
  write(dir.path / "t.stl", kTetra);
  const std::string urdf = (dir.path / "r.urdf").string();
  write(urdf,
        urdf_with(
            "<mesh filename=\"t.stl\" scale=\"1e-3 2 0.5\"/>",
            "    <collision name=\"c\"><origin xyz=\"1 2 3\" rpy=\"0 0 1.5707963267948966\"/>"
            "<geometry><box size=\"1 2 3\"/></geometry></collision>\n"
            "    <visual><geometry><cylinder radius=\"0.5\" length=\"2\"/></geometry></visual>\n"
            "    <visual><geometry><sphere radius=\"0.25\"/></geometry></visual>\n"));
  Robot robot = read_robot(urdf, {});
  REQUIRE(robot.name == "r");
  REQUIRE(robot.links.size() == 1);
  const Link& link = robot.links[0];
  REQUIRE(link.collisions.size() == 2);
  REQUIRE(link.visuals.size() == 2);
  const Geometry& mesh = link.collisions[0].geometry;
  CHECK(mesh.kind == Geometry::Kind::mesh);
  CHECK(mesh.filename == "t.stl");
  CHECK(fs::equivalent(mesh.path, dir.path / "t.stl"));
  CHECK(mesh.scale.isApprox(Vec3(1e-3, 2, 0.5)));
  const GeometryElement& box = link.collisions[1];
  CHECK(box.name == "c");
  CHECK(box.geometry.kind == Geometry::Kind::box);
  CHECK(box.geometry.size.isApprox(Vec3(1, 2, 3)));
  // URDF rpy: yaw about z turns x into y; then the translation.
  CHECK((box.origin * Vec3(1, 0, 0) - Vec3(1, 3, 3)).norm() < 1e-12);
  CHECK(link.visuals[0].geometry.kind == Geometry::Kind::cylinder);
  CHECK(link.visuals[0].geometry.radius == 0.5);
  CHECK(link.visuals[0].geometry.length == 2);
  CHECK(link.visuals[1].geometry.kind == Geometry::Kind::sphere);

  // The scale is applied by load_geometry_mesh, independently of the file's own coordinates.
  Mesh scaled = load_geometry_mesh(mesh);
  Mesh raw = load_mesh(mesh.path);
  Box a = bounding_box(scaled), b = bounding_box(raw);
  CHECK((a.max - b.max.cwiseProduct(Vec3(1e-3, 2, 0.5))).norm() < 1e-12);
  CHECK(scaled.triangles.size() == raw.triangles.size());
  Geometry box_geometry = box.geometry;
  CHECK_THROWS_AS(load_geometry_mesh(box_geometry), Error);
}

TEST_CASE("read_robot: clear errors for bad files", "[urdf][read][errors]") {
  TempDir dir("safehull_test_robot");
  write(dir.path / "t.stl", kTetra);
  auto file = [&](const std::string& name, const std::string& text) {
    const std::string p = (dir.path / name).string();
    write(p, text);
    return p;
  };
  auto contains = [](const std::string& s, const std::string& part) {
    INFO(s);
    return s.find(part) != std::string::npos;
  };
  CHECK(contains(error_of((dir.path / "absent.urdf").string()), "absent.urdf"));
  CHECK(contains(error_of(file("broken.urdf", "<robot name=\"r\"><link name=\"a\"></robot>")),
                 "broken XML"));
  CHECK(contains(error_of(file("notrobot.urdf", "<model/>")), "<robot>"));
  CHECK(
      contains(error_of(file("scale2.urdf", urdf_with("<mesh filename=\"t.stl\" scale=\"1 1\"/>"))),
               "scale"));
  CHECK(contains(
      error_of(file("scale0.urdf", urdf_with("<mesh filename=\"t.stl\" scale=\"1 0 1\"/>"))),
      "positive"));
  CHECK(contains(
      error_of(file("comma.urdf", urdf_with("<mesh filename=\"t.stl\" scale=\"1,5 1 1\"/>"))),
      "not a number"));
  CHECK(contains(
      error_of(file("nan.urdf", urdf_with("<mesh filename=\"t.stl\" scale=\"nan 1 1\"/>"))),
      "not a number"));
  CHECK(contains(error_of(file("capsule.urdf", urdf_with("<capsule radius=\"1\" length=\"1\"/>"))),
                 "unknown geometry <capsule>"));
  CHECK(contains(error_of(file("empty.urdf", urdf_with(""))), "empty <geometry>"));
  CHECK(contains(error_of(file("nofile.urdf", urdf_with("<mesh/>"))), "no filename"));
  CHECK(contains(error_of(file("badbox.urdf", urdf_with("<box size=\"1 2\"/>"))), "box size"));
  CHECK(contains(error_of(file("badrpy.urdf",
                               "<robot name=\"r\"><link name=\"a\"><visual>"
                               "<origin rpy=\"0 0\"/><geometry><sphere radius=\"1\"/>"
                               "</geometry></visual></link></robot>")),
                 "rpy"));
  // A missing mesh names the link and the filename; skip_missing keeps it with an empty path.
  const std::string missing = file("missing.urdf", urdf_with("<mesh filename=\"gone/x.stl\"/>"));
  const std::string message = error_of(missing);
  CHECK(contains(message, "link 'a'"));
  CHECK(contains(message, "gone/x.stl"));
  Robot robot = read_robot(missing, {}, true);
  REQUIRE(robot.links.size() == 1);
  REQUIRE(robot.links[0].collisions.size() == 1);
  CHECK(robot.links[0].collisions[0].geometry.path.empty());
}

TEST_CASE("read_robot: the shared robots", "[urdf][read][shared]") {
  const std::string abb =
      test::shared_path("robots/abb_irb2400/abb_irb2400_support/urdf/irb2400.urdf");
  const std::string t12 = test::shared_path("robots/jpl_athlete_t12/urdf/T12/urdf/T12.URDF");
  const std::string gripper = test::shared_path(
      "robots/robotiq_2f85/robotiq_2f_85_gripper_visualization/urdf/robotiq_arg2f_85_model.urdf");
  if (abb.empty() || t12.empty() || gripper.empty()) return;
  ::unsetenv("ROS_PACKAGE_PATH");
  ::unsetenv("AMENT_PREFIX_PATH");
  // abb_irb2400_support holds a package.xml: the upward search finds it, and so does a map.
  ResolveOptions map;
  map.search_upward = false;
  map.package_paths = {
      {"abb_irb2400_support", test::shared_path("robots/abb_irb2400/abb_irb2400_support")}};
  Robot arm = read_robot(abb, map);
  CHECK(arm.name == "abb_irb2400");
  std::size_t meshes = 0;
  for (const Link& l : arm.links)
    for (const GeometryElement& c : l.collisions)
      if (c.geometry.kind == Geometry::Kind::mesh) {
        ++meshes;
        CHECK(fs::is_regular_file(c.geometry.path));
      }
  CHECK(meshes >= 7);

  Robot hexapod = read_robot(t12, {});
  CHECK(hexapod.links.size() == 37);
  for (const Link& l : hexapod.links)
    for (const GeometryElement& c : l.collisions) CHECK(fs::is_regular_file(c.geometry.path));

  Robot hand = read_robot(gripper, {});
  bool millimetre_dae = false;
  for (const Link& l : hand.links)
    for (const GeometryElement& v : l.visuals)
      if (v.geometry.kind == Geometry::Kind::mesh &&
          v.geometry.scale.isApprox(Vec3::Constant(1e-3)))
        millimetre_dae = true;
  CHECK(millimetre_dae);
  // A millimetre DAE with scale 0.001 comes out link-sized (centimetres), not metres wide.
  for (const Link& l : hand.links)
    for (const GeometryElement& v : l.visuals)
      if (v.geometry.kind == Geometry::Kind::mesh) {
        const double d = diagonal(load_geometry_mesh(v.geometry));
        CHECK(d > 0.005);
        CHECK(d < 0.5);
      }
}
