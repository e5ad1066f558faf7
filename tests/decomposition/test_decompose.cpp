// Bounding convex decomposition: the promise (every input point, surface and interior, inside the
// union of the hulls) checked with a half-space test written here, plus hull validity with FCL.
#include <fcl/geometry/shape/convex.h>
#include <catch2/catch.hpp>
#include <chrono>
#include <cstdio>
#include <memory>

#include "checkers.hpp"
#include "safehull/bounding_mesh.hpp"
#include "safehull/bounding_parts.hpp"
#include "safehull/decompose.hpp"
#include "safehull/error.hpp"
#include "safehull/io.hpp"
#include "safehull/repair.hpp"
#include "shapes.hpp"
#include "shared_data.hpp"

using namespace safehull;
using namespace safehull::test;

namespace {

// Independent point-in-convex test: on or below the plane of every face, each plane built here
// from the face's own three vertices.
struct HalfSpaces {
  std::vector<Vec3> normals;
  std::vector<double> offsets;
  Vec3 lo, hi;
};

HalfSpaces half_spaces(const Mesh& hull) {
  HalfSpaces h;
  h.lo = h.hi = hull.vertices.at(0);
  for (const Vec3& v : hull.vertices) h.lo = h.lo.cwiseMin(v), h.hi = h.hi.cwiseMax(v);
  for (const Triangle& t : hull.triangles) {
    const Vec3& a = hull.vertices[t[0]];
    const Vec3 n = (hull.vertices[t[1]] - a).cross(hull.vertices[t[2]] - a);
    if (n.norm() == 0.0) continue;  // a zero-area face bounds nothing
    h.normals.push_back(n.normalized());
    h.offsets.push_back(h.normals.back().dot(a));
  }
  return h;
}

bool inside(const HalfSpaces& h, const Vec3& p, double tol) {
  if ((p.array() < h.lo.array() - tol).any() || (p.array() > h.hi.array() + tol).any())
    return false;
  for (std::size_t i = 0; i < h.normals.size(); ++i)
    if (h.normals[i].dot(p) > h.offsets[i] + tol) return false;
  return true;
}

struct Report {
  std::size_t vertices = 0;
  double seconds = 0.0;
};

// Asserts every promise of `decompose` on one input; returns statistics for the table.
Report check(const Mesh& input, const DecomposeOptions& options, const DecomposeResult& r,
             const Mesh& original = Mesh{}) {
  const Mesh& target = original.triangles.empty() ? input : original;
  const double D = std::max(diagonal(input), diagonal(target));
  const double tol = 1e-9 * D;
  REQUIRE(!r.hulls.empty());
  REQUIRE(r.hulls.size() <= options.max_hulls);
  std::vector<HalfSpaces> spaces;
  Report report;
  for (const ConvexHull& h : r.hulls) {
    REQUIRE(h.mesh.vertices.size() <= std::max<std::size_t>(options.max_hull_vertices, 4));
    report.vertices += h.mesh.vertices.size();
    const TopologyCheck topo = check_topology(h.mesh);
    REQUIRE(topo.ok());
    REQUIRE(topo.euler_characteristic == 2);
    spaces.push_back(half_spaces(h.mesh));
    for (const Vec3& v : h.mesh.vertices) REQUIRE(inside(spaces.back(), v, tol));  // convex
    auto vertices = std::make_shared<std::vector<fcl::Vector3d>>();
    for (const Vec3& v : h.mesh.vertices) vertices->emplace_back(v.x(), v.y(), v.z());
    auto faces = std::make_shared<std::vector<int>>();
    for (const Triangle& t : h.mesh.triangles) faces->insert(faces->end(), {3, t[0], t[1], t[2]});
    const fcl::Convexd convex(vertices, static_cast<int>(h.mesh.triangles.size()), faces, true);
    REQUIRE(convex.computeVolume() > 0.0);
  }
  auto in_union = [&](const Vec3& p) {
    for (const HalfSpaces& h : spaces)
      if (inside(h, p, tol)) return true;
    return false;
  };
  // Each triangle in one hull: its three vertices in a common one.
  std::size_t triangles_out = 0;
  for (const Mesh* m : {&input, &target})
    for (const Triangle& t : m->triangles) {
      bool ok = false;
      for (const HalfSpaces& h : spaces)
        ok = ok || (inside(h, m->vertices[t[0]], tol) && inside(h, m->vertices[t[1]], tol) &&
                    inside(h, m->vertices[t[2]], tol));
      triangles_out += ok ? 0 : 1;
    }
  CHECK(triangles_out == 0);
  std::size_t surface_out = 0;
  for (const Vec3& p : sample_surface(target, 3000, 7)) surface_out += in_union(p) ? 0 : 1;
  CHECK(surface_out == 0);
  std::size_t interior_out = 0;
  for (const Vec3& p : sample_interior(input, 1500, 11)) interior_out += in_union(p) ? 0 : 1;
  CHECK(interior_out == 0);
  CHECK(r.volume_ratio >= 1.0 - 1e-9);
  return report;
}

DecomposeOptions caps(std::size_t hulls, std::size_t vertices) {
  DecomposeOptions o;
  o.max_hulls = hulls;
  o.max_hull_vertices = vertices;
  return o;
}

struct Named {
  const char* name;
  Mesh mesh;
  bool bulge_target = true;  ///< issue 4's bulge targets met (else only <= 10% is asserted)
};

std::vector<Named> shapes() {
  return {{"L", l_shape(1.0, 1.0, 2)},
          {"U", u_shape(1.0, 1.0, 2)},
          {"fork", fork_shape(1.0, 0.5, 2)},
          {"torus", torus(1.0, 0.3, 48, 16)},
          {"thin torus", torus(1.0, 0.05, 64, 8)},
          {"thin plate", thin_plate(2.0, 1.0, 0.02, 8)},
          {"hollow box", hollow_box(2.0, 1.2, 4)},
          {"open box", open_box(2.0, 1.2, 4)},
          {"plate with holes", box_with_through_holes()},
          {"icosphere", icosphere(3)},
          {"box", box(Vec3(1.0, 2.0, 0.5), 3)}};
}

// A robot part as `safehull decompose` and bench_decompose prepare it: closed parts, each
// bounded; `closed` is what the bulge is measured against.
struct PreparedPart {
  Mesh original, closed, bounding;
  double D = 0.0;
};

PreparedPart prepare_part(const std::string& path) {
  PreparedPart p;
  p.original = load_mesh(path);
  p.D = diagonal(p.original);
  RepairOptions ro;
  ro.wrapper_distance = 0.0025 * p.D;
  for (const Mesh& part : make_closed(p.original, ro).parts) {
    BoundingMeshOptions bm;
    bm.epsilon = 0.005 * p.D;
    bm.target_vertices = 3000;
    append_mesh(p.closed, part);
    append_mesh(p.bounding, bounding_mesh(part, bm).mesh);
  }
  return p;
}

// The part as `safehull decompose` prepares it: the parts' bounding meshes share one budget
// (bounding_parts) and stop at epsilon alone.
PreparedPart prepare_part_as_cli(const std::string& path) {
  PreparedPart p;
  p.original = load_mesh(path);
  p.D = diagonal(p.original);
  RepairOptions ro;
  ro.wrapper_distance = 0.0025 * p.D;
  const RepairResult repaired = make_closed(p.original, ro);
  for (const Mesh& part : repaired.parts) append_mesh(p.closed, part);
  BoundingMeshOptions bm;
  bm.epsilon = 0.005 * p.D;
  bm.certify_distance = false;
  p.bounding = bounding_parts(repaired, bm).mesh;
  return p;
}

// The largest distance outside `closed` of samples of the hull surfaces: independent of
// certified_bulge, and a lower bound of it.
double sampled_bulge(const DecomposeResult& r, const Mesh& closed) {
  std::vector<Vec3> samples;
  for (const ConvexHull& h : r.hulls)
    for (const Vec3& p : sample_surface(h.mesh, 400, 3)) samples.push_back(p);
  return max_distance_outside(closed, samples);
}

}  // namespace

