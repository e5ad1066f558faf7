// convert_urdf and `safehull urdf`: whole robots converted; the promise checked independently.
//
// Containment: in each link's frame, points sampled on the link's original meshes (moved by their
// origins) must lie in some output hull: half-spaces of the hull's faces written here, and the
// test support's winding number where sliver faces make half-spaces noisy (never the library's
// code). Each hull is checked convex, and the reported distance bound is checked against sampled
// output points. The document: input and output compared as DOMs with mesh collisions removed must
// be equal (kept relative mesh filenames compared by the file they name). The output must pass
// urdfdom's check_urdf when it is installed.
#include <sys/wait.h>
#include <tinyxml2.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include "checkers.hpp"
#include "safehull/error.hpp"
#include "safehull/io.hpp"
#include "safehull/urdf.hpp"
#include "shapes.hpp"
#include "shared_data.hpp"
#include "temp_dir.hpp"

namespace fs = std::filesystem;
using namespace safehull;

namespace {

using TempDir = safehull::test::TempDir;

void write(const fs::path& p, const std::string& text) {
  safehull::test::write_text(p, text);
}

std::string read(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// An L-shaped closed solid (two boxes fused), as ASCII STL with coordinates in millimetres.
std::string l_shape_stl() {
  // Outline in the xz plane extruded along y: (0,0) (30,0) (30,10) (10,10) (10,40) (0,40).
  const double xs[6] = {0, 30, 30, 10, 10, 0}, zs[6] = {0, 0, 10, 10, 40, 40};
  std::vector<Vec3> lo, hi;
  for (int i = 0; i < 6; ++i)
    lo.push_back(Vec3(xs[i], 0, zs[i])), hi.push_back(Vec3(xs[i], 20, zs[i]));
  std::vector<std::array<Vec3, 3>> tris;
  // Caps: a fan from the corner at the origin covers the L exactly (every triangle lies inside).
  const int caps[4][3] = {{0, 1, 2}, {0, 2, 3}, {0, 3, 4}, {0, 4, 5}};
  for (auto& c : caps) {
    tris.push_back({lo[c[0]], lo[c[1]], lo[c[2]]});
    tris.push_back({hi[c[0]], hi[c[2]], hi[c[1]]});
  }
  for (int i = 0; i < 6; ++i) {
    int j = (i + 1) % 6;
    tris.push_back({lo[i], hi[i], hi[j]});
    tris.push_back({lo[i], hi[j], lo[j]});
  }
  std::string s = "solid l\n";
  for (auto& t : tris) {
    s += "facet normal 0 0 0\nouter loop\n";
    for (auto& v : t)
      s += "vertex " + std::to_string(v.x()) + " " + std::to_string(v.y()) + " " +
           std::to_string(v.z()) + "\n";
    s += "endloop\nendfacet\n";
  }
  return s + "endsolid l\n";
}

// ---- Independent convexity and containment ------------------------------------------------------

struct Plane {
  Vec3 n;
  double d;
};

// Face planes; faces whose height is below `sliver` are left out (their normals are noise).
std::vector<Plane> planes_of(const Mesh& hull, double sliver = 0) {
  std::vector<Plane> planes;
  for (const Triangle& t : hull.triangles) {
    const Vec3 &a = hull.vertices[t[0]], &b = hull.vertices[t[1]], &c = hull.vertices[t[2]];
    Vec3 n = (b - a).cross(c - a);
    const double longest = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
    if (n.norm() == 0 || n.norm() <= sliver * longest) continue;
    n.normalize();
    planes.push_back({n, n.dot(a)});
  }
  return planes;
}

bool inside(const std::vector<Plane>& planes, const Vec3& p, double tol) {
  for (const Plane& pl : planes)
    if (pl.n.dot(p) - pl.d > tol) return false;
  return true;
}

// The link's meshes in the link frame (original collisions, or visuals), concatenated.
Mesh link_meshes(const Link& link, bool visual) {
  Mesh all;
  for (const GeometryElement& e : visual ? link.visuals : link.collisions) {
    if (e.geometry.kind != Geometry::Kind::mesh || e.geometry.path.empty()) continue;
    Mesh m = load_geometry_mesh(e.geometry);
    const int offset = static_cast<int>(all.vertices.size());
    for (const Vec3& v : m.vertices) all.vertices.push_back(e.origin * v);
    for (const Triangle& t : m.triangles)
      all.triangles.push_back({t[0] + offset, t[1] + offset, t[2] + offset});
  }
  return all;
}

struct Containment {
  std::size_t links = 0, points = 0, violations = 0, nonconvex = 0;
  double worst = 0;            ///< largest violation / link diagonal
  std::size_t over_bound = 0;  ///< links whose output strays farther than the reported bound
};

// For every link with original meshes: every sampled point in some output hull.
Containment check_containment(const Robot& input, const Robot& output, bool visual,
                              std::size_t samples, const ConversionReport* report = nullptr) {
  Containment result;
  std::map<std::string, double> bounds;
  if (report)
    for (const LinkReport& l : report->links) bounds[l.link] = l.distance_bound;
  std::map<std::string, const Link*> out_links;
  for (const Link& l : output.links) out_links[l.name] = &l;
  for (const Link& link : input.links) {
    Mesh original = link_meshes(link, visual);
    if (original.triangles.empty()) continue;
    const Link* converted = out_links.at(link.name);
    ++result.links;
    const double diag = diagonal(original), tol = 1e-6 * diag;
    std::vector<std::vector<Plane>> hulls;
    std::vector<Mesh> hull_meshes;
    std::vector<Vec3> hull_points;  // on the output surfaces, for the distance bound
    LoadOptions exact;
    exact.weld_tolerance = -1;  // the files' own vertices: welding could move a sliver's plane
    for (const GeometryElement& e : converted->collisions) {
      if (e.geometry.kind != Geometry::Kind::mesh) continue;
      Mesh hull = load_geometry_mesh(e.geometry, exact);
      for (Vec3& v : hull.vertices) v = e.origin * v;
      hull_meshes.push_back(hull);
      std::vector<Vec3> on = test::sample_surface(hull, 200, 11);
      hull_points.insert(hull_points.end(), on.begin(), on.end());
      hull_points.insert(hull_points.end(), hull.vertices.begin(), hull.vertices.end());
      hulls.push_back(planes_of(hull));
      // Convex and outward: every vertex on the inner side of every (well-shaped) face plane.
      const std::vector<Plane> solid_faces = planes_of(hull, 1e-6 * diag);
      for (const Vec3& v : hull.vertices)
        if (!inside(solid_faces, v, tol)) {
          ++result.nonconvex;
          break;
        }
    }
    if (bounds.count(link.name)) {
      // The reported bound is certified: no output surface point outside the input is farther
      // from it (points inside a closed input cost a probe outside it nothing; real files store
      // closed parts inside out, so inside is taken per part, whatever its orientation).
      const double measured = test::max_distance_outside_components(original, hull_points);
      if (measured > bounds[link.name] + 1e-9 * diag) ++result.over_bound;
    }
    std::vector<Vec3> points = test::sample_surface(original, samples, 7);
    points.insert(points.end(), original.vertices.begin(), original.vertices.end());
    for (const Vec3& p : points) {
      ++result.points;
      bool in = false;
      double best = 1e300;
      for (const auto& h : hulls) {
        if (inside(h, p, tol)) {
          in = true;
          break;
        }
        double excess = 0;
        for (const Plane& pl : h) excess = std::max(excess, pl.n.dot(p) - pl.d);
        best = std::min(best, excess);
      }
      // Half-spaces are fast but sliver faces make them noisy: the winding number decides.
      for (std::size_t h = 0; h < hull_meshes.size() && !in; ++h)
        in = test::inside_or_on(hull_meshes[h], p, tol);
      if (!in) {
        ++result.violations;
        result.worst = std::max(result.worst, best / diag);
      }
    }
  }
  return result;
}

// ---- Document comparison ------------------------------------------------------------------------

bool is_mesh_collision(const tinyxml2::XMLElement* e) {
  if (std::string(e->Name()) != "collision") return false;
  const tinyxml2::XMLElement* g = e->FirstChildElement("geometry");
  const tinyxml2::XMLElement* s = g ? g->FirstChildElement() : nullptr;
  return s && std::string(s->Name()) == "mesh";
}

void strip_mesh_collisions(tinyxml2::XMLDocument& doc) {
  tinyxml2::XMLElement* robot = doc.RootElement();
  for (tinyxml2::XMLElement* link = robot->FirstChildElement("link"); link;
       link = link->NextSiblingElement("link")) {
    std::vector<tinyxml2::XMLElement*> gone;
    for (tinyxml2::XMLElement* c = link->FirstChildElement("collision"); c;
         c = c->NextSiblingElement("collision"))
      if (is_mesh_collision(c)) gone.push_back(c);
    for (auto* c : gone) link->DeleteChild(c);
  }
}

// Structural equality; mesh filenames that differ must name the same file.
std::string compare_nodes(const tinyxml2::XMLNode* a, const tinyxml2::XMLNode* b,
                          const std::string& urdf_a, const std::string& urdf_b,
                          const ResolveOptions& resolve) {
  if (!a || !b) return a || b ? "node count differs" : "";
  if (std::string(a->Value() ? a->Value() : "") != std::string(b->Value() ? b->Value() : ""))
    return std::string("'") + a->Value() + "' vs '" + b->Value() + "'";
  if (bool(a->ToElement()) != bool(b->ToElement()) ||
      bool(a->ToComment()) != bool(b->ToComment()) || bool(a->ToText()) != bool(b->ToText()))
    return "node kinds differ at " + std::string(a->Value());
  if (const tinyxml2::XMLElement* ea = a->ToElement()) {
    const tinyxml2::XMLElement* eb = b->ToElement();
    const tinyxml2::XMLAttribute *x = ea->FirstAttribute(), *y = eb->FirstAttribute();
    for (; x && y; x = x->Next(), y = y->Next()) {
      if (std::string(x->Name()) != y->Name())
        return "attribute order at " + std::string(ea->Name());
      if (std::string(x->Value()) == y->Value()) continue;
      if (std::string(ea->Name()) == "mesh" && std::string(x->Name()) == "filename") {
        std::error_code ec;
        if (fs::equivalent(resolve_mesh_path(x->Value(), urdf_a, resolve),
                           resolve_mesh_path(y->Value(), urdf_b, resolve), ec))
          continue;
      }
      return std::string(ea->Name()) + " " + x->Name() + ": '" + x->Value() + "' vs '" +
             y->Value() + "'";
    }
    if (x || y) return "attribute count at " + std::string(ea->Name());
  }
  const tinyxml2::XMLNode *ca = a->FirstChild(), *cb = b->FirstChild();
  for (; ca && cb; ca = ca->NextSibling(), cb = cb->NextSibling()) {
    std::string d = compare_nodes(ca, cb, urdf_a, urdf_b, resolve);
    if (!d.empty()) return d;
  }
  return ca || cb ? "child count differs under " + std::string(a->Value() ? a->Value() : "") : "";
}

std::string document_difference(const std::string& input, const std::string& output,
                                const ResolveOptions& resolve) {
  tinyxml2::XMLDocument a, b;
  if (a.LoadFile(input.c_str()) != tinyxml2::XML_SUCCESS) return "input does not parse";
  if (b.LoadFile(output.c_str()) != tinyxml2::XML_SUCCESS) return "output does not parse";
  strip_mesh_collisions(a);
  strip_mesh_collisions(b);
  return compare_nodes(&a, &b, input, output, resolve);
}

bool check_urdf_available() {
  return std::system("command -v check_urdf >/dev/null 2>&1") == 0;
}

int check_urdf(const std::string& path) {
  return std::system(("check_urdf '" + path + "' >/dev/null 2>&1").c_str());
}

std::map<std::string, std::string> files_under(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) files[fs::relative(e.path(), dir).string()] = read(e.path());
  return files;
}

struct RobotCase {
  std::string name, urdf;
  ConvertOptions options;
  bool visual = false;
};

// Convert, then check everything the rewriter promises for one robot; returns the report.
ConversionReport convert_and_check(const RobotCase& c, const fs::path& out, double* seconds) {
  const auto t0 = std::chrono::steady_clock::now();
  ConversionReport report = convert_urdf(c.urdf, out.string(), c.options);
  *seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  INFO(c.name);
  REQUIRE(fs::is_regular_file(report.output_urdf));
  CHECK(fs::path(report.output_urdf).parent_path() == out);
  if (check_urdf_available()) CHECK(check_urdf(report.output_urdf) == 0);
  CHECK(document_difference(c.urdf, report.output_urdf, c.options.resolve) == "");
  Robot input = read_robot(c.urdf, c.options.resolve);
  Robot output = read_robot(report.output_urdf, c.options.resolve);
  Containment k = check_containment(input, output, c.visual, 3000, &report);
  INFO("links " << k.links << " points " << k.points << " worst " << k.worst);
  CHECK(k.links > 0);
  CHECK(k.violations == 0);
  CHECK(k.nonconvex == 0);
  CHECK(k.over_bound == 0);
  // Every new collision references a file inside OUTPUT_DIR, one hull per file, no scale.
  for (const Link& l : output.links)
    for (const GeometryElement& e : l.collisions)
      if (e.geometry.kind == Geometry::Kind::mesh) {
        CHECK(e.geometry.scale == Vec3::Ones());
        const std::string rel = fs::relative(e.geometry.path, out).string();
        CHECK(rel.rfind("meshes/", 0) == 0);
      }
  return report;
}

std::string shared_robot(const std::string& which) {
  if (which == "abb")
    return test::shared_path("robots/abb_irb2400/abb_irb2400_support/urdf/irb2400.urdf");
  if (which == "t12") return test::shared_path("robots/jpl_athlete_t12/urdf/T12/urdf/T12.URDF");
  return test::shared_path(
      "robots/robotiq_2f85/robotiq_2f_85_gripper_visualization/urdf/"
      "robotiq_arg2f_85_model.urdf");
}

}  // namespace

