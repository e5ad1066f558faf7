// Several parts under one vertex budget (bounding_parts): the total stays within the budget, the
// union still contains every input sample (independent winding number), the certified bound
// holds against the input (independent distances) and is no worse than a budget shared in
// proportion to the parts' sizes, computed here part by part.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <string>
#include <vector>

#include "checkers.hpp"
#include "safehull/bounding_mesh.hpp"
#include "safehull/bounding_parts.hpp"
#include "safehull/io.hpp"
#include "safehull/repair.hpp"
#include "shapes.hpp"
#include "shared_data.hpp"

using namespace safehull;
using namespace safehull::test;

namespace {

// A large sphere, a small one and a torus of middling size, apart: closed parts whose vertex
// counts say little about how far each moves when simplified.
Mesh three_parts() {
  Mesh m = merged(icosphere(3, 1.0), translated(icosphere(3, 0.1), Vec3(2.0, 0.0, 0.0)));
  return merged(m, translated(torus(0.5, 0.15, 32, 12), Vec3(0.0, 2.5, 0.0)));
}

// The budget shared in proportion to the parts' sizes (at least 4 each), as safehull mesh did:
// the certified bound it reaches, part bound plus repair distance.
double proportional_bound(const RepairResult& repaired, std::size_t budget) {
  std::size_t total = 0;
  for (const Mesh& p : repaired.parts) total += p.vertices.size();
  double bound = 0.0;
  for (std::size_t i = 0; i < repaired.parts.size(); ++i) {
    BoundingMeshOptions o;
    o.plane_weights = repaired.part_plane_weights[i];
    o.target_vertices =
        std::max<std::size_t>(4, budget * repaired.parts[i].vertices.size() / total);
    bound = std::max(bound,
                     bounding_mesh(repaired.parts[i], o).distance_bound + repaired.part_extra[i]);
  }
  return bound;
}

// Containment of the input's surface samples and the certified bound, both checked
// independently of the library.
void check_promise(const Mesh& input, const BoundingPartsResult& r) {
  const double diag = used_diagonal(input);
  CHECK(max_distance_outside(r.mesh, sample_surface(input, 4000, 5)) <= 1e-9 * diag);
  REQUIRE(r.distance_bound >= 0.0);
  // Brute force: parts at their smallest lie far out, where the grid search of max_distance_to
  // would visit a great many empty cells.
  double farthest = 0.0;
  for (const Vec3& p : sample_surface(r.mesh, 500, 6))
    farthest = std::max(farthest, point_mesh_distance(input, p));
  CHECK(farthest <= r.distance_bound * (1 + 1e-9) + 1e-12 * diag);
}

}  // namespace

TEST_CASE("bounding parts: a budget shared by cost stays within it and beats sizes",
          "[bounding_parts]") {
  const Mesh input = three_parts();
  const RepairResult repaired = make_closed(input);
  REQUIRE(repaired.parts.size() == 3);
  for (std::size_t budget : {60, 200}) {
    INFO("budget " << budget);
    BoundingMeshOptions options;
    options.target_vertices = budget;
    const BoundingPartsResult r = bounding_parts(repaired, options);
    CHECK(r.mesh.vertices.size() <= budget);
    CHECK(r.stop_reason == "target");
    CHECK(r.warning.empty());
    CHECK(check_topology(r.mesh).ok());
    std::size_t sum = 0;
    for (const BoundingMeshResult& p : r.parts) sum += p.mesh.vertices.size();
    CHECK(sum == r.mesh.vertices.size());
    check_promise(input, r);
    const double proportional = proportional_bound(repaired, budget);
    INFO("by cost " << r.distance_bound << ", by size " << proportional);
    CHECK(r.distance_bound <= proportional);
    // The same input and options give the same mesh.
    const BoundingPartsResult again = bounding_parts(repaired, options);
    CHECK(again.mesh.vertices == r.mesh.vertices);
    CHECK(again.mesh.triangles == r.mesh.triangles);
    CHECK(again.distance_bound == r.distance_bound);
  }
}

TEST_CASE("bounding parts: --ratio is one budget over all parts", "[bounding_parts]") {
  const Mesh input = three_parts();
  const RepairResult repaired = make_closed(input);
  BoundingMeshOptions options;
  options.target_ratio = 0.05;
  const BoundingPartsResult r = bounding_parts(repaired, options);
  CHECK(r.target_vertices == std::size_t(std::ceil(0.05 * double(r.input_vertices))));
  CHECK(r.mesh.vertices.size() <= r.target_vertices);
  check_promise(input, r);
}

TEST_CASE("bounding parts: parts that cannot get below the budget together say so",
          "[bounding_parts]") {
  // Three parts of at least 4 vertices each cannot share 6.
  const Mesh input = three_parts();
  const RepairResult repaired = make_closed(input);
  BoundingMeshOptions options;
  options.target_vertices = 6;
  const BoundingPartsResult r = bounding_parts(repaired, options);
  CHECK(r.mesh.vertices.size() > 6);
  CHECK(r.mesh.vertices.size() == r.minimum_vertices);
  CHECK(r.stop_reason == "minimum above target");
  CHECK(r.warning.find("6 vertices") != std::string::npos);
  CHECK(check_topology(r.mesh).ok());
  check_promise(input, r);
}

