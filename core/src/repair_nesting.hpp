// Nesting proofs for make_closed (cavities, nested parts). Internal to core.
#pragma once

#include <vector>

#include "safehull/mesh.hpp"
#include "safehull/repair.hpp"

namespace safehull::detail {

struct Shell {
  Mesh mesh;
  double volume = 0.0;
  Vec3 lo, hi;
  std::vector<int> cavities;  ///< indices of inward shells that belong with this one
};

/// Inward shells proven to lie inside a closed outward shell (all vertices inside by winding
/// number, no contact with it or its other cavities) become its cavities; the others are flipped
/// outward (`inward` cleared, flips counted). `tol`: distances below it count as contact.
void attach_cavities(std::vector<Shell>& shells, std::vector<char>& inward, double tol,
                     double& work, RepairReport& report);

/// One part per outward shell with its cavities; parts proven inside another part are dropped.
std::vector<Mesh> assemble_parts(const std::vector<Shell>& shells, const std::vector<char>& inward,
                                 double tol, double& work, RepairReport& report);

}  // namespace safehull::detail