TEST_CASE("sanitize_name keeps [A-Za-z0-9_-] only", "[urdf][names]") {
  CHECK(sanitize_name("../../x") == "______x");
  CHECK(sanitize_name("") == "unnamed");
  CHECK(sanitize_name("-rf") == "_rf");
  CHECK(sanitize_name("a b/c\\d") == "a_b_c_d");
  CHECK(sanitize_name(std::string(300, 'a')).size() <= 64);
}

TEST_CASE("convert: the industrial arm through --package-path", "[urdf][convert][shared]") {
  RobotCase c{"abb_irb2400", shared_robot("abb"), {}, false};
  if (c.urdf.empty()) return;
  c.options.resolve.package_paths = {
      {"abb_irb2400_support", test::shared_path("robots/abb_irb2400/abb_irb2400_support")}};
  c.options.resolve.search_upward = false;
  c.options.resolve.use_environment = false;
  TempDir dir("safehull_test_urdf");
  double seconds = 0;
  ConversionReport report = convert_and_check(c, dir.path / "out", &seconds);
  CHECK(report.links.size() >= 7);
  for (const LinkReport& l : report.links) {
    CHECK(l.hulls >= 1);
    CHECK(l.hulls <= c.options.max_hulls);
    CHECK(l.distance_bound >= 0);
  }
  // Byte-identical whatever the thread count.
  c.options.jobs = 1;
  ConversionReport one = convert_urdf(c.urdf, (dir.path / "one").string(), c.options);
  c.options.jobs = 3;
  ConversionReport three = convert_urdf(c.urdf, (dir.path / "three").string(), c.options);
  CHECK(files_under(dir.path / "one") == files_under(dir.path / "three"));
  CHECK(files_under(dir.path / "one") == files_under(dir.path / "out"));
  // package:// output.
  c.options.package = "my_robot_safe";
  convert_urdf(c.urdf, (dir.path / "pkg").string(), c.options);
  const std::string text = read(dir.path / "pkg" / "abb_irb2400.urdf");
  CHECK(text.find("package://my_robot_safe/meshes/") != std::string::npos);
  ResolveOptions r;
  r.package_paths = {{"my_robot_safe", (dir.path / "pkg").string()},
                     c.options.resolve.package_paths[0]};
  CHECK_NOTHROW(read_robot((dir.path / "pkg" / "abb_irb2400.urdf").string(), r));
}

