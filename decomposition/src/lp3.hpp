// A small linear programme in three unknowns, for the hull reduction.
#pragma once

#include <vector>

#include "safehull/mesh.hpp"

namespace safehull::detail {

/// The half-space n.v >= d (n unit). Not core's detail::HalfSpace (c.x >= e for the vertex
/// placement): one name for two types in one binary would break the one-definition rule.
struct LpHalfSpace {
  Vec3 n;
  double d;
};

/// Minimise c.v subject to n.v >= d for `cons`, near `centre` (`scale` about the constraints'
/// spread around it, `tol` their tolerance). False when infeasible or unbounded. `guess`, when
/// given, is a point near the optimum (an earlier one): where the optimum is the clear corner
/// of the three constraints least satisfied at the guess, it is found without the full solve,
/// the same point to the last bit.
bool lp_minimise(const std::vector<LpHalfSpace>& cons, const Vec3& c, const Vec3& centre,
                 double scale, double tol, Vec3& v, const Vec3* guess = nullptr);

}  // namespace safehull::detail
