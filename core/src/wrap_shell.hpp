// Thin closed shell around an open, oriented surface: the surface thickened a little to both
// sides. Internal to core (make_closed uses it before the voxel wrapper).
#pragma once

#include <array>
#include <cstddef>
#include <vector>

#include "safehull/mesh.hpp"

namespace safehull::detail {

struct ShellWrap {
  Mesh mesh;                   ///< closed, outward, manifold; empty when the surface was refused
  double extra_distance = 0;   ///< every point of the shell lies within this of the surface
  std::size_t first_side = 0;  ///< triangles from here on are the side strips at the boundary
  /// When refused: surface vertices with a fan whose triangles face no common side.
  std::vector<int> stuck;
  /// When refused for crossing itself: pairs of triangles (indices into the surface) whose
  /// shells meet even with the smallest offsets.
  std::vector<std::array<int, 2>> crossing;
};

/// `triangles` index `positions` and form one consistently oriented surface with boundary: every
/// edge has one triangle, or two that use it in opposite directions (vertices where several fans
/// meet are allowed). Returns the boundary of the union of thin prisms over its triangles, each
/// vertex offset by at most `offset` along a direction outward of all its triangles, to both
/// sides: it contains every point of every triangle (see wrap_shell.cpp) and has about twice
/// the surface's vertices. Zero-area caps are first flipped away, moving the surface by at most
/// `slack` (included in the extra distance). Refused (empty mesh) for other zero-area
/// triangles, vertices whose triangles face no common side, and surfaces whose shell would cross
/// itself (sheets closer than the offset, or the surface crossing itself): `stuck` and
/// `crossing` then say where.
ShellWrap thicken_surface(const std::vector<Vec3>& positions, std::vector<Triangle> triangles,
                          double offset, double slack);

/// The cap flips of thicken_surface on their own: false when a zero-area triangle cannot be
/// flipped away within `slack`; `moved` is raised to the largest distance a point moved.
bool flip_caps(const std::vector<Vec3>& positions, std::vector<Triangle>& triangles, double slack,
               double& moved);

/// The unit direction most outward of every unit normal (max min n.x), or zero when they face
/// no common side (or only barely: the shell's offsets need a margin).
Vec3 outward_direction(const std::vector<Vec3>& normals);

struct ShellPieces {
  std::vector<ShellWrap> shells;  ///< each closed on its own; they may overlap one another
  std::vector<Triangle> surface;  ///< the triangles after cap flips, indexed like the input
  std::vector<int> rest;          ///< triangles of `surface` no shell contains
};

/// thicken_surface, and where it refuses, the surface cut into pieces that each thicken: fans
/// without a common side are split into sub-fans that have one, triangles whose shells cross
/// go to different pieces (see wrap_pieces.cpp). Every triangle of `surface` not in `rest`
/// lies inside or on one of the shells; each shell's extra distance includes the flips'.
ShellPieces thicken_in_pieces(const std::vector<Vec3>& positions, std::vector<Triangle> triangles,
                              double offset, double slack);

}  // namespace safehull::detail