TEST_CASE("decompose: generated shapes are contained, hulls valid, caps respected",
          "[decomposition]") {
  for (const auto& [hulls, verts] : {std::pair<int, int>{16, 16}, {64, 64}, {4, 8}}) {
    for (const Named& s : shapes()) {
      INFO(s.name << " at " << hulls << " hulls of " << verts << " vertices");
      const DecomposeOptions o = caps(hulls, verts);
      const DecomposeResult r = decompose(s.mesh, o);
      check(s.mesh, o, r);
      const double D = diagonal(s.mesh);
      if (hulls == 4) continue;  // containment only: no bulge target at 4 hulls of 8 vertices
      // The certified bound over the whole hull surfaces (the sample of max_bulge misses faces
      // that dive into a cavity).
      const double bulge = certified_bulge(r.hulls, s.mesh);
      CHECK(r.max_bulge <= bulge + 1e-9 * D);
      if (!s.bulge_target)
        CHECK(bulge <= 0.1 * D);
      else if (hulls == 16)
        CHECK(bulge <= 0.03 * D);
      else if (hulls == 64)
        CHECK(bulge <= 0.02 * D);
    }
  }
}

TEST_CASE("decompose: a finely meshed box is one hull of its 8 corners", "[decomposition]") {
  // Its clusters' seams are jagged, so some unions of patches have big hulls; that must not
  // stop merges that end in the box itself. (At 8 vertices a hull every union of two of the
  // last 4 patches is too big, and 4 hulls remain: known, still contained.)
  const Mesh b = box(Vec3(1.0, 2.0, 0.5), 3);
  for (const auto& [hulls, verts] : {std::pair<int, int>{16, 16}, {64, 64}, {8, 16}}) {
    INFO(hulls << " hulls of " << verts << " vertices");
    const DecomposeResult r = decompose(b, caps(hulls, verts));
    REQUIRE(r.hulls.size() == 1);
    CHECK(r.hulls[0].mesh.vertices.size() == 8);
    CHECK(r.volume_ratio == Approx(1.0).epsilon(1e-9));
  }
}

