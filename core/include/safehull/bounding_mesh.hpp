// The bounding mesh: one-sided simplification by constrained edge contraction.
//
// Every contraction point v* minimises the edge quadric (the paper's Eq. 4 with a corrected bevel
// weight) subject to lying on the outer side of every plane of the triangles around both edge ends
// (inner side for an inner bounding mesh). Each tetrahedron (v*, T) over an old triangle T then has
// the same orientation, so the generalised winding number never decreases (outer) or never
// increases (inner) anywhere: the outer result contains the input, the inner result is contained by
// it.
#pragma once

#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "safehull/mesh.hpp"

namespace safehull {

enum class Side { outer, inner };
enum class Metric {
  modified,  ///< plane quadrics plus a bevel term per edge, a true bound on the wedge distance
  classic    ///< Garland–Heckbert plane quadrics, for comparison
};

struct BoundingMeshOptions {
  Side side = Side::outer;
  Metric metric = Metric::modified;
  /// Stop when the mesh has this many vertices (0: no count target).
  std::size_t target_vertices = 0;
  /// Stop at this fraction of the input vertex count (0: no ratio target).
  double target_ratio = 0.0;
  /// Stop before a contraction whose cost exceeds epsilon^2 (mesh units; infinity: no limit).
  double epsilon = std::numeric_limits<double>::infinity();
  /// Place every new vertex on a float32 coordinate, with a clearance that survives the rounding,
  /// so the result can be written as STL without leaving the promise (see round_to_float).
  bool float_vertices = false;
  /// Compute a certified upper bound of the one-sided distance result -> input after simplifying.
  bool certify_distance = true;
  /// The certification stops refining once its bound is within this (mesh units) of a distance
  /// attained (0: within 5%). Callers simplifying one part of a larger mesh pass a small fraction
  /// of the whole mesh's diagonal: a part that barely moves has a tiny distance, which 5% of
  /// would take endless refinement along every edge it crosses to certify.
  double certify_tolerance = 0.0;
  /// Weight of each input triangle's plane in the quadrics (empty: 1 each). Only costs and
  /// placement change, never the constraints: a thin shell of an open surface weights its side
  /// strips (RepairResult::part_plane_weights) so that simplifying keeps the open boundary.
  std::vector<float> plane_weights;
  /// Record BoundingMeshResult::cost_history (one value per contraction): lets a caller share a
  /// vertex budget between parts by cost instead of by size.
  bool record_costs = false;
  /// Relaxed greedy order (experimental; 0: the strict order). An edge known only by its
  /// unconstrained lower bound (2-20 times below its cost) waits until that bound times
  /// (1 + order_slack) reaches the top, so fewer edges are solved before a nearby contraction
  /// changes them again; tighter bounds (the optimum under a subset of the constraints) and exact
  /// costs keep the strict order among themselves. Each contraction then costs at most what any
  /// edge known by a tighter bound costs, and at most (1 + order_slack) times any other edge's
  /// unconstrained bound (up to the tiny midpoint pull). The promise does not depend on the
  /// order; the result does (bench_bounding_mesh's BM_bounding_mesh_relaxed has the numbers).
  /// Finite, >= 0.
  double order_slack = 0.0;
};

struct BoundingMeshResult {
  Mesh mesh;  ///< closed, manifold, no self-intersections
  std::size_t input_vertices = 0;
  std::size_t contractions = 0;
  double max_cost_distance =
      0.0;  ///< sqrt of the largest quadric cost contracted (the paper's bound)
  /// Certified upper bound of max over result points of the distance to the input (mesh units);
  /// negative when not computed.
  double distance_bound = -1.0;
  std::string stop_reason;              ///< "target", "epsilon" or "no valid contraction"
  std::size_t rejected_infeasible = 0;  ///< no point satisfies every plane constraint
  std::size_t rejected_topology = 0;    ///< link condition or tetrahedral fold
  std::size_t rejected_geometry = 0;    ///< flipped, degenerate or self-intersecting triangles
  std::size_t evaluations = 0;          ///< constrained minimisations solved
  std::size_t kept_optimal = 0;         ///< 2-ring edges whose point provably stayed optimal
  double seconds = 0.0;                 ///< simplification time, certification excluded
  /// With record_costs: entry i is the largest cost (squared distance, mesh units) of the first
  /// i + 1 contractions, so the mesh had input_vertices - i - 1 vertices once all costs up to
  /// cost_history[i] were spent. Non-decreasing. The same run stopped at a vertex target
  /// (or epsilon) makes the same first contractions: the history predicts its cost.
  std::vector<double> cost_history;
};

/// Simplify a closed, consistently oriented, manifold mesh one-sidedly. Throws Error when the
/// mesh is not closed and manifold (run make_closed first for real-world input).
BoundingMeshResult bounding_mesh(const Mesh& input, const BoundingMeshOptions& options);

/// Options for one part that make_closed returned for an input of `input_vertices`: `options`
/// unchanged, except for a part with more than max(2000, 2 x input_vertices) vertices, which is
/// reduced to that count with no epsilon stop. For voxel wrappers only (bounding_parts applies
/// it to RepairResult::part_voxels): a thin shell can pass the count too, without a staircase.
/// Why: the epsilon stop compares a sum of squared distances to every plane merged with
/// epsilon^2, which a staircase inflates; it kept 90k vertices of a 285-triangle open sphere's
/// wrapper. The result's distance bound stays certified either way.
BoundingMeshOptions options_for_part(BoundingMeshOptions options, std::size_t part_vertices,
                                     std::size_t input_vertices);

/// Round every coordinate to float32 (for STL) without giving up the promise: each vertex that is
/// not a float already moves, one at a time, to a float point strictly on the required side of the
/// planes of all its triangles (a contraction of a zero-length edge, so the same argument holds).
/// Returns the largest displacement, to be added to the distance bound. Throws Error when a vertex
/// has no such point nearby (a saddle): write OBJ, OFF or PLY then. Simplify with
/// `float_vertices` so that only input vertices can need it.
double round_to_float(Mesh& mesh, Side side);

}  // namespace safehull
