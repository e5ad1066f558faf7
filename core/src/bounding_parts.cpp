// Bounding meshes of several parts under one vertex budget, shared by cost.
//
// Why by cost: a budget shared in proportion to the parts' sizes gives a small part as many
// vertices per unit of its own size as a large one, so it ends as far from the input relative to
// its size, which is much nearer in mesh units: the large part sets the reported distance while
// the small ones hold vertices they do not need (Wuson.stl, 52 parts at 1000 vertices: 1654
// vertices at 2.53% of the diagonal with a floor of 16 per part). Distances in mesh units are
// what a collision check loses, so the parts are compared there.
//
// Why a probe: the cost of the next contraction is known only by simplifying. A run that records
// its running largest cost (record_costs) tells, for every vertex count, the cost that count
// needs; a run stopped at that count makes the same first contractions, so it attains that cost.
// The probes cost about one more simplification of every part, and each round of rescaling a
// simplification and certification of the parts whose count changed: Wuson.stl at 1000 vertices
// takes 3.04G instructions instead of 1.28G (callgrind, whole run), for 1000 vertices at 1.55%
// instead of 1654 at 2.53%; at 500, 3.7% instead of 1227 vertices at 13.5%.
#include "safehull/bounding_parts.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "safehull/distance.hpp"
#include "safehull/error.hpp"

namespace safehull {
namespace {

// Rounds of rescaling each part's costs by its certified distance (see bounding_parts).
constexpr int kRounds = 2;
// How far (whole diagonals, by cost) a probe may go.
constexpr double kCapDiagonals = 10.0;

// Part i's own options: its plane weights, its epsilon less the distance its repair spent, no
// count target (the caller sets the part's count).
BoundingMeshOptions options_of_part(const BoundingMeshOptions& options,
                                    const RepairResult& repaired, std::size_t i) {
  BoundingMeshOptions o = options;
  o.plane_weights =
      repaired.part_plane_weights.empty() ? std::vector<float>{} : repaired.part_plane_weights[i];
  o.epsilon = std::max(0.0, options.epsilon - repaired.part_extra[i]);
  o.target_vertices = 0;
  o.target_ratio = 0.0;
  return o;
}

// One contraction of one part's probe, at the distance it is predicted to leave the part at.
struct Step {
  double distance;
  std::uint32_t part;
};

// A part's probe: its running largest cost per contraction, its repair distance, and the scale
// that turns sqrt(cost) into a certified distance (measured, see bounding_parts).
struct Curve {
  std::vector<double> history;
  double extra = 0.0;
  double scale = 1.0;
};

// Each part's vertex count under the budget: the contractions of every part are taken in order
// of the distance they are predicted to leave their part at, scale sqrt(cost) + extra (a part's
// history is non-decreasing, so its own contractions stay in order), ties by part index, until
// the sum fits: the budget is spent to the last vertex. `threshold` receives the predicted
// distance of the last contraction taken.
std::vector<std::size_t> counts_within(const std::vector<std::size_t>& vertices,
                                       const std::vector<Curve>& curves, std::size_t budget,
                                       double& threshold) {
  std::vector<Step> steps;
  std::size_t total = 0, count = 0;
  for (std::size_t i = 0; i < curves.size(); ++i) {
    total += vertices[i];
    count += curves[i].history.size();
  }
  steps.reserve(count);
  for (std::size_t i = 0; i < curves.size(); ++i)
    for (double cost : curves[i].history)
      steps.push_back({curves[i].scale * std::sqrt(cost) + curves[i].extra, std::uint32_t(i)});
  std::sort(steps.begin(), steps.end(), [](const Step& a, const Step& b) {
    return a.distance < b.distance || (a.distance == b.distance && a.part < b.part);
  });
  std::vector<std::size_t> counts(vertices);
  threshold = 0.0;
  for (const Step& s : steps) {
    if (total <= budget) break;
    --counts[s.part];
    --total;
    threshold = s.distance;
  }
  return counts;
}

// The largest certified part bound plus repair distance.
double combined_bound(const std::vector<BoundingMeshResult>& results,
                      const std::vector<Curve>& curves) {
  double bound = 0.0;
  for (std::size_t i = 0; i < results.size(); ++i)
    bound = std::max(bound, results[i].distance_bound + curves[i].extra);
  return bound;
}

}  // namespace

BoundingPartsResult bounding_parts(const RepairResult& repaired,
                                   const BoundingMeshOptions& options) {
  const std::size_t n = repaired.parts.size();
  if (repaired.part_extra.size() != n ||
      (!repaired.part_plane_weights.empty() && repaired.part_plane_weights.size() != n))
    throw Error("", "bounding parts: part_extra and part_plane_weights need one entry per part");
  BoundingPartsResult result;
  std::vector<std::size_t> vertices(n);
  for (std::size_t i = 0; i < n; ++i) {
    vertices[i] = repaired.parts[i].vertices.size();
    result.input_vertices += vertices[i];
  }
  if (options.target_vertices > 0 || options.target_ratio > 0)
    result.target_vertices =
        std::max({options.target_vertices, std::size_t(1),
                  std::size_t(std::ceil(options.target_ratio * double(result.input_vertices)))});
  const std::size_t budget = result.target_vertices;

  // Probes: each part as far as it goes (its epsilon still applies), costs recorded, not
  // certified. Not needed without a budget, for one part (its count is the budget), or when
  // the parts fit as they are.
  const bool probe = budget > 0 && n > 1 && result.input_vertices > budget;
  std::vector<BoundingMeshResult> probes(probe ? n : 0);
  std::vector<Curve> curves(n);
  for (std::size_t i = 0; i < n; ++i) curves[i].extra = repaired.part_extra[i];
  // A probe stops where a contraction's cost passes the whole diagonal: no budget is worth
  // that, and near a tetrahedron the far-flung triangles of the last contractions can make the
  // simplifier's grid (and the certification) take minutes.
  double cap = 0.0;
  if (probe) {
    Mesh all;
    for (const Mesh& p : repaired.parts) append_mesh(all, p);
    cap = kCapDiagonals * diagonal(all);
  }
  auto capped = [&](std::size_t i) {
    BoundingMeshOptions o = options_of_part(options, repaired, i);
    o.epsilon = std::min(o.epsilon, cap);
    return o;
  };
  if (probe)
    for (std::size_t i = 0; i < n; ++i) {
      BoundingMeshOptions o = capped(i);
      o.record_costs = true;
      o.certify_distance = false;
      probes[i] = bounding_mesh(repaired.parts[i], o);
      curves[i].history = std::move(probes[i].cost_history);
      probes[i].cost_history.clear();
      result.minimum_vertices += probes[i].mesh.vertices.size();
      result.budget_seconds += probes[i].seconds;
    }

  // Part i simplified to `count` vertices (0: by epsilon alone), certified. A count a probe
  // ended at is the probe's mesh: no need to simplify again.
  auto simplify = [&](std::size_t i, std::size_t count) {
    if (probe && count == probes[i].mesh.vertices.size()) {
      BoundingMeshResult r = probes[i];
      r.seconds = 0.0;  // counted with the probes
      if (options.certify_distance)
        r.distance_bound =
            one_sided_distance(r.mesh, repaired.parts[i], 0.05, {}, options.certify_tolerance)
                .upper;
      if (options.record_costs) r.cost_history = curves[i].history;
      return r;
    }
    BoundingMeshOptions o = probe ? capped(i) : options_of_part(options, repaired, i);
    o.target_vertices = count;
    return bounding_mesh(repaired.parts[i], o);
  };

  // Without a budget, 0 (epsilon alone); parts that fit keep every vertex.
  std::vector<std::size_t> counts(n, 0);
  if (probe)
    counts = counts_within(vertices, curves, budget, result.budget_distance);
  else if (budget > 0)
    counts = n == 1 ? std::vector<std::size_t>{budget} : vertices;
  for (std::size_t i = 0; i < n; ++i) result.parts.push_back(simplify(i, counts[i]));

  // The cost is a sum over the planes merged, not the distance reached: it overstates a thin
  // shell's (many planes per vertex, side strips weighted 10) and understates a part whose
  // coarse triangles bridge its concavities. So each part's certified distance rescales its
  // costs, the budget is shared again, and the new split is kept while it lowers the bound.
  for (int round = 0; probe && options.certify_distance && round < kRounds; ++round) {
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t taken = vertices[i] - counts[i];
      const double cost = taken > 0 ? curves[i].history[taken - 1] : 0.0;
      const double moved = result.parts[i].distance_bound;
      if (cost > 0.0 && moved > 0.0) curves[i].scale = moved / std::sqrt(cost);
    }
    double threshold = 0.0;
    const std::vector<std::size_t> next = counts_within(vertices, curves, budget, threshold);
    if (next == counts) break;
    std::vector<BoundingMeshResult> parts(n);
    for (std::size_t i = 0; i < n; ++i)
      parts[i] = next[i] == counts[i] ? result.parts[i] : simplify(i, next[i]);
    if (!(combined_bound(parts, curves) < combined_bound(result.parts, curves))) break;
    counts = next;
    result.parts = std::move(parts);
    result.budget_distance = threshold;
  }