TEST_CASE("convert: the 37-link hexapod, relative paths, shared meshes",
          "[urdf][convert][shared]") {
  RobotCase c{"jpl_athlete_t12", shared_robot("t12"), {}, false};
  if (c.urdf.empty()) return;
  TempDir dir("safehull_test_urdf");
  double seconds = 0;
  ConversionReport report = convert_and_check(c, dir.path / "out", &seconds);
  WARN("hexapod converted in " << seconds << " s");
  CHECK(report.links.size() == 37);
  // Six identical legs: each distinct file content is processed once.
  CHECK(report.unique_meshes == 7);
  // Light at the defaults (the vertex budget): 5x fewer vertices than the input's welded
  // collision meshes, still containing them.
  std::size_t in_vertices = 0, out_vertices = 0;
  for (const LinkReport& l : report.links)
    in_vertices += l.input_vertices, out_vertices += l.vertices;
  INFO("input vertices " << in_vertices << ", output " << out_vertices);
  CHECK(out_vertices * 5 <= in_vertices);
  // Without the budget, only the hull caps limit the result; the promise holds the same.
  c.options.vertex_ratio = 0;
  ConversionReport tight = convert_and_check(c, dir.path / "tight", &seconds);
  for (const LinkReport& l : tight.links) CHECK(l.hulls <= c.options.max_hulls);
  // Kept visual meshes still name the same files from the new location (checked in the DOM
  // comparison); and the new URDF is not written beside the input.
  CHECK(!fs::equivalent(report.output_urdf, c.urdf));
}

