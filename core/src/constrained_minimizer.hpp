// The exact minimiser of a convex quadric subject to half-space constraints in 3D (Eq. 1 of the
// bounding mesh paper). Internal to core; exposed to tests.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace safehull::detail {

/// Weight of the pull towards the edge midpoint, relative to the quadric's trace. It makes
/// rank-deficient quadrics strictly convex; much smaller values leave the dual active-set steps
/// ill-conditioned in flat directions (cond(G) ~ 1 / weight).
constexpr double kMidpointPull = 1e-5;

/// The half-space c.x >= e.
struct HalfSpace {
  Eigen::Vector3d c;
  double e;
};

struct MinimizerResult {
  bool feasible = false;
  Eigen::Vector3d x = Eigen::Vector3d::Zero();
  int active[3] = {-1, -1, -1};  ///< indices of the constraints active at x (-1: none)
};

/// min 1/2 x^T G x - g^T x  s.t. every half-space, for a symmetric positive definite G, by the
/// dual active-set method of Goldfarb and Idnani: it starts at the unconstrained minimum and adds
/// violated constraints one at a time, dropping those whose multiplier would turn negative, so the
/// primal point stays optimal for the active subset and the dual objective grows monotonically. It
/// returns the unique optimum of the strictly convex problem, which is the cheapest feasible
/// candidate of the paper's exhaustive m = 0..3 enumeration (every candidate is the minimum on a
/// subspace of some active subset, and the KKT point is one of them), or reports infeasibility
/// when a violated constraint depends linearly on active ones with no multiplier to give up.
///
/// `start` (optional, -1 padded) names up to three constraints to try as the first active set:
/// when their equality-constrained minimum has positive multipliers it is a valid point of the
/// dual method (optimal for those constraints as inequalities), and the method goes on from there
/// instead of adding them one at a time; otherwise it starts cold. The optimum is the same
/// either way; a good guess (the active set of a neighbouring problem) saves most of the work.
MinimizerResult minimize_constrained(const Eigen::Matrix3d& G, const Eigen::Vector3d& g,
                                     const std::vector<HalfSpace>& constraints,
                                     const int* start = nullptr);

/// Does x satisfy every half-space, up to the rounding noise minimize_constrained itself
/// accepts? (The optimum of a subset of the constraints that does is the optimum of them all.)
bool satisfies_all(const std::vector<HalfSpace>& constraints, const Eigen::Vector3d& x);

/// The paper's exhaustive search: every subset of 0..3 constraints made active, minimum on its
/// subspace, the cheapest candidate satisfying all constraints. O(k^3); for tests.
MinimizerResult minimize_by_enumeration(const Eigen::Matrix3d& G, const Eigen::Vector3d& g,
                                        const std::vector<HalfSpace>& constraints,
                                        double feasibility_tolerance);

}  // namespace safehull::detail