TEST_CASE("decompose: an original inside its bounding mesh is contained", "[decomposition]") {
  // The bounding mesh stand-in: a coarse sphere around a finer one and a torus inside a box.
  const Mesh inner = icosphere(4, 1.0);
  const Mesh outer = icosphere(1, 1.3);
  const DecomposeOptions o = caps(8, 16);
  const DecomposeResult r = decompose(outer, o, inner);
  check(outer, o, r, inner);

  const Mesh ring = torus(1.0, 0.25, 40, 12);
  const Mesh shell = box(Vec3(2.6, 2.6, 0.6), 2);
  const DecomposeResult r2 = decompose(shell, o, ring);
  check(shell, o, r2, ring);
}

TEST_CASE("decompose: separate components, nested shells", "[decomposition]") {
  const Mesh two = merged(icosphere(2, 0.5), translated(box(Vec3(1, 1, 1), 2), Vec3(2, 0, 0)));
  for (std::size_t hulls : {1, 2, 6}) {
    const DecomposeOptions o = caps(hulls, 16);
    check(two, o, decompose(two, o));
  }
}

TEST_CASE("decompose: deterministic output", "[decomposition]") {
  const Mesh m = fork_shape(1.0, 0.5, 2);
  const DecomposeOptions o = caps(16, 16);
  const DecomposeResult a = decompose(m, o);
  const DecomposeResult b = decompose(m, o);
  REQUIRE(a.hulls.size() == b.hulls.size());
  for (std::size_t i = 0; i < a.hulls.size(); ++i) {
    REQUIRE(a.hulls[i].mesh.vertices == b.hulls[i].mesh.vertices);
    REQUIRE(a.hulls[i].mesh.triangles == b.hulls[i].mesh.triangles);
  }
}

