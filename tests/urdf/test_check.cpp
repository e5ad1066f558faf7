// safehull check: it must pass geometry that contains the original, catch geometry that does not
// (shrunk, shifted, missing, empty), measure the distance lost correctly, and be deterministic.
// The scenes are boxes and prisms whose distances are known in closed form, so the expectations
// do not come from the code under test.
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "safehull/check.hpp"
#include "safehull/error.hpp"
#include "safehull/io.hpp"
#include "shapes.hpp"
#include "shared_data.hpp"
#include "temp_dir.hpp"

namespace fs = std::filesystem;
using namespace safehull;

namespace {

using TempDir = safehull::test::TempDir;

// One <collision> or <visual>: a mesh file or a primitive, with an origin.
struct Element {
  std::string tag = "collision";
  std::string geometry;  ///< inner XML of <geometry>
  std::string origin = "0 0 0";
  std::string rpy = "0 0 0";
};

Element mesh_element(const std::string& file, const std::string& tag = "collision") {
  Element e;
  e.tag = tag;
  e.geometry = "<mesh filename=\"" + file + "\"/>";
  return e;
}

std::string urdf(const std::vector<std::pair<std::string, std::vector<Element>>>& links) {
  std::string s = "<?xml version=\"1.0\"?>\n<robot name=\"r\">\n";
  for (const auto& [name, elements] : links) {
    s += "  <link name=\"" + name + "\">\n";
    for (const Element& e : elements)
      s += "    <" + e.tag + "><origin xyz=\"" + e.origin + "\" rpy=\"" + e.rpy + "\"/><geometry>" +
           e.geometry + "</geometry></" + e.tag + ">\n";
    s += "  </link>\n";
  }
  return s + "</robot>\n";
}

void write(const fs::path& p, const std::string& text) {
  safehull::test::write_text(p, text);
}

// An axis-aligned box as a closed 8-vertex hull.
Mesh hull_box(const Vec3& lo, const Vec3& hi) {
  Mesh m = test::box(hi - lo, 1);
  return test::translated(m, 0.5 * (lo + hi));
}

CheckOptions quick(std::size_t probes = 400) {
  CheckOptions o;
  o.probes = probes;
  o.seed = 7;
  o.jobs = 2;
  return o;
}

int run_cli(const std::string& args, std::string* out = nullptr) {
  const char* env = std::getenv("SAFEHULL_BINARY");
  std::string binary = env && *env ? env : SAFEHULL_BINARY;
  TempDir tmp("safehull_test_check");
  std::string capture = tmp / "out.txt";
  int status = std::system((binary + " " + args + " > " + capture + " 2>&1").c_str());
  if (out) {
    std::ifstream in(capture);
    std::stringstream ss;
    ss << in.rdbuf();
    *out = ss.str();
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

const LinkCheck& link_of(const CheckReport& r, const std::string& name) {
  for (const LinkCheck& l : r.links)
    if (l.name == name) return l;
  FAIL("no link " << name);
  return r.links.front();
}

// A finely triangulated box of size 0.2 x 0.1 x 0.3 centred at c: the "CAD" original.
struct BoxScene {
  TempDir dir{"safehull_test_check"};
  Vec3 size{0.2, 0.1, 0.3}, centre{0.05, -0.02, 0.1};
  std::string original;
  BoxScene() {
    save_mesh(dir / "part.obj", test::translated(test::box(size, 6), centre));
    original = dir / "original.urdf";
    write(original, urdf({{"part", {mesh_element("part.obj")}}}));
  }
  // The converted robot: the box grown by `grow` on every side (negative shrinks), shifted.
  std::string converted(double grow, const Vec3& shift = Vec3::Zero()) {
    Vec3 h = 0.5 * size + Vec3::Constant(grow);
    save_mesh(dir / "hull.obj", hull_box(centre - h + shift, centre + h + shift));
    std::string path = dir / "converted.urdf";
    write(path, urdf({{"part", {mesh_element("hull.obj")}}}));
    return path;
  }
};

}  // namespace

TEST_CASE("check: a hull that contains the box passes, with the distance lost bounded", "[check]") {
  BoxScene scene;
  const double grow = 0.002;
  CheckReport r = check_robot(scene.original, scene.converted(grow), quick());
  const LinkCheck& l = link_of(r, "part");
  CHECK(r.ok());
  CHECK(l.status == "ok");
  CHECK(l.violations == 0);
  CHECK(l.original.bvh == 1);
  CHECK(l.converted.convex == 1);  // a closed convex hull is used as fcl::Convex
  CHECK(l.original.solid == 1);
  REQUIRE(l.separated > 50);
  REQUIRE(l.touching > 50);
  // Growing a box by g moves no point of space closer by more than g * sqrt(3) (at a corner)
  // and every probe facing a face gets exactly g closer.
  CHECK(l.max_lost <= grow * std::sqrt(3.0) + 1e-12);
  CHECK(l.max_lost >= grow - 1e-12);
  CHECK(l.mean_lost >= grow - 1e-12);
  CHECK(std::abs(l.size - scene.size.norm()) < 1e-12);
}

TEST_CASE("check: the original itself as its hull passes (no false alarm at zero slack)",
          "[check]") {
  BoxScene scene;
  CheckReport r = check_robot(scene.original, scene.converted(0.0), quick(1000));
  const LinkCheck& l = link_of(r, "part");
  CHECK(l.violations == 0);
  CHECK(l.query_errors == 0);
  CHECK(std::abs(l.max_lost) <= 1e-9 * l.size);
}

TEST_CASE("check: a shrunk or shifted hull is caught", "[check]") {
  BoxScene scene;
  SECTION("shrunk") {
    const double shrink = 0.001;
    CheckReport r = check_robot(scene.original, scene.converted(-shrink), quick());
    const LinkCheck& l = link_of(r, "part");
    CHECK_FALSE(r.ok());
    CHECK(l.status == "violation");
    CHECK(l.contact_violations > 0);
    CHECK(l.distance_violations > 0);
    // Nothing is farther from the shrunk box than shrink * sqrt(3) beyond the original; two
    // shrunk copies (the link-link pairs) are at most twice that farther apart.
    CHECK(l.pair_violations > 0);
    CHECK(l.worst_violation <= 2 * shrink * std::sqrt(3.0) + 1e-12);
    CHECK(l.worst_violation > 0);
  }
  SECTION("shifted") {
    CheckReport r = check_robot(scene.original, scene.converted(0.001, Vec3(0.004, 0, 0)), quick());
    CHECK(link_of(r, "part").violations > 0);
  }
  SECTION("exit status of the CLI") {
    std::string conv = scene.converted(-0.001), out;
    CHECK(run_cli("check " + scene.original + " " + conv + " --probes 200 --quiet", &out) == 1);
    CHECK(out.find("FAILED") != std::string::npos);
    conv = scene.converted(0.001);
    CHECK(run_cli("check " + scene.original + " " + conv + " --probes 200", &out) == 0);
    CHECK(out.find("part") != std::string::npos);
  }
}

TEST_CASE("check: a violation smaller than a thousandth of the link is still caught", "[check]") {
  BoxScene scene;
  // One face pushed in by 1e-5 of the diagonal: only probes near that face can see it.
  double d = 1e-5 * scene.size.norm();
  Vec3 h = 0.5 * scene.size;
  save_mesh(scene.dir / "hull.obj", hull_box(scene.centre - h - Vec3::Constant(0.001),
                                             scene.centre + h + Vec3(0.001, 0.001, -d)));
  std::string conv = scene.dir / "converted.urdf";
  write(conv, urdf({{"part", {mesh_element("hull.obj")}}}));
  CheckReport r = check_robot(scene.original, conv, quick(2000));
  CHECK(link_of(r, "part").violations > 0);
}

TEST_CASE("check: an L-shaped part, its two-box cover, and a cover missing one box", "[check]") {
  TempDir dir("safehull_test_check");
  const double cell = 0.05, height = 0.04;
  Mesh l = test::l_shape(cell, height, 3);  // footprint "#..", "#..", "###", centred
  save_mesh(dir / "l.obj", l);
  std::string original = dir / "original.urdf";
  write(original, urdf({{"l", {mesh_element("l.obj")}}}));
  Box b = bounding_box(l);
  const double g = 1e-4;
  Vec3 lo = b.min - Vec3::Constant(g), hi = b.max + Vec3::Constant(g);
  // Column x in [min, min + cell], row y in [min, min + cell]: together they cover the L.
  Mesh column = hull_box(lo, Vec3(b.min.x() + cell + g, hi.y(), hi.z()));
  Mesh row = hull_box(lo, Vec3(hi.x(), b.min.y() + cell + g, hi.z()));
  save_mesh(dir / "column.obj", column);
  save_mesh(dir / "row.obj", row);
  // The L itself as converted geometry: not convex, so it must be used as a BVHModel, solid.
  save_mesh(dir / "l_copy.obj", l);

  std::string both = dir / "both.urdf", one = dir / "one.urdf", same = dir / "same.urdf";
  write(both, urdf({{"l", {mesh_element("column.obj"), mesh_element("row.obj")}}}));
  write(one, urdf({{"l", {mesh_element("column.obj")}}}));
  write(same, urdf({{"l", {mesh_element("l_copy.obj")}}}));

  CheckReport r = check_robot(original, both, quick());
  CHECK(link_of(r, "l").violations == 0);
  CHECK(link_of(r, "l").converted.convex == 2);
  CHECK(link_of(r, "l").max_lost <= g * std::sqrt(3.0) + 1e-12);

  r = check_robot(original, one, quick());
  CHECK(link_of(r, "l").violations > 0);

  r = check_robot(original, same, quick());
  const LinkCheck& s = link_of(r, "l");
  CHECK(s.violations == 0);
  CHECK(s.converted.bvh == 1);
  CHECK(s.converted.solid == 1);
  bool noted = false;
  for (const std::string& n : s.notes) noted = noted || n.find("not convex") != std::string::npos;
  CHECK(noted);
}

TEST_CASE("check: probes inside a closed original count as contacts", "[check]") {
  // A hollow hull (a thin shell around the box, as a BVH) touches no probe lying wholly inside;
  // a check on surfaces alone would pass it, a solid check must not.
  BoxScene scene;
  Mesh outer = hull_box(scene.centre - 0.5 * scene.size - Vec3::Constant(0.001),
                        scene.centre + 0.5 * scene.size + Vec3::Constant(0.001));
  Mesh inner = test::inverted(hull_box(scene.centre - 0.5 * scene.size + Vec3::Constant(0.02),
                                       scene.centre + 0.5 * scene.size - Vec3::Constant(0.02)));
  save_mesh(scene.dir / "shell.obj", test::merged(outer, inner));
  std::string conv = scene.dir / "shell.urdf";
  write(conv, urdf({{"part", {mesh_element("shell.obj")}}}));
  CheckReport r = check_robot(scene.original, conv, quick(1000));
  const LinkCheck& l = link_of(r, "part");
  CHECK(l.converted.bvh == 1);
  CHECK(l.contact_violations > 0);
}

TEST_CASE("check: missing and empty links, primitives, origins", "[check]") {
  TempDir dir("safehull_test_check");
  Element box;
  box.geometry = "<box size=\"0.1 0.2 0.3\"/>";
  box.origin = "0.1 0 0.2";
  box.rpy = "0.3 0.2 0.1";
  Element small = box;
  small.geometry = "<box size=\"0.1 0.19 0.3\"/>";
  std::string original = dir / "o.urdf";
  write(original, urdf({{"a", {box}}, {"b", {box}}, {"c", {box}}, {"d", {}}}));

  SECTION("same primitives pass; missing and empty links fail") {
    std::string conv = dir / "c.urdf";
    write(conv, urdf({{"a", {box}}, {"c", {}}, {"d", {}}, {"extra", {box}}}));
    CheckReport r = check_robot(original, conv, quick(200));
    CHECK(link_of(r, "a").violations == 0);
    CHECK(link_of(r, "a").converted.primitives == 1);
    CHECK(link_of(r, "b").status == "missing");
    CHECK(link_of(r, "c").status == "empty");
    CHECK(link_of(r, "d").status == "no geometry");
    CHECK(r.violations == 2);
    REQUIRE(r.extra_links.size() == 1);
    CHECK(r.extra_links[0] == "extra");
  }
  SECTION("a smaller primitive, or the right one at the wrong origin, fails") {
    Element moved = box;
    moved.rpy = "0.3 0.2 0.0";
    std::string conv = dir / "c.urdf";
    write(conv, urdf({{"a", {small}}, {"b", {moved}}, {"c", {box}}}));
    CheckReport r = check_robot(original, conv, quick(400));
    CHECK(link_of(r, "a").violations > 0);
    CHECK(link_of(r, "b").violations > 0);
    CHECK(link_of(r, "c").violations == 0);
  }
  SECTION("a mesh hull placed by its origin") {
    // The hull of the rotated box, written in the box's own frame, used with the same origin.
    save_mesh(dir / "h.obj",
              hull_box(Vec3(-0.0505, -0.1005, -0.1505), Vec3(0.0505, 0.1005, 0.1505)));
    Element hull = mesh_element("h.obj");
    hull.origin = box.origin;
    hull.rpy = box.rpy;
    Element unrotated = hull;
    unrotated.rpy = "0 0 0";
    std::string conv = dir / "c.urdf";
    write(conv, urdf({{"a", {hull}}, {"b", {unrotated}}}));
    CheckReport r = check_robot(original, conv, quick(400));
    CHECK(link_of(r, "a").violations == 0);
    CHECK(link_of(r, "a").max_lost <= 0.0005 * std::sqrt(3.0) + 1e-12);
    CHECK(link_of(r, "b").violations > 0);
  }
}

TEST_CASE("check: --reference visual measures against the visual meshes", "[check]") {
  TempDir dir("safehull_test_check");
  save_mesh(dir / "col.obj", test::box(Vec3(0.1, 0.1, 0.1), 3));
  save_mesh(dir / "vis.obj", test::box(Vec3(0.12, 0.1, 0.1), 3));  // sticks out of the collision
  save_mesh(dir / "hull.obj", hull_box(Vec3::Constant(-0.051), Vec3::Constant(0.051)));
  std::string original = dir / "o.urdf", conv = dir / "c.urdf";
  write(original, urdf({{"a", {mesh_element("col.obj"), mesh_element("vis.obj", "visual")}}}));
  write(conv, urdf({{"a", {mesh_element("hull.obj")}}}));
  CheckOptions o = quick();
  CHECK(check_robot(original, conv, o).ok());
  o.reference = CheckReference::visual;
  CheckReport r = check_robot(original, conv, o);
  CHECK(link_of(r, "a").violations > 0);
  CHECK(link_of(r, "a").worst_violation <= 2 * 0.009 * std::sqrt(3.0) + 1e-12);  // pairs: 2x
}

TEST_CASE("check: only the meshes checked must exist", "[check]") {
  TempDir dir("safehull_test_check");
  save_mesh(dir / "col.obj", test::box(Vec3(0.1, 0.1, 0.1), 3));
  save_mesh(dir / "hull.obj", hull_box(Vec3::Constant(-0.051), Vec3::Constant(0.051)));
  std::string original = dir / "o.urdf", conv = dir / "c.urdf";
  // A stale visual (never shipped) in both robots: checking collisions does not read it.
  write(original, urdf({{"a", {mesh_element("col.obj"), mesh_element("gone.dae", "visual")}}}));
  write(conv, urdf({{"a", {mesh_element("hull.obj"), mesh_element("gone.dae", "visual")}}}));
  CheckOptions o = quick(100);
  CHECK(check_robot(original, conv, o).ok());
  o.reference = CheckReference::visual;
  try {
    check_robot(original, conv, o);
    FAIL("a missing reference mesh must be an error");
  } catch (const Error& e) {
    CHECK(std::string(e.what()).find("gone.dae") != std::string::npos);
  }
}

TEST_CASE("check: bounds from a conversion report", "[check]") {
  BoxScene scene;
  const double grow = 0.002;
  std::string conv = scene.converted(grow), report = scene.dir / "report.json";
  CheckOptions o = quick();
  o.bound_report = report;
  write(report, "{\"links\": [{\"link\": \"part\", \"distance_bound\": " +
                    std::to_string(grow * 1.7321) + ", \"hulls\": 1}]}");
  CheckReport r = check_robot(scene.original, conv, o);
  CHECK(link_of(r, "part").has_bound);
  CHECK(link_of(r, "part").within_bound);
  write(report, "{\"links\": [{\"link\": \"part\", \"distance_bound\": " +
                    std::to_string(grow * 0.5) + "}]}");
  r = check_robot(scene.original, conv, o);
  CHECK_FALSE(link_of(r, "part").within_bound);
  CHECK(r.links_over_bound == 1);
  write(report, "{\"links\": [{\"link\": ");
  CHECK_THROWS_AS(check_robot(scene.original, conv, o), Error);
}

TEST_CASE("check: a bound report naming none of the robot's links is an error", "[check]") {
  // Another robot's report compared nothing and passed, as if every bound held.
  BoxScene scene;
  std::string conv = scene.converted(0.002), report = scene.dir / "other_robot.json";
  CheckOptions o = quick(100);
  o.bound_report = report;
  write(report,
        "{\"links\": [{\"link\": \"gripper\", \"distance_bound\": 0.01}, "
        "{\"link\": \"wrist\", \"distance_bound\": 0.02}]}");
  try {
    check_robot(scene.original, conv, o);
    FAIL("a report of another robot must be an error");
  } catch (const Error& e) {
    const std::string what = e.what();
    CHECK(what.find("other_robot.json") != std::string::npos);
    CHECK(what.find("gripper") != std::string::npos);
  }
  // One matching link is enough: the rest may be links this robot no longer has.
  write(report,
        "{\"links\": [{\"link\": \"gripper\", \"distance_bound\": 0.01}, "
        "{\"link\": \"part\", \"distance_bound\": 0.01}]}");
  CHECK(link_of(check_robot(scene.original, conv, o), "part").has_bound);
}

TEST_CASE("check: deterministic for a seed, whatever the thread count", "[check]") {
  TempDir dir("safehull_test_check");
  save_mesh(dir / "u.obj", test::u_shape(0.03, 0.05, 2));
  save_mesh(dir / "hull.obj", hull_box(Vec3(-0.05, -0.05, -0.03), Vec3(0.05, 0.05, 0.03)));
  std::vector<std::pair<std::string, std::vector<Element>>> links, hulls;
  for (int i = 0; i < 5; ++i) {
    links.push_back({"link" + std::to_string(i), {mesh_element("u.obj")}});
    hulls.push_back({"link" + std::to_string(i), {mesh_element("hull.obj")}});
  }
  std::string original = dir / "o.urdf", conv = dir / "c.urdf";
  write(original, urdf(links));
  write(conv, urdf(hulls));
  CheckOptions o = quick(300);
  o.jobs = 1;
  CheckReport a = check_robot(original, conv, o);
  o.jobs = 3;
  CheckReport b = check_robot(original, conv, o);
  REQUIRE(a.links.size() == b.links.size());
  for (std::size_t i = 0; i < a.links.size(); ++i) {
    CHECK(a.links[i].touching == b.links[i].touching);
    CHECK(a.links[i].separated == b.links[i].separated);
    CHECK(a.links[i].max_lost == b.links[i].max_lost);
    CHECK(a.links[i].mean_lost == b.links[i].mean_lost);
  }
  // Links with the same geometry but other names get other probes.
  CHECK(a.links[0].mean_lost != a.links[1].mean_lost);

  std::string args = "check " + original + " " + conv + " --json --no-times --probes 300";
  std::string first, second, other;
  CHECK(run_cli(args + " --seed 5 --jobs 1", &first) == 0);
  CHECK(run_cli(args + " --seed 5 --jobs 2", &second) == 0);
  CHECK(run_cli(args + " --seed 6", &other) == 0);
  CHECK(first == second);
  CHECK(first != other);
  CHECK(first.find("\"violations\": 0") != std::string::npos);
}

TEST_CASE("check: clear errors for bad input", "[check]") {
  BoxScene scene;
  std::string out;
  CHECK(run_cli("check " + scene.original + " " + (scene.dir / "nope.urdf"), &out) == 1);
  CHECK(out.find("nope.urdf") != std::string::npos);
  CHECK(run_cli("check " + scene.original, &out) == 2);
  CHECK(run_cli("check " + scene.original + " " + scene.original + " --reference x", &out) == 2);
  CHECK(run_cli("check " + scene.original + " " + scene.original + " --probes 0", &out) == 2);
}

namespace {

struct SharedRobot {
  std::string name, urdf;
  std::vector<std::pair<std::string, std::string>> packages;
};

std::vector<SharedRobot> shared_robots() {
  std::vector<SharedRobot> out;
  std::string hexapod = test::shared_path("robots/jpl_athlete_t12/urdf/T12/urdf/T12.URDF");
  if (!hexapod.empty()) out.push_back({"hexapod", hexapod, {}});
  std::string abb = test::shared_path("robots/abb_irb2400/abb_irb2400_support/urdf/irb2400.urdf");
  if (!abb.empty())
    out.push_back(
        {"abb_irb2400",
         abb,
         {{"abb_irb2400_support", test::shared_path("robots/abb_irb2400/abb_irb2400_support")}}});
  std::string gripper = test::shared_path(
      "robots/robotiq_2f85/robotiq_2f_85_gripper_visualization/urdf/robotiq_arg2f_85_model.urdf");
  if (!gripper.empty()) out.push_back({"robotiq_2f85", gripper, {}});
  // Its visuals name files that were never shipped: only the collisions can be read.
  std::string stale = test::shared_path(
      "meshes/edge_cases/robotiq_3f_stale_urdf/robotiq_3f_gripper_visualization/cfg/"
      "robotiq-3f-gripper_articulated.urdf");
  if (!stale.empty())
    out.push_back({"robotiq_3f",
                   stale,
                   {{"robotiq_3f_gripper_visualization",
                     test::shared_path("meshes/edge_cases/robotiq_3f_stale_urdf/"
                                       "robotiq_3f_gripper_visualization")}}});
  return out;
}

std::string package_args(const SharedRobot& robot) {
  std::string s;
  for (const auto& [name, dir] : robot.packages) s += " --package-path " + name + "=" + dir;
  return s;
}

}  // namespace

TEST_CASE("check: every shared robot checked against itself passes", "[check]") {
  // Same files on both sides: meshes that are convex become fcl::Convex on the converted side,
  // the rest BVHModels; open and multi-part shipped meshes must not raise false alarms.
  for (const SharedRobot& robot : shared_robots()) {
    INFO(robot.name);
    CheckOptions o = quick(150);
    o.package_paths = robot.packages;
    CheckReport r = check_robot(robot.urdf, robot.urdf, o);
    CHECK(r.violations == 0);
    CHECK(r.query_errors == 0);
    CHECK(std::abs(r.max_lost) <= 1e-9);
  }
}

TEST_CASE("check: shipped gripper collision meshes do not contain its visuals", "[check]") {
  // pitfalls.md: visual meshes stick out of shipped collision meshes; --reference visual sees it.
  std::string gripper = test::shared_path(
      "robots/robotiq_2f85/robotiq_2f_85_gripper_visualization/urdf/robotiq_arg2f_85_model.urdf");
  if (gripper.empty()) return;
  CheckOptions o = quick(300);
  o.reference = CheckReference::visual;
  CHECK(check_robot(gripper, gripper, o).violations > 0);
}

TEST_CASE("check: a real robot with its meshes scaled down is caught", "[check]") {
  std::string hexapod = test::shared_path("robots/jpl_athlete_t12/urdf/T12/urdf/T12.URDF");
  if (hexapod.empty()) return;
  std::ifstream in(hexapod, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  std::string text = ss.str(), meshes = fs::path(hexapod).parent_path().parent_path().string();
  std::string shrunk;
  for (std::size_t pos = 0;;) {
    std::size_t at = text.find("filename=\"../meshes/", pos);
    if (at == std::string::npos) {
      shrunk += text.substr(pos);
      break;
    }
    std::size_t end = text.find('"', at + 11);
    shrunk += text.substr(pos, at - pos) + "scale=\"0.99 0.99 0.99\" filename=\"" + meshes +
              text.substr(at + 12, end - at - 12) + "\"";
    pos = end + 1;
  }
  TempDir dir("safehull_test_check");
  write(dir / "shrunk.urdf", shrunk);
  CheckReport r = check_robot(hexapod, dir / "shrunk.urdf", quick(300));
  std::size_t failing = 0;
  for (const LinkCheck& l : r.links) failing += l.violations > 0;
  CHECK(failing >= r.links.size() / 2);
}

TEST_CASE("check: robots converted by safehull urdf pass, within their bounds",
          "[check][convert][slow]") {
  std::vector<SharedRobot> robots = shared_robots();
  std::string demo = std::string(SAFEHULL_SOURCE_DIR) + "/models/demo_arm/demo_arm.urdf";
  if (fs::exists(demo)) robots.push_back({"demo_arm", demo, {}});
  for (const SharedRobot& robot : robots) {
    INFO(robot.name);
    TempDir dir("safehull_test_check");
    std::string out, report = dir / "report.json";
    int status = run_cli("urdf " + robot.urdf + " " + (dir / "out") + " --quiet --report " +
                             report + package_args(robot),
                         &out);
    if (status == 2 && out.find("unknown command") != std::string::npos) {
      WARN("skipped: safehull urdf is not there yet");
      return;
    }
    REQUIRE(status == 0);
    std::string converted;
    for (const auto& entry : fs::directory_iterator(dir.path / "out"))
      if (entry.path().extension() == ".urdf") converted = entry.path().string();
    REQUIRE(!converted.empty());
    CheckOptions o = quick(300);
    o.package_paths = robot.packages;
    o.bound_report = report;
    CheckReport r = check_robot(robot.urdf, converted, o);
    for (const LinkCheck& l : r.links) {
      INFO(l.name << ": " << l.status << ", worst " << l.worst_violation);
      CHECK(l.violations == 0);
      CHECK(l.query_errors == 0);
      CHECK(l.within_bound);
    }
  }
}
