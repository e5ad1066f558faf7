// The bounding mesh of an input that make_closed split into several closed parts, with one
// vertex budget shared between them by cost.
//
// Each part is simplified on its own (the union of the results contains the union of the parts,
// which contains the input). A vertex budget N is spent where it buys the most: every part is
// first simplified as far as it goes (a probe), recording its running largest cost; the budget
// then goes to the smallest common distance d = scale sqrt(cost) + part_extra at which the
// parts' vertex counts sum to at most N, and each part is simplified again to its count (the
// same first contractions, so the same cost) and certified. The cost is an estimate, not a
// distance, so each part's certified distance over sqrt(cost), measured at every count it was
// simplified to (interpolated between), rescales its costs and the budget is shared again,
// keeping a new split only where it lowers the combined bound; the rounds go on until a split
// repeats one already tried, at most 6 of them.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "safehull/bounding_mesh.hpp"
#include "safehull/repair.hpp"

namespace safehull {

struct BoundingPartsResult {
  Mesh mesh;                              ///< every part's bounding mesh, appended in order
  std::vector<BoundingMeshResult> parts;  ///< per part of the RepairResult, in order
  std::size_t input_vertices = 0;         ///< the parts' vertices, summed
  std::size_t target_vertices = 0;        ///< the budget N (0: none, epsilon only)
  /// The parts' smallest counts summed, where known (probed, or the budget was not met).
  std::size_t minimum_vertices = 0;
  std::size_t contractions = 0;    ///< summed over parts (final runs only)
  double max_cost_distance = 0.0;  ///< max over parts of sqrt(largest cost)
  /// With a budget shared by cost: the distance sqrt(cost) + part_extra that every part's count
  /// is chosen for (0 otherwise).
  double budget_distance = 0.0;
  /// Certified: max over parts of the part's distance_bound + its part_extra (mesh units);
  /// negative when not computed.
  double distance_bound = -1.0;
  /// "target" (the budget was met), "epsilon" (every part's epsilon stop came first somewhere
  /// it mattered), "no valid contraction", or "minimum above target": the parts cannot get
  /// below N together (each is as small as it goes; `warning` says so).
  std::string stop_reason;
  std::string warning;  ///< empty, or why N was not met
  std::size_t rejected_infeasible = 0, rejected_topology = 0, rejected_geometry = 0;
  double seconds = 0.0;         ///< simplification time, budget probes included, certification not
  double budget_seconds = 0.0;  ///< of that, the probes that find each part's count
};

/// Simplifies every part of `repaired` with `options`, except:
/// - plane_weights: each part takes its own (RepairResult::part_plane_weights);
/// - epsilon: each part stops at epsilon - part_extra (at 0 if that is negative), so that its
///   final distance stays within epsilon of the input;
/// - options_for_part (bounding_mesh.hpp): a voxel wrapper (RepairResult::part_voxels) of more
///   than max(2000, 2 x RepairResult::input_vertices) vertices is reduced to that count, or to
///   its share of the budget when smaller, with no epsilon stop. With certify_distance, where
///   that leaves it farther than its epsilon, it is simplified again with the epsilon stop (so
///   a certified result keeps epsilon); without, the count stands (an intermediate result, as
///   for hulls: certify it with certify_parts);
/// - target_vertices / target_ratio: one budget N for all parts together, the larger of
///   target_vertices and target_ratio times the parts' summed vertices, shared by distance (see
///   above). A probe stops before a cost of 10 diagonals (of all parts); where even the parts'
///   counts there exceed N, each part stops there, with stop_reason and warning saying so.
/// With both a budget and epsilon, each part stops at the first it reaches, as one part would.
/// Deterministic; a single part is simplified directly (no probe).
BoundingPartsResult bounding_parts(const RepairResult& repaired,
                                   const BoundingMeshOptions& options);

/// Certifies a result of bounding_parts made without certify_distance: each part's
/// distance_bound against its part (within `tolerance`, mesh units), and distance_bound.
void certify_parts(const RepairResult& repaired, double tolerance, BoundingPartsResult& result);

}  // namespace safehull