TEST_CASE("decompose: more hulls fit a non-convex shape better", "[decomposition]") {
  const Mesh u = u_shape(1.0, 1.0, 2);
  const DecomposeResult one = decompose(u, caps(1, 64));
  const DecomposeResult many = decompose(u, caps(16, 64));
  // One hull of a U fills its gap (2 cells of 7 extra) and bulges half a cell into it.
  CHECK(one.volume_ratio > 1.2);
  CHECK(one.max_bulge > 0.4);
  CHECK(many.max_bulge < 0.5 * one.max_bulge);
}

TEST_CASE("decompose: spare hulls are not spent on merges that dive into a cavity",
          "[decomposition]") {
  // The hull of a corner patch of a shell cuts through the wall into the cavity, though its
  // vertices, edge midpoints and face centroids may all lie inside: measured by the certified
  // bound, the walls of the hollow and the open box are slabs that stay out of the cavity.
  for (const Mesh& m : {hollow_box(2.0, 1.2, 4), open_box(2.0, 1.2, 4)}) {
    const DecomposeResult few = decompose(m, caps(16, 16));
    const DecomposeResult many = decompose(m, caps(64, 64));
    CHECK(certified_bulge(few.hulls, m) <= 0.03 * diagonal(m));
    CHECK(certified_bulge(many.hulls, m) <= 0.02 * diagonal(m));
  }
}

TEST_CASE("decompose: hulls left under the cap are spent when the bulge misses the target",
          "[decomposition][shared]") {
  // The ATHLETE knee at 16/16: the segmentation stopped merging at 12 clusters (the next merge's
  // concavity was above 2%), and the 12 hulls, reduced to 16 vertices, left the solid by 3.55%
  // of the diagonal (certified). Spending all 16 hulls brought it within issue 4's 3%. Since
  // flat clusters are reduced to cones over their outline (reduce.cpp), the first segmentation
  // (9 clusters) is within the target already (2.31%) and nothing needs spending.
  const std::string path = shared_path("robots/jpl_athlete_t12/urdf/T12/meshes/Knee1.STL");
  if (path.empty()) return;
  const PreparedPart p = prepare_part(path);
  const DecomposeOptions o = caps(16, 16);
  const DecomposeResult r = decompose(p.bounding, o, p.original);
  check(p.bounding, o, r, p.original);
  // The trial with all 16 hulls is kept only when its certified bulge is smaller: the first
  // result (9 hulls since flat discs are reduced to cones, 2.3%) can stand. The bound is what
  // must stay within 3%.
  CHECK(r.hulls.size() <= 16);
  CHECK(certified_bulge(r.hulls, p.closed) <= 0.03 * p.D);
  CHECK(sampled_bulge(r, p.closed) <= 0.03 * p.D);
}

TEST_CASE("decompose: void pieces of a cup go to the hull whose new faces stay in the solid",
          "[decomposition]") {
  // The cup at 8 hulls of 8 vertices: the reduced hulls of its wall and floor patches leave
  // pieces of the solid uncovered. Given each to the hull of least plane excess, a wall's hull
  // grows across the well (4.55% of the diagonal, certified); given by void_recipient to the
  // hull whose grown faces, probed on a grid, leave the solid least, they stay in the walls
  // (0.26%).
  const Mesh cup = open_box(2.0, 1.2, 4);
  const DecomposeOptions o = caps(8, 8);
  const DecomposeResult r = decompose(cup, o);
  check(cup, o, r);
  INFO(r.hulls.size() << " hulls, " << r.interior_uncovered << " void pieces, certified "
                      << 100 * certified_bulge(r.hulls, cup) / diagonal(cup) << "%");
  CHECK(r.interior_uncovered > 0);  // the rule had pieces to give
  CHECK(certified_bulge(r.hulls, cup) <= 0.01 * diagonal(cup));
}