TEST_CASE("bounding parts: with epsilon and a budget, each part stops at the first",
          "[bounding_parts]") {
  const Mesh input = three_parts();
  const RepairResult repaired = make_closed(input);
  const double epsilon = 0.01 * used_diagonal(input);
  BoundingMeshOptions eps;
  eps.epsilon = epsilon;
  const BoundingPartsResult by_epsilon = bounding_parts(repaired, eps);
  CHECK(by_epsilon.stop_reason == "epsilon");
  // A budget below the epsilon stop's count is never reached: the same mesh.
  BoundingMeshOptions both = eps;
  both.target_vertices = by_epsilon.mesh.vertices.size() / 2;
  const BoundingPartsResult r = bounding_parts(repaired, both);
  CHECK(r.mesh.vertices == by_epsilon.mesh.vertices);
  CHECK(r.stop_reason == "epsilon");
  CHECK(r.warning.empty());
  // One above it is reached first, by contractions within epsilon only.
  both.target_vertices = by_epsilon.mesh.vertices.size() * 2;
  const BoundingPartsResult tight = bounding_parts(repaired, both);
  CHECK(tight.mesh.vertices.size() <= both.target_vertices);
  CHECK(tight.stop_reason == "target");
  check_promise(input, tight);
}

TEST_CASE("bounding parts: Wuson.stl (52 parts) at 1000 vertices", "[bounding_parts][shared]") {
  const std::string path = shared_path("meshes/assimp_testmodels/models/STL/Wuson.stl");
  if (path.empty()) return;
  const Mesh input = load_mesh(path);
  const RepairResult repaired = make_closed(input);
  REQUIRE(repaired.parts.size() > 10);
  BoundingMeshOptions options;
  options.target_vertices = 1000;
  options.certify_tolerance = 1e-6 * diagonal(input);
  const BoundingPartsResult r = bounding_parts(repaired, options);
  CHECK(r.mesh.vertices.size() <= 1000);
  CHECK(r.stop_reason == "target");
  CHECK(r.distance_bound > 0.0);
  // The parts contain the input up to the weld tolerance (1e-6 of the diagonal).
  CHECK(max_distance_outside(r.mesh, sample_surface(input, 4000, 7)) <= 2e-6 * diagonal(input));
  CHECK(max_distance_to(input, sample_surface(r.mesh, 4000, 8)) <= r.distance_bound * (1 + 1e-9));
}

TEST_CASE("bounding parts: the rounds never raise the bound of the first split by cost",
          "[bounding_parts]") {
  // Without certify_distance there are no rounds: the first split, certified here by
  // certify_parts, is what the rounds start from and may only improve on.
  const Mesh input = three_parts();
  const RepairResult repaired = make_closed(input);
  for (std::size_t budget : {40, 60, 200}) {
    INFO("budget " << budget);
    BoundingMeshOptions options;
    options.target_vertices = budget;
    options.certify_tolerance = 1e-6 * diagonal(input);
    const BoundingPartsResult r = bounding_parts(repaired, options);
    BoundingMeshOptions uncertified = options;
    uncertified.certify_distance = false;
    BoundingPartsResult first = bounding_parts(repaired, uncertified);
    CHECK(first.distance_bound < 0.0);
    certify_parts(repaired, options.certify_tolerance, first);
    INFO("after the rounds " << r.distance_bound << ", first split " << first.distance_bound);
    CHECK(r.distance_bound <= first.distance_bound);
    CHECK(first.mesh.vertices.size() <= budget);
    check_promise(input, r);
    check_promise(input, first);  // certify_parts's bound holds too
  }
}

TEST_CASE("bounding parts: open input stays within epsilon, repair distance included",
          "[bounding_parts][shell]") {
  // An open cup (a thin shell) and a sphere with a cap cut off, apart: each part stops at
  // epsilon less its repair distance, so its certified distance plus that stays within epsilon.
  const Mesh input = merged(cut_above(box(Vec3(1, 1, 1), 4), 0.49),
                            translated(cut_above(icosphere(3, 0.4), 0.25), Vec3(2.0, 0.0, 0.0)));
  const double diag = diagonal(input);
  for (double fraction : {0.005, 0.02}) {
    INFO("epsilon " << fraction << " of the diagonal");
    const double epsilon = fraction * diag;
    RepairOptions ro;
    ro.wrapper_distance = 0.5 * epsilon;  // as safehull urdf and mesh pass it
    const RepairResult repaired = make_closed(input, ro);
    REQUIRE(repaired.parts.size() >= 2);
    BoundingMeshOptions options;
    options.epsilon = epsilon;
    options.certify_tolerance = 1e-6 * diag;
    const BoundingPartsResult r = bounding_parts(repaired, options);
    CHECK(r.stop_reason == "epsilon");
    for (std::size_t i = 0; i < r.parts.size(); ++i) {
      INFO("part " << i << ": " << r.parts[i].stop_reason << ", certified "
                   << r.parts[i].distance_bound << " + repair " << repaired.part_extra[i]);
      CHECK(repaired.part_extra[i] > 0.0);
      if (r.parts[i].stop_reason == "epsilon")
        CHECK(r.parts[i].distance_bound + repaired.part_extra[i] <= epsilon);
    }
    CHECK(r.distance_bound <= epsilon);
    check_promise(input, r);
  }
}

