// Thin closed shell around an open, oriented surface: the surface thickened a little to both
// sides. Internal to core (make_closed uses it before the voxel wrapper).
#pragma once

#include <cstddef>
#include <vector>

#include "safehull/mesh.hpp"

namespace safehull::detail {

struct ShellWrap {
  Mesh mesh;                   ///< closed, outward, manifold; empty when the surface was refused
  double extra_distance = 0;   ///< every point of the shell lies within this of the surface
  std::size_t first_side = 0;  ///< triangles from here on are the side strips at the boundary
};

/// `triangles` index `positions` and form one consistently oriented surface with boundary: every
/// edge has one triangle, or two that use it in opposite directions (vertices where several fans
/// meet are allowed). Returns the boundary of the union of thin prisms over its triangles, each
/// vertex offset by at most `offset` along a direction outward of all its triangles, to both
/// sides: it contains every point of every triangle (see wrap_shell.cpp) and has about twice
/// the surface's vertices. Zero-area caps are first flipped away, moving the surface by at most
/// `slack` (included in the extra distance). Refused (empty mesh) for other zero-area
/// triangles, vertices whose triangles face no common side, and surfaces whose shell would cross
/// itself (sheets closer than the offset, or the surface crossing itself): the caller wraps
/// those in voxels instead.
ShellWrap thicken_surface(const std::vector<Vec3>& positions, std::vector<Triangle> triangles,
                          double offset, double slack);

}  // namespace safehull::detail