TEST_CASE("decompose: hulls left under the cap are spent on a sphere of few-vertex hulls",
          "[decomposition]") {
  // The knee above no longer needs spending. A sphere is one cluster (its merges have no
  // concavity), and that hull reduced to 8 vertices leaves the solid far beyond the 2%
  // threshold with 15 hulls unused: spending them must lower the certified bulge. At a cap of
  // one hull the same first result stands (nothing is left to spend).
  const Mesh sphere = icosphere(3);
  const double D = diagonal(sphere);
  const DecomposeResult first = decompose(sphere, caps(1, 8));
  const DecomposeOptions o = caps(16, 8);
  const DecomposeResult spent = decompose(sphere, o);
  check(sphere, o, spent);
  const double before = certified_bulge(first.hulls, sphere);
  const double after = certified_bulge(spent.hulls, sphere);
  INFO("one hull " << 100 * before / D << "%, " << spent.hulls.size() << " hulls "
                   << 100 * after / D << "%");
  REQUIRE(first.hulls.size() == 1);
  CHECK(before > 0.02 * D);  // the first result misses the threshold
  CHECK(spent.hulls.size() > 1);
  CHECK(spent.hulls.size() <= 16);
  CHECK(after < 0.5 * before);
}

TEST_CASE("decompose: flat end faces of the ATHLETE ankle and foot at 16 hulls of 16 vertices",
          "[decomposition][shared]") {
  // Discs of 30 to 39 rim points: their flat hulls, reduced by the collapses, became 8-sided
  // prisms whose corners stood off the rim, 4.59% (Ankle1) and 4.17% (Foot1) of the diagonal
  // (certified), where the reduction to cones over their outline leaves 2.18% and 2.14%.
  for (const char* link : {"Ankle1", "Foot1"}) {
    INFO(link);
    const std::string path =
        shared_path(std::string("robots/jpl_athlete_t12/urdf/T12/meshes/") + link + ".STL");
    if (path.empty()) return;
    const PreparedPart p = prepare_part(path);
    const DecomposeOptions o = caps(16, 16);
    const DecomposeResult r = decompose(p.bounding, o, p.original);
    check(p.bounding, o, r, p.original);  // containment, by half-spaces written in this file
    CHECK(certified_bulge(r.hulls, p.closed) <= 0.03 * p.D);
    CHECK(sampled_bulge(r, p.closed) <= 0.03 * p.D);
  }
}

// The Robotiq 2F-85 visual base, prepared by `prepare`, at 16/16: contained (by half-spaces
// written in this file), certified within `limit` of the diagonal, and the sampled bulge no
// larger than the certified one.
static void check_visual_base_16(PreparedPart (*prepare)(const std::string&), double limit) {
  const std::string path = shared_path(
      "robots/robotiq_2f85/robotiq_2f_85_gripper_visualization/meshes/visual/"
      "robotiq_arg2f_85_base_link.dae");
  if (path.empty()) return;
  const PreparedPart p = prepare(path);
  const DecomposeOptions o = caps(16, 16);
  const DecomposeResult r = decompose(p.bounding, o, p.original);
  check(p.bounding, o, r, p.original);
  const double bulge = certified_bulge(r.hulls, p.closed);
  INFO("certified " << 100 * bulge / p.D << "%, sampled " << 100 * sampled_bulge(r, p.closed) / p.D
                    << "%");
  CHECK(bulge <= limit * p.D);
  CHECK(sampled_bulge(r, p.closed) <= bulge + 1e-9 * p.D);
}

TEST_CASE("decompose: the original's triangles are repaired after the reduction where it helps",
          "[decomposition][shared]") {
  // The Robotiq 2F-85 visual base at 16/16: the triangles of the visual mesh that no cluster's
  // hull held were added to their nearest cluster before the reduction, whose hulls then left
  // the solid by 2.98% of the diagonal (certified, on this bounding mesh of 3000 vertices a
  // part; 3.40% on bench_decompose's of 3000 in all); repaired against the reduced hulls,
  // 2.88% (3.09%).
  check_visual_base_16(prepare_part, 0.0293);
}