TEST_CASE("convert: the gripper from its visual meshes (mm DAEs with scale)",
          "[urdf][convert][shared]") {
  RobotCase c{"robotiq_2f85", shared_robot("robotiq"), {}, true};
  if (c.urdf.empty()) return;
  c.options.source = ConvertSource::visual;
  // Kept visuals stay package:// URIs: reading the output back needs the package's folder.
  c.options.resolve.package_paths = {
      {"robotiq_2f_85_gripper_visualization",
       test::shared_path("robots/robotiq_2f85/robotiq_2f_85_gripper_visualization")}};
  TempDir dir("safehull_test_urdf");
  double seconds = 0;
  ConversionReport report = convert_and_check(c, dir.path / "out", &seconds);
  WARN("gripper (visual) converted in " << seconds << " s");
  CHECK(report.links.size() >= 9);
  // The new collisions sit in the link frame.
  Robot output = read_robot(report.output_urdf, c.options.resolve);
  for (const Link& l : output.links)
    for (const GeometryElement& e : l.collisions)
      if (e.geometry.kind == Geometry::Kind::mesh)
        CHECK(e.origin.isApprox(Eigen::Isometry3d::Identity()));
}

TEST_CASE("convert: the demo robot", "[urdf][convert][demo][slow]") {
  const fs::path urdf = fs::path(SAFEHULL_SOURCE_DIR) / "models" / "demo_arm" / "demo_arm.urdf";
  if (!fs::exists(urdf)) {
    WARN("skipped: " << urdf.string() << " is absent");
    return;
  }
  RobotCase c{"demo_arm", urdf.string(), {}, false};
  TempDir dir("safehull_test_urdf");
  double seconds = 0;
  ConversionReport report = convert_and_check(c, dir.path / "out", &seconds);
  WARN("demo converted in " << seconds << " s");
  CHECK(!report.links.empty());
}

