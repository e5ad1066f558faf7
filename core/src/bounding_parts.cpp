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
//
// Why the rounds remember every count tried: a certified distance jumps with the count (a part
// of 18 vertices: 0.01 at 6, 0.32 at 5), so one scale per part, set at its current count, made
// the split swing back (Wuson.stl at 500: the second round undid the first, and the rounds
// stopped). Ratios measured wherever a part was simplified, a split not kept included, let the
// rounds go on to something new. With 6 rounds at most (none of the meshes below needed more
// than 5; each is a simplification and certification of the parts it changes), against two
// rounds of one scale, certified distance and instructions (callgrind, whole run):
// Wuson.stl at 500 10.05% -> 8.74% (1.02G -> 1.35G), at 1000 0.864% -> 0.840% (0.84G -> 1.23G);
// 3DSMaxExport.STL at 500 1.089% -> 0.908% (0.38G -> 0.42G), at 1000 0.298% -> 0.242%;
// the KUKA KR210 base at 500 5.32% (the same), at 1000 0.731% -> 0.691% (1.66G -> 2.01G).
#include "safehull/bounding_parts.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iterator>
#include <map>

#include "safehull/distance.hpp"
#include "safehull/error.hpp"

namespace safehull {
namespace {

// At most this many rounds of sharing the budget again by certified distances (see
// bounding_parts). Each simplifies and certifies only the parts whose count changed.
constexpr int kMaxRounds = 6;
// How far (whole diagonals, by cost) a probe may go.
constexpr double kCapDiagonals = 10.0;

// Part i's own options: its plane weights, its epsilon less the distance its repair spent, no
// count target (the caller sets the part's count), then, for a voxel wrapper, options_for_part:
// a huge one gets a target (the most it keeps) and no epsilon stop. Not for a thin shell,
// which can also pass twice the input's vertices (two sides and strips) but has no staircase
// to inflate its costs: the epsilon stop keeps it light (an open sphere of 2089 vertices: 4266
// in the shell, 88 contractions when capped at 4178, far fewer on epsilon).
BoundingMeshOptions options_of_part(const BoundingMeshOptions& options,
                                    const RepairResult& repaired, std::size_t i) {
  BoundingMeshOptions o = options;
  o.plane_weights =
      repaired.part_plane_weights.empty() ? std::vector<float>{} : repaired.part_plane_weights[i];
  o.epsilon = std::max(0.0, options.epsilon - repaired.part_extra[i]);
  o.target_vertices = 0;
  o.target_ratio = 0.0;
  if (repaired.part_voxels.empty() || !repaired.part_voxels[i]) return o;
  return options_for_part(o, repaired.parts[i].vertices.size(), repaired.input_vertices);
}

// The certified one-sided distance from a part's bounding mesh to the part.
double certified(const Mesh& result, const Mesh& part, double tolerance) {
  return one_sided_distance(result, part, 0.05, {}, tolerance).upper;
}

// The largest certified part bound plus repair distance: a point of part i's result lies within
// its distance_bound of the part, whose surface lies within part_extra of the input.
double combined_bound(const std::vector<const BoundingMeshResult*>& parts,
                      const RepairResult& repaired) {
  double bound = 0.0;
  for (std::size_t i = 0; i < parts.size(); ++i)
    bound = std::max(bound, parts[i]->distance_bound + repaired.part_extra[i]);
  return bound;
}

// One contraction of one part's probe, at the distance it is predicted to leave the part at.
struct Step {
  double distance;
  std::uint32_t part;
};

// A part's probe: its running largest cost per contraction, its repair distance, the
// contractions it makes whatever the budget (options_for_part's cap), and, by contractions
// taken, the certified distance over sqrt(cost) measured at every count simplified so far.
struct Curve {
  std::vector<double> history;
  double extra = 0.0;
  std::size_t first = 0;
  std::map<std::size_t, double> ratio;
};

// The certified distance over sqrt(cost) after `taken` contractions: measured there, else
// interpolated linearly between the nearest measurements, else the nearest one (1, the cost
// itself, before any).
double ratio_at(const Curve& curve, std::size_t taken) {
  if (curve.ratio.empty()) return 1.0;
  const auto above = curve.ratio.lower_bound(taken);
  if (above == curve.ratio.end()) return std::prev(above)->second;
  if (above->first == taken || above == curve.ratio.begin()) return above->second;
  const auto below = std::prev(above);
  const double t = double(taken - below->first) / double(above->first - below->first);
  return below->second + t * (above->second - below->second);
}

// Records part `curve`'s certified distance at the count `result` ended at.
void observe(Curve& curve, std::size_t vertices, const BoundingMeshResult& result) {
  const std::size_t taken = vertices - result.mesh.vertices.size();
  if (taken == 0 || taken > curve.history.size()) return;
  const double cost = curve.history[taken - 1];
  if (cost > 0.0 && result.distance_bound > 0.0)
    curve.ratio[taken] = result.distance_bound / std::sqrt(cost);
}

// Each part's vertex count under the budget: the contractions of every part (past its first)
// are taken in order of the distance they are predicted to leave their part at, ratio times
// sqrt(cost) plus extra, ties by part index, until the sum fits: the budget is spent to the
// last vertex. A part's predictions are made non-decreasing (a running maximum: the ratio
// varies along the part), so its own contractions stay in order. `threshold` receives the
// predicted distance of the last contraction taken.
std::vector<std::size_t> counts_within(const std::vector<std::size_t>& vertices,
                                       const std::vector<Curve>& curves, std::size_t budget,
                                       double& threshold) {
  std::vector<Step> steps;
  std::vector<std::size_t> counts(vertices.size());
  std::size_t total = 0, count = 0;
  for (const Curve& c : curves) count += c.history.size();
  steps.reserve(count);
  for (std::size_t i = 0; i < curves.size(); ++i) {
    const Curve& c = curves[i];
    counts[i] = vertices[i] - c.first;
    total += counts[i];
    double predicted = 0.0;
    for (std::size_t k = c.first; k < c.history.size(); ++k) {
      predicted = std::max(predicted, ratio_at(c, k + 1) * std::sqrt(c.history[k]) + c.extra);
      steps.push_back({predicted, std::uint32_t(i)});
    }
  }
  std::sort(steps.begin(), steps.end(), [](const Step& a, const Step& b) {
    return a.distance < b.distance || (a.distance == b.distance && a.part < b.part);
  });
  threshold = 0.0;
  for (const Step& s : steps) {
    if (total <= budget) break;
    --counts[s.part];
    --total;
    threshold = s.distance;
  }
  return counts;
}

}  // namespace

BoundingPartsResult bounding_parts(const RepairResult& repaired,
                                   const BoundingMeshOptions& options) {
  const std::size_t n = repaired.parts.size();
  if (repaired.part_extra.size() != n ||
      (!repaired.part_plane_weights.empty() && repaired.part_plane_weights.size() != n) ||
      (!repaired.part_voxels.empty() && repaired.part_voxels.size() != n))
    throw Error("",
                "bounding parts: part_extra, part_plane_weights and part_voxels need one "
                "entry per part");
  BoundingPartsResult result;
  std::vector<std::size_t> vertices(n);
  std::vector<BoundingMeshOptions> part_options(n);
  for (std::size_t i = 0; i < n; ++i) {
    vertices[i] = repaired.parts[i].vertices.size();
    result.input_vertices += vertices[i];
    part_options[i] = options_of_part(options, repaired, i);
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
    BoundingMeshOptions o = part_options[i];
    o.epsilon = std::min(o.epsilon, cap);
    return o;
  };
  if (probe)
    for (std::size_t i = 0; i < n; ++i) {
      BoundingMeshOptions o = capped(i);
      o.target_vertices = 0;  // as far as it goes, options_for_part's cap included
      o.record_costs = true;
      o.certify_distance = false;
      probes[i] = bounding_mesh(repaired.parts[i], o);
      curves[i].history = std::move(probes[i].cost_history);
      probes[i].cost_history.clear();
      // A capped part makes its first contractions whatever the budget.
      const std::size_t limit = part_options[i].target_vertices;
      if (limit > 0 && limit < vertices[i])
        curves[i].first = std::min(vertices[i] - limit, curves[i].history.size());
      result.minimum_vertices += probes[i].mesh.vertices.size();
      result.budget_seconds += probes[i].seconds;
    }

  // Part i simplified to `count` vertices (0: by epsilon alone; at most options_for_part's
  // cap), certified, once: a later round asking for the same count gets the same result. A
  // count a probe ended at is the probe's mesh: no need to simplify again. `by_epsilon`: it
  // stopped at the caller's epsilon (less part_extra), not at the probe's cap.
  struct Tried {
    BoundingMeshResult result;
    bool by_epsilon = false;
  };
  std::vector<std::map<std::size_t, Tried>> tried(n);
  auto simplify = [&](std::size_t i, std::size_t count) -> const Tried& {
    const auto known = tried[i].find(count);
    if (known != tried[i].end()) return known->second;
    const double epsilon = std::max(0.0, options.epsilon - repaired.part_extra[i]);
    BoundingMeshOptions o = probe ? capped(i) : part_options[i];
    if (count > 0 && (o.target_vertices == 0 || count < o.target_vertices))
      o.target_vertices = count;
    Tried t;
    BoundingMeshResult& r = t.result;
    if (probe && count == probes[i].mesh.vertices.size()) {
      r = probes[i];
      r.seconds = 0.0;  // counted with the probes
      if (options.certify_distance)
        r.distance_bound = certified(r.mesh, repaired.parts[i], options.certify_tolerance);
      if (options.record_costs) r.cost_history = curves[i].history;
    } else {
      r = bounding_mesh(repaired.parts[i], o);
    }
    // A voxel wrapper reduced to a count without the epsilon stop (options_for_part) that ends
    // farther than its epsilon is simplified again with it, as without the cap: a certified
    // result keeps epsilon. Uncertified (an intermediate, such as the hulls' input), the cap
    // stands.
    if (options.certify_distance && part_options[i].epsilon > epsilon &&
        r.distance_bound > epsilon) {
      o.epsilon = probe ? std::min(epsilon, cap) : epsilon;
      o.target_vertices = count;
      r = bounding_mesh(repaired.parts[i], o);
    }
    t.by_epsilon = r.stop_reason == "epsilon" && o.epsilon == epsilon;
    if (probe) observe(curves[i], vertices[i], r);
    return tried[i].emplace(count, std::move(t)).first->second;
  };
  auto bound_of = [&](const std::vector<std::size_t>& counts) {
    std::vector<const BoundingMeshResult*> parts(n);
    for (std::size_t i = 0; i < n; ++i) parts[i] = &simplify(i, counts[i]).result;
    return combined_bound(parts, repaired);
  };

  // Without a budget, 0 (epsilon alone); parts that fit keep every vertex.
  std::vector<std::size_t> counts(n, 0);
  if (probe)
    counts = counts_within(vertices, curves, budget, result.budget_distance);
  else if (budget > 0)
    counts = n == 1 ? std::vector<std::size_t>{budget} : vertices;
  double best = bound_of(counts);

  // The cost is a sum over the planes merged, not the distance reached: it overstates a thin
  // shell's (many planes per vertex, side strips weighted 10) and understates a part whose
  // coarse triangles bridge its concavities. So every part's certified distances so far rescale
  // its costs (measured where simplified, interpolated between), the budget is shared again, and
  // a new split is kept only where it lowers the bound. A split that does not still teaches the
  // ratios at its counts, so the rounds go on until one repeats a split already tried (the
  // measurements can tell no more there) or kMaxRounds.
  std::vector<std::vector<std::size_t>> seen{counts};
  for (int round = 0; probe && options.certify_distance && round < kMaxRounds; ++round) {
    double threshold = 0.0;
    const std::vector<std::size_t> next = counts_within(vertices, curves, budget, threshold);
    if (std::find(seen.begin(), seen.end(), next) != seen.end()) break;
    seen.push_back(next);
    const double bound = bound_of(next);
    if (bound < best) {
      best = bound;
      counts = next;
      result.budget_distance = threshold;
    }
  }

  bool any_epsilon = false;
  for (std::size_t i = 0; i < n; ++i) {
    Tried& t = tried[i].find(counts[i])->second;
    any_epsilon = any_epsilon || t.by_epsilon;
    result.parts.push_back(std::move(t.result));
  }
  result.seconds = result.budget_seconds;
  for (std::size_t i = 0; i < n; ++i) {
    const BoundingMeshResult& r = result.parts[i];
    append_mesh(result.mesh, r.mesh);
    result.contractions += r.contractions;
    result.max_cost_distance = std::max(result.max_cost_distance, r.max_cost_distance);
    result.rejected_infeasible += r.rejected_infeasible;
    result.rejected_topology += r.rejected_topology;
    result.rejected_geometry += r.rejected_geometry;
    result.seconds += r.seconds;
    if (r.stop_reason == "no valid contraction" || result.stop_reason.empty())
      result.stop_reason = r.stop_reason;
  }
  result.distance_bound = options.certify_distance ? best : -1.0;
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

void certify_parts(const RepairResult& repaired, double tolerance, BoundingPartsResult& result) {
  if (result.parts.size() != repaired.parts.size() ||
      repaired.part_extra.size() != repaired.parts.size())
    throw Error("", "certify parts: one result and one part_extra per part");
  std::vector<const BoundingMeshResult*> parts;
  for (std::size_t i = 0; i < result.parts.size(); ++i) {
    BoundingMeshResult& r = result.parts[i];
    r.distance_bound = certified(r.mesh, repaired.parts[i], tolerance);
    parts.push_back(&r);
  }
  result.distance_bound = combined_bound(parts, repaired);
}

}  // namespace safehull