TEST_CASE("bounding parts: Wuson.stl at 500 vertices, the rounds no worse than the first split",
          "[bounding_parts][shared]") {
  const std::string path = shared_path("meshes/assimp_testmodels/models/STL/Wuson.stl");
  if (path.empty()) return;
  const Mesh input = load_mesh(path);
  const RepairResult repaired = make_closed(input);
  BoundingMeshOptions options;
  options.target_vertices = 500;
  options.certify_tolerance = 1e-6 * diagonal(input);
  const BoundingPartsResult r = bounding_parts(repaired, options);
  BoundingMeshOptions uncertified = options;
  uncertified.certify_distance = false;
  BoundingPartsResult first = bounding_parts(repaired, uncertified);
  certify_parts(repaired, options.certify_tolerance, first);
  INFO("after the rounds " << r.distance_bound << ", first split " << first.distance_bound);
  CHECK(r.mesh.vertices.size() <= 500);
  CHECK(r.distance_bound <= first.distance_bound);
  CHECK(max_distance_to(input, sample_surface(r.mesh, 4000, 9)) <= r.distance_bound * (1 + 1e-9));
}

TEST_CASE("bounding parts: a huge voxel wrapper is reduced to a count, a thin shell on epsilon",
          "[bounding_parts][shell]") {
  // A zero-area triangle, a needle: no shell holds it, a fine voxel wrapper does (thousands of
  // vertices for three), which the epsilon stop would keep most of (options_for_part).
  Mesh needle;
  needle.vertices = {Vec3(0.0, 0.0, 0.0), Vec3(1.0, 0.3, 0.2), Vec3(0.5, 0.15, 0.1)};
  needle.triangles = {{0, 1, 2}};
  const double needle_diag = diagonal(needle);
  RepairOptions fine;
  fine.wrapper_distance = 0.001 * needle_diag;
  const RepairResult wrapped = make_closed(needle, fine);
  CHECK(wrapped.input_vertices == 3);
  REQUIRE(wrapped.part_voxels.size() == wrapped.parts.size());
  std::size_t voxel_vertices = 0;
  for (std::size_t i = 0; i < wrapped.parts.size(); ++i)
    if (wrapped.part_voxels[i]) voxel_vertices += wrapped.parts[i].vertices.size();
  INFO(voxel_vertices << " vertices in the voxel wrapper");
  REQUIRE(voxel_vertices > 2000);
  BoundingMeshOptions options;
  options.epsilon = 0.002 * needle_diag;
  // Uncertified (as the hulls' input): reduced to the count, past the epsilon stop.
  BoundingMeshOptions uncertified = options;
  uncertified.certify_distance = false;
  BoundingPartsResult r = bounding_parts(wrapped, uncertified);
  for (std::size_t i = 0; i < r.parts.size(); ++i)
    if (wrapped.part_voxels[i]) {
      CHECK(r.parts[i].mesh.vertices.size() <= 2000);
      CHECK(r.parts[i].stop_reason == "target");
    }
  certify_parts(wrapped, 0.0, r);
  check_promise(needle, r);
  // Certified (a result for the caller): within epsilon, by simplifying again on epsilon where
  // the count strays past it.
  const BoundingPartsResult c = bounding_parts(wrapped, options);
  INFO("reduced to the count " << r.distance_bound << ", certified " << c.distance_bound);
  CHECK(c.distance_bound <= options.epsilon);
  CHECK(c.stop_reason == "epsilon");
  check_promise(needle, c);

  // An open sphere: its thin shell has more than twice the input's vertices (two sides and the
  // strips), yet stops on epsilon, below the input's count (capped, it would keep twice that).
  const Mesh open = cut_above(icosphere(4), 0.6);
  const double diag = diagonal(open);
  RepairOptions ro;
  ro.wrapper_distance = 0.005 * diag;
  const RepairResult shell = make_closed(open, ro);
  REQUIRE(shell.parts.size() == 1);
  CHECK(shell.part_voxels == std::vector<char>{0});
  REQUIRE(shell.parts[0].vertices.size() > 2 * shell.input_vertices);
  BoundingMeshOptions eps;
  eps.epsilon = 0.01 * diag;
  const BoundingPartsResult s = bounding_parts(shell, eps);
  CHECK(s.stop_reason == "epsilon");
  CHECK(s.mesh.vertices.size() < shell.input_vertices);
  check_promise(open, s);
}