TEST_CASE("convert: document kept, primitives kept, names, mode mesh", "[urdf][convert]") {
  TempDir dir("safehull_test_urdf");
  write(dir.path / "in" / "meshes" / "l.stl", l_shape_stl());
  const std::string urdf = (dir.path / "in" / "robot.urdf").string();
  write(urdf,
        "<?xml version=\"1.0\"?>\r\n<!-- top comment -->\r\n"
        "<robot name=\"../../evil/bot\" "
        "xmlns:xacro=\"http://ros.org/wiki/xacro\">\r\n"
        "  <link name=\"../../x\">\r\n"
        "    <visual><origin xyz=\"0 0 0.1\"/><geometry><mesh "
        "filename=\"meshes/l.stl\" "
        "scale=\"0.001 0.001 0.001\"/></geometry></visual>\r\n"
        "    <collision name=\"body\"><origin xyz=\"0.1 0 0\" rpy=\"0.3 -0.2 "
        "1.1\"/><geometry>"
        "<mesh filename=\"meshes/l.stl\" scale=\"0.001 0.002 "
        "0.001\"/></geometry></collision>\r\n"
        "    <collision><geometry><box size=\"0.1 0.1 "
        "0.1\"/></geometry></collision>\r\n"
        "    <collision><origin xyz=\"0 0.2 0\"/><geometry><mesh "
        "filename=\"meshes/l.stl\" "
        "scale=\"0.001 0.001 0.001\"/></geometry></collision>\r\n"
        "    <xacro:property name=\"p\" value=\"1\"/>\r\n"
        "  </link>\r\n"
        "  <link name=\"x\"><collision><geometry><mesh filename=\"meshes/l.stl\" "
        "scale=\"0.001 0.001 0.001\"/></geometry></collision></link>\r\n"
        "  <joint name=\"j\" type=\"fixed\"><parent link=\"../../x\"/><child "
        "link=\"x\"/></joint>\r\n"
        "  <gazebo reference=\"x\"><mu1>0.5</mu1><!-- inner comment "
        "--></gazebo>\r\n"
        "  <transmission "
        "name=\"t\"><type>transmission_interface/SimpleTransmission</type>"
        "</transmission>\r\n"
        "</robot>\r\n");
  const fs::path out = dir.path / "out";
  for (ConvertMode mode : {ConvertMode::hulls, ConvertMode::mesh}) {
    ConvertOptions o;
    o.mode = mode;
    fs::remove_all(out);
    ConversionReport report = convert_urdf(urdf, out.string(), o);
    // Only OUTPUT_DIR was written to; the robot's name gave a flat file name.
    for (auto& e : fs::recursive_directory_iterator(dir.path)) {
      const std::string rel = fs::relative(e.path(), dir.path).generic_string();
      CHECK((rel.rfind("in", 0) == 0 || rel.rfind("out", 0) == 0));
    }
    CHECK(fs::path(report.output_urdf).parent_path() == out);
    CHECK(fs::path(report.output_urdf).filename() == "______evil_bot.urdf");
    for (auto& e : fs::recursive_directory_iterator(out)) {
      const std::string name = e.path().filename().string();
      for (char ch : name)
        CHECK((std::isalnum((unsigned char)ch) || ch == '_' || ch == '-' || ch == '.'));
    }
    if (check_urdf_available()) CHECK(check_urdf(report.output_urdf) == 0);
    CHECK(document_difference(urdf, report.output_urdf, {}) == "");
    const std::string text = read(report.output_urdf);
    CHECK(text.find("top comment") != std::string::npos);
    CHECK(text.find("inner comment") != std::string::npos);
    Robot in = read_robot(urdf, {}), got = read_robot(report.output_urdf, {});
    REQUIRE(got.links.size() == 2);
    // Two mesh collisions of link ../../x, different scales: two distinct meshes, unique names.
    std::set<std::string> names;
    std::size_t boxes = 0;
    for (const GeometryElement& e : got.links[0].collisions) {
      if (e.geometry.kind == Geometry::Kind::box) ++boxes;
      CHECK(names.insert(e.name).second);
    }
    CHECK(boxes == 1);
    if (mode == ConvertMode::hulls) {
      CHECK(names.count("body_hull_0") == 1);
      Containment k = check_containment(in, got, false, 3000);
      CHECK(k.links == 2);
      CHECK(k.violations == 0);
      CHECK(k.nonconvex == 0);
    } else {
      // One closed bounding mesh per collision mesh: contains the original by winding number.
      CHECK(names.count("body_bounding_mesh") == 1);
      for (std::size_t li = 0; li < 2; ++li) {
        Mesh original = link_meshes(in.links[li], false);
        Mesh bound;
        for (const GeometryElement& e : got.links[li].collisions) {
          if (e.geometry.kind != Geometry::Kind::mesh) continue;
          Mesh m = load_geometry_mesh(e.geometry);
          const int offset = (int)bound.vertices.size();
          for (const Vec3& v : m.vertices) bound.vertices.push_back(e.origin * v);
          for (const Triangle& t : m.triangles)
            bound.triangles.push_back({t[0] + offset, t[1] + offset, t[2] + offset});
        }
        std::vector<Vec3> points = test::sample_surface(original, 2000, 3);
        CHECK(test::max_distance_outside(bound, points) <= 1e-6 * diagonal(original));
      }
    }
    // The second link reuses the first link's identical mesh (same content and scale).
    CHECK(report.unique_meshes == 2);
  }
}

