// Bounding meshes of several parts under one vertex budget, shared by cost.
//
// Why by cost: a budget shared in proportion to the parts' sizes gives a small part as many
// vertices per unit of its own size as a large one, so it ends as far from the input relative to
// its size, which is much nearer in mesh units: the large part sets the reported distance while
// the small ones hold vertices they do not need (Wuson.stl, 53 parts at 1000 vertices: 1654
// vertices at 2.53% of the diagonal with a floor of 16 per part). Distances in mesh units are
// what a collision check loses, so the parts are compared there.
//
// Why a probe: the cost of the next contraction is known only by simplifying. A run that records
// its running largest cost (record_costs) tells, for every vertex count, the cost that count
// needs; a run stopped at that count makes the same first contractions, so it attains that cost.
#include "safehull/bounding_parts.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "safehull/distance.hpp"
#include "safehull/error.hpp"

namespace safehull {
namespace {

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

// One contraction of one part's probe, at the distance it leaves the part from the input.
struct Step {
  double distance;
  std::uint32_t part;
};

// How many of each probe's contractions to keep so that the parts' vertices sum to at most
// `budget`: contractions in order of their distance sqrt(cost) + extra (the history is
// non-decreasing, so a part's own contractions stay in order), ties by part index. Stops as soon
// as the sum fits, so the budget is spent to the last vertex. `threshold` receives the distance
// of the last contraction kept.
std::vector<std::size_t> contractions_within(const std::vector<std::size_t>& vertices,
                                             const std::vector<std::vector<double>>& history,
                                             const std::vector<double>& extra, std::size_t budget,
                                             double& threshold) {
  std::vector<Step> steps;
  std::size_t total = 0, count = 0;
  for (std::size_t i = 0; i < history.size(); ++i) {
    total += vertices[i];
    count += history[i].size();
  }
  steps.reserve(count);
  for (std::size_t i = 0; i < history.size(); ++i)
    for (double cost : history[i]) steps.push_back({std::sqrt(cost) + extra[i], std::uint32_t(i)});
  std::sort(steps.begin(), steps.end(), [](const Step& a, const Step& b) {
    return a.distance < b.distance || (a.distance == b.distance && a.part < b.part);
  });
  std::vector<std::size_t> kept(history.size(), 0);
  threshold = 0.0;
  for (const Step& s : steps) {
    if (total <= budget) break;
    ++kept[s.part];
    --total;
    threshold = s.distance;
  }
  return kept;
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
  std::vector<BoundingMeshResult> probes(n);
  std::vector<std::size_t> counts(vertices);
  const bool probe = budget > 0 && n > 1 && result.input_vertices > budget;
  if (probe) {
    std::vector<std::vector<double>> history(n);
    for (std::size_t i = 0; i < n; ++i) {
      BoundingMeshOptions o = options_of_part(options, repaired, i);
      o.record_costs = true;
      o.certify_distance = false;
      probes[i] = bounding_mesh(repaired.parts[i], o);
      history[i] = std::move(probes[i].cost_history);
      result.minimum_vertices += probes[i].mesh.vertices.size();
      result.budget_seconds += probes[i].seconds;
    }
    double threshold = 0.0;
    const std::vector<std::size_t> kept =
        contractions_within(vertices, history, repaired.part_extra, budget, threshold);
    result.budget_distance = threshold;
    for (std::size_t i = 0; i < n; ++i) {
      counts[i] = vertices[i] - kept[i];
      // A part kept at its probe's end is the probe's mesh: no need to simplify it again.
      if (kept[i] < history[i].size())
        probes[i] = BoundingMeshResult{};
      else if (options.record_costs)
        probes[i].cost_history = std::move(history[i]);
    }
  }

  result.parts.resize(n);
  result.distance_bound = options.certify_distance ? 0.0 : -1.0;
  result.seconds = result.budget_seconds;
  bool any_epsilon = false;
  for (std::size_t i = 0; i < n; ++i) {
    const Mesh& part = repaired.parts[i];
    BoundingMeshResult& r = result.parts[i];
    if (probe && !probes[i].mesh.vertices.empty()) {
      r = std::move(probes[i]);
      r.seconds = 0.0;  // counted with the probes
      if (options.certify_distance)
        r.distance_bound =
            one_sided_distance(r.mesh, part, 0.05, {}, options.certify_tolerance).upper;
    } else {
      BoundingMeshOptions o = options_of_part(options, repaired, i);
      if (budget > 0) o.target_vertices = n == 1 ? budget : counts[i];
      r = bounding_mesh(part, o);
    }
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
    any_epsilon = any_epsilon || r.stop_reason == "epsilon";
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
                       " together; each is as small as it goes";
    }
  }
  if (result.stop_reason.empty()) result.stop_reason = "target";
  return result;
}

}  // namespace safehull