  result.distance_bound = options.certify_distance ? 0.0 : -1.0;
  result.seconds = result.budget_seconds;
  bool any_epsilon = false;
  for (std::size_t i = 0; i < n; ++i) {
    const BoundingMeshResult& r = result.parts[i];
    append_mesh(result.mesh, r.mesh);
    result.contractions += r.contractions;
    result.max_cost_distance = std::max(result.max_cost_distance, r.max_cost_distance);
    // A point of this part's result lies within r.distance_bound of the part, whose surface lies
    // within part_extra of the input.
    if (options.certify_distance)
      result.distance_bound =
          std::max(result.distance_bound, r.distance_bound + repaired.part_extra[i]);
    result.rejected_infeasible += r.rejected_infeasible;
    result.rejected_topology += r.rejected_topology;
    result.rejected_geometry += r.rejected_geometry;
    result.seconds += r.seconds;
    // Only the caller's epsilon counts, not the probe's cap.
    any_epsilon = any_epsilon || (r.stop_reason == "epsilon" &&
                                  !(probe && options.epsilon - repaired.part_extra[i] > cap));
    if (r.stop_reason == "no valid contraction" || result.stop_reason.empty())
      result.stop_reason = r.stop_reason;
  }
  if (any_epsilon) result.stop_reason = "epsilon";
  if (budget > 0) {
    if (result.mesh.vertices.size() <= budget) {
      result.stop_reason = "target";
    } else if (!any_epsilon) {
      result.minimum_vertices = result.mesh.vertices.size();
      // Epsilon stopping first is what was asked for; anything else is a budget not kept.
      result.stop_reason = "minimum above target";
      result.warning = std::to_string(budget) + " vertices asked for, but the " +
                       std::to_string(n) + " part(s) cannot get below " +
                       std::to_string(result.mesh.vertices.size()) +
                       " together; each is as small as it goes (at most 10 diagonals by cost)";
    }
  }
  if (result.stop_reason.empty()) result.stop_reason = "target";
  return result;
}

}  // namespace safehull