TEST_CASE("convert: an open mesh's wrapper is reduced to a vertex count, still containing it",
          "[urdf][convert]") {
  // An open cap of a sphere: repair wraps it in voxels (thousands of vertices), where the
  // epsilon stop alone would keep most of them.
  Mesh sphere = test::icosphere(2), cap;
  cap.vertices = sphere.vertices;
  for (const Triangle& t : sphere.triangles)
    if (sphere.vertices[t[0]].z() + sphere.vertices[t[1]].z() + sphere.vertices[t[2]].z() < 1.0)
      cap.triangles.push_back(t);
  TempDir dir("safehull_test_urdf");
  save_mesh((dir.path / "cap.obj").string(), cap);
  write(dir.path / "r.urdf",
        "<robot name=\"r\"><link name=\"a\"><collision><geometry><mesh filename=\"cap.obj\"/>"
        "</geometry></collision></link></robot>");
  ConvertOptions o;
  o.mode = ConvertMode::mesh;
  o.epsilon = 0.04;  // a 2% wrapper: small enough a test, still far more vertices than the cap
  ConversionReport report =
      convert_urdf((dir.path / "r.urdf").string(), (dir.path / "out").string(), o);
  REQUIRE(report.links.size() == 1);
  const Mesh welded = load_mesh((dir.path / "cap.obj").string());
  Mesh out;
  for (const auto& e : fs::directory_iterator(dir.path / "out" / "meshes"))
    out = load_mesh(e.path().string());
  INFO(welded.vertices.size() << " input vertices, " << out.vertices.size() << " output");
  CHECK(out.vertices.size() <= std::max<std::size_t>(2000, 2 * welded.vertices.size()));
  CHECK(analyse_topology(out).boundary_edges == 0);
  const std::vector<Vec3> samples = test::sample_surface(welded, 3000, 5);
  CHECK(test::max_distance_outside(out, samples) <= 1e-6 * diagonal(welded));
  CHECK(report.links[0].distance_bound > 0);
}

TEST_CASE("convert: mode mesh of an open cup stays within epsilon, repair distance included",
          "[urdf][convert][shell]") {
  // A thin shell lies part_extra off the cup: its bounding mesh gets epsilon less that, so the
  // certified bound against the cup itself stays within epsilon.
  const Mesh open = test::cut_above(test::box(Vec3(1, 1, 1), 4), 0.49);
  TempDir dir("safehull_test_urdf");
  save_mesh((dir.path / "cup.obj").string(), open);
  write(dir.path / "r.urdf",
        "<robot name=\"r\"><link name=\"a\"><collision><geometry><mesh filename=\"cup.obj\"/>"
        "</geometry></collision></link></robot>");
  for (double epsilon : {0.005, 0.02}) {
    INFO("epsilon " << epsilon);
    ConvertOptions o;
    o.mode = ConvertMode::mesh;
    o.epsilon = epsilon;
    const fs::path out = dir.path / "out";
    fs::remove_all(out);
    ConversionReport report = convert_urdf((dir.path / "r.urdf").string(), out.string(), o);
    REQUIRE(report.links.size() == 1);
    const double diag = report.links[0].diagonal;
    CHECK(report.links[0].distance_bound > 0.0);
    CHECK(report.links[0].distance_bound <= epsilon * diag);
    const Mesh welded = load_mesh((dir.path / "cup.obj").string());
    Mesh bound;
    for (const auto& e : fs::directory_iterator(out / "meshes"))
      bound = load_mesh(e.path().string());
    CHECK(test::max_distance_outside(bound, test::sample_surface(welded, 2000, 4)) <= 1e-6 * diag);
    CHECK(test::max_distance_to(welded, test::sample_surface(bound, 2000, 5)) <=
          report.links[0].distance_bound * (1 + 1e-9));
  }
}