TEST_CASE("decompose: the Robotiq visual base on an epsilon-stopped bounding mesh, as the CLI",
          "[decomposition][shared]") {
  // safehull decompose stops the bounding mesh by epsilon alone (0.5% of the diagonal). At 16/16
  // its worst hull spanned the pockets where the ring meets the finger housing (3.41%); the
  // rebalanced round that halves its cluster covered at 3.34%, as the void pieces between the
  // halves went to a neighbour of least excess that grew across a pocket. Given to whichever
  // hull grows flattest, 2.88%.
  check_visual_base_16(prepare_part_as_cli, 0.029);
}

TEST_CASE("decompose: bad input gives a clear error", "[decomposition]") {
  Mesh open = box(Vec3(1, 1, 1), 1);
  open.triangles.pop_back();
  CHECK_THROWS_AS(decompose(open, DecomposeOptions{}), Error);
  CHECK_THROWS_AS(decompose(Mesh{}, DecomposeOptions{}), Error);
  Mesh nan = box(Vec3(1, 1, 1), 1);
  nan.vertices[0].x() = std::nan("");
  CHECK_THROWS_AS(decompose(nan, DecomposeOptions{}), Error);
}

TEST_CASE("decompose: the bunny", "[decomposition][shared]") {
  const std::string path = shared_path("meshes/bunny/bunny.obj");
  if (path.empty()) return;
  // Read the OBJ here (v/f lines only) so this test does not depend on the loader.
  Mesh bunny;
  FILE* f = std::fopen(path.c_str(), "r");
  REQUIRE(f);
  char line[512];
  while (std::fgets(line, sizeof line, f)) {
    double x, y, z;
    int a, b, c;
    if (std::sscanf(line, "v %lf %lf %lf", &x, &y, &z) == 3)
      bunny.vertices.emplace_back(x, y, z);
    else if (std::sscanf(line, "f %d %d %d", &a, &b, &c) == 3)
      bunny.triangles.push_back({a - 1, b - 1, c - 1});
  }
  std::fclose(f);
  if (!check_topology(bunny).ok()) {
    WARN("bunny.obj is not closed: decomposed only through make_closed (CLI tests)");
    CHECK_THROWS_AS(decompose(bunny, DecomposeOptions{}), Error);
    return;
  }
  for (const auto& [hulls, verts] : {std::pair<int, int>{16, 16}, {64, 64}}) {
    const DecomposeOptions o = caps(hulls, verts);
    const DecomposeResult r = decompose(bunny, o);
    check(bunny, o, r);
    // Issue 4's targets: 3% (16/16) and 2% (64/64) of the diagonal, on the certified bound.
    CHECK(certified_bulge(r.hulls, bunny) <= (hulls == 16 ? 0.03 : 0.02) * diagonal(bunny));
  }
}

TEST_CASE("decompose: table of statistics", "[.report]") {
  // bulge%: DecomposeResult::max_bulge (hull vertices, edge midpoints, face centroids), which
  // misses faces that dive into a cavity; certified%: certified_bulge, an upper bound of the
  // whole hull surfaces' distance outside the solid (within 5% of the attained maximum).
  std::printf("%-18s %6s %6s %6s %9s %10s %8s %8s\n", "mesh", "tris", "hulls", "verts", "bulge%",
              "certified%", "volratio", "seconds");
  std::vector<Named> all = shapes();
  all.push_back({"icosphere 10k", icosphere(5)});
  all.push_back({"torus 10k", torus(1.0, 0.3, 160, 32)});
  for (const Named& s : all)
    for (const auto& [hulls, verts] : {std::pair<int, int>{16, 16}, {64, 64}}) {
      const DecomposeOptions o = caps(hulls, verts);
      const DecomposeResult r = decompose(s.mesh, o);
      const Report rep = check(s.mesh, o, r);
      const double certified = certified_bulge(r.hulls, s.mesh);
      std::printf("%-18s %6zu %6zu %6zu %9.3f %10.3f %8.3f %8.3f  (%d/%d)\n", s.name,
                  s.mesh.triangles.size(), r.hulls.size(), rep.vertices,
                  100.0 * r.max_bulge / diagonal(s.mesh), 100.0 * certified / diagonal(s.mesh),
                  r.volume_ratio, r.seconds, hulls, verts);
    }
}
