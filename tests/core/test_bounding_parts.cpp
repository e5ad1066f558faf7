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