TEST_CASE("convert: clear errors, nothing written", "[urdf][convert][errors]") {
  TempDir dir("safehull_test_urdf");
  write(dir.path / "l.stl", l_shape_stl());
  auto attempt = [&](const std::string& name, const std::string& body, bool skip = false) {
    const std::string urdf = (dir.path / (name + ".urdf")).string();
    write(urdf, body);
    ConvertOptions o;
    o.skip_missing = skip;
    const fs::path out = dir.path / ("out_" + name);
    std::string message;
    try {
      convert_urdf(urdf, out.string(), o);
    } catch (const Error& e) {
      message = e.what();
    }
    if (!message.empty()) CHECK(!fs::exists(out));
    return message;
  };
  auto robot = [](const std::string& geometry) {
    return "<robot name=\"r\"><link name=\"arm\"><collision><geometry>" + geometry +
           "</geometry></collision></link></robot>";
  };
  auto has = [](const std::string& s, const std::string& part) {
    INFO(s);
    return s.find(part) != std::string::npos;
  };
  const std::string missing = attempt("missing", robot("<mesh filename=\"no/such.stl\"/>"));
  CHECK(has(missing, "link 'arm'"));
  CHECK(has(missing, "no/such.stl"));
  CHECK(has(attempt("broken", "<robot name=\"r\"><link name=\"a\"></robot>"), "broken XML"));
  CHECK(has(attempt("scale", robot("<mesh filename=\"l.stl\" scale=\"1 1\"/>")), "scale"));
  // Numbers and scaled coordinates beyond 1e18 (a wrong scale or unit) are refused.
  CHECK(has(attempt("huge", robot("<mesh filename=\"l.stl\" scale=\"1e300 1 1\"/>")), "1e300"));
  write(dir.path / "big.obj",
        "v 0 0 0\nv 1e10 0 0\nv 0 1e10 0\nv 0 0 1e10\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n");
  const std::string scaled =
      attempt("scaled", robot("<mesh filename=\"big.obj\" scale=\"1e9 1 1\"/>"));
  CHECK(has(scaled, "big.obj"));
  CHECK(has(scaled, "beyond 1e18"));
  CHECK(has(attempt("huge_box", robot("<box size=\"1e300 1 1\"/>")), "beyond 1e18"));
  CHECK(has(attempt("unknown", robot("<capsule radius=\"1\" length=\"2\"/>")), "unknown geometry"));
  write(dir.path / "bad.stl", "this is not a mesh");
  CHECK(has(attempt("unreadable", robot("<mesh filename=\"bad.stl\"/>")), "bad.stl"));
  // --skip-missing: a warning, and the element kept as it was.
  const std::string skip = attempt("skip", robot("<mesh filename=\"no/such.stl\"/>"), true);
  CHECK(skip.empty());
  CHECK(has(read(dir.path / "out_skip" / "r.urdf"), "no/such.stl"));
  // A missing visual is only carried over when collisions are converted, with a warning; it is
  // an error when the visuals are the source.
  const std::string stale =
      "<robot name=\"r\"><link name=\"arm\"><visual><geometry><mesh filename=\"gone.dae\"/>"
      "</geometry></visual><collision><geometry><mesh filename=\"l.stl\"/></geometry>"
      "</collision></link></robot>";
  write(dir.path / "stale.urdf", stale);
  ConversionReport carried =
      convert_urdf((dir.path / "stale.urdf").string(), (dir.path / "out_stale").string());
  REQUIRE(carried.warnings.size() == 1);
  CHECK(has(carried.warnings[0], "gone.dae"));
  CHECK(has(read(dir.path / "out_stale" / "r.urdf"), "gone.dae"));
  ConvertOptions from_visual;
  from_visual.source = ConvertSource::visual;
  CHECK_THROWS_AS(convert_urdf((dir.path / "stale.urdf").string(),
                               (dir.path / "out_stale_visual").string(), from_visual),
                  Error);
  CHECK(!fs::exists(dir.path / "out_stale_visual"));
  // The input is never overwritten: OUTPUT_DIR holding the input's own name is refused.
  write(dir.path / "self" / "r.urdf", robot("<mesh filename=\"../l.stl\"/>"));
  const std::string before = read(dir.path / "self" / "r.urdf");
  CHECK_THROWS_AS(
      convert_urdf((dir.path / "self" / "r.urdf").string(), (dir.path / "self").string()), Error);
  CHECK(read(dir.path / "self" / "r.urdf") == before);
}

TEST_CASE("convert: --source visual warns about a link with no collision mesh to replace",
          "[urdf][convert]") {
  TempDir dir("safehull_test_urdf");
  write(dir.path / "l.stl", l_shape_stl());
  // Link a has no collision at all, link b only a box smaller than its visual: neither was
  // converted, silently, although --source visual promises collisions containing the visuals.
  write(dir.path / "v.urdf",
        "<robot name=\"v\"><link name=\"a\"><visual><geometry><mesh filename=\"l.stl\"/>"
        "</geometry></visual></link><link name=\"b\"><visual><geometry><mesh "
        "filename=\"l.stl\"/></geometry></visual><collision><geometry><box size=\"1 1 1\"/>"
        "</geometry></collision></link></robot>");
  ConvertOptions o;
  o.source = ConvertSource::visual;
  const ConversionReport r =
      convert_urdf((dir.path / "v.urdf").string(), (dir.path / "out").string(), o);
  CHECK(r.links.empty());
  REQUIRE(r.warnings.size() == 2);
  CHECK(r.warnings[0].find("link 'a'") != std::string::npos);
  CHECK(r.warnings[1].find("link 'b'") != std::string::npos);
  CHECK(r.warnings[1].find("no collision mesh") != std::string::npos);
}

TEST_CASE("safehull urdf: command line, report, exit codes", "[urdf][cli]") {
  const char* binary = std::getenv("SAFEHULL_BINARY");
  const std::string exe = binary && *binary ? binary : SAFEHULL_BINARY;
  if (!fs::exists(exe)) {
    WARN("skipped: no safehull binary at " << exe);
    return;
  }
  TempDir dir("safehull_test_urdf");
  write(dir.path / "l.stl", l_shape_stl());
  write(dir.path / "r.urdf",
        "<robot name=\"r\"><link name=\"a\"><collision><geometry><mesh "
        "filename=\"l.stl\" scale=\"0.001 0.001 0.001\"/></geometry>"
        "</collision></link></robot>");
  const std::string out = (dir.path / "out").string(), report = (dir.path / "report.json").string();
  const std::string cmd = "'" + exe + "' urdf '" + (dir.path / "r.urdf").string() + "' '" + out +
                          "' --jobs 2 --max-hulls 4 --report '" + report + "' > '" +
                          (dir.path / "stdout").string() + "' 2>&1";
  REQUIRE(std::system(cmd.c_str()) == 0);
  CHECK(read(dir.path / "stdout").find("links converted") != std::string::npos);
  const std::string json = read(report);
  for (const char* key : {"\"link\": \"a\"", "\"input_triangles\"", "\"hulls\"", "\"vertices\"",
                          "\"distance_bound\"", "\"seconds\""})
    CHECK(json.find(key) != std::string::npos);
  // --quiet prints nothing; a bad option is a usage error (2); a missing mesh an error (1).
  const std::string quiet = "'" + exe + "' urdf '" + (dir.path / "r.urdf").string() + "' '" + out +
                            "' --quiet > '" + (dir.path / "q").string() + "' 2>&1";
  CHECK(std::system(quiet.c_str()) == 0);
  CHECK(read(dir.path / "q").empty());
  const std::string bad = "'" + exe + "' urdf '" + (dir.path / "r.urdf").string() + "' '" + out +
                          "' --mode nope >/dev/null 2>&1";
  CHECK(WEXITSTATUS(std::system(bad.c_str())) == 2);
  write(dir.path / "m.urdf",
        "<robot name=\"m\"><link name=\"a\"><collision><geometry><mesh "
        "filename=\"gone.stl\"/></geometry></collision></link></robot>");
  const std::string miss = "'" + exe + "' urdf '" + (dir.path / "m.urdf").string() + "' '" + out +
                           "' > '" + (dir.path / "e").string() + "' 2>&1";
  CHECK(WEXITSTATUS(std::system(miss.c_str())) == 1);
  CHECK(read(dir.path / "e").find("gone.stl") != std::string::npos);
  // A report that cannot be written once failed after the robot was written: now nothing is.
  const std::string fresh = (dir.path / "fresh").string();
  const std::string unwritable = "'" + exe + "' urdf '" + (dir.path / "r.urdf").string() + "' '" +
                                 fresh + "' --report '" + (dir.path / "no" / "r.json").string() +
                                 "' > '" + (dir.path / "e").string() + "' 2>&1";
  CHECK(WEXITSTATUS(std::system(unwritable.c_str())) == 1);
  CHECK(read(dir.path / "e").find("r.json") != std::string::npos);
  CHECK(!fs::exists(fresh));
  // A report inside OUTPUT_DIR, which the conversion creates, is fine.
  const std::string inside = "'" + exe + "' urdf '" + (dir.path / "r.urdf").string() + "' '" +
                             fresh + "' --quiet --report '" + fresh + "/report.json' 2>&1";
  CHECK(std::system(inside.c_str()) == 0);
  CHECK(fs::exists(fs::path(fresh) / "report.json"));
}
