// Real-world input: make any triangle soup into closed, oriented, manifold pieces that contain it.
//
// Closed components pass through (after welding, removal of duplicate and degenerate triangles,
// splitting at non-manifold edges and vertices, and consistent outward orientation), and so do
// components whose holes are small enough to cap within the wrapper's distance budget; inward
// shells proven to lie inside a closed shell stay with it as cavities; parts proven to lie inside
// another part are dropped. Open or broken components become thin closed shells around them,
// cut into several overlapping pieces where one shell cannot be built; whatever no shell holds
// is replaced by a voxel wrapper that contains it. See repair.cpp, wrap_shell.cpp,
// wrap_pieces.cpp and wrap_voxels.cpp for the containment arguments.
#pragma once

#include <cstddef>
#include <vector>

#include "safehull/mesh.hpp"

namespace safehull {

struct RepairOptions {
  /// Weld tolerance as a fraction of the bounding-box diagonal (0: exact positions only,
  /// negative: no welding). No vertex moves farther than this.
  double weld_tolerance = 1e-6;
  /// Distance budget of the conservative wrapper for parts that stay open: its extra distance
  /// is at most this (mesh units); a thin shell uses a quarter of it, leaving the rest to the
  /// simplification that follows. Holes are capped only within it. <= 0 picks 0.5% of the
  /// diagonal.
  double wrapper_distance = 0.0;
};

struct RepairReport {
  std::size_t vertices_welded = 0;
  std::size_t degenerate_removed = 0;  ///< points/segments already covered by kept triangles
  std::size_t duplicates_removed =
      0;  ///< same vertex set as an earlier triangle, either orientation
  std::size_t unreferenced_removed = 0;  ///< input vertices no triangle uses
  std::size_t components = 0;            ///< joined across edges with exactly two triangles
  std::size_t components_closed = 0;     ///< passed through (after repair) as closed manifolds
  std::size_t components_wrapped = 0;    ///< replaced by a conservative closed wrapper
  std::size_t components_thickened = 0;  ///< of those, wrapped by thin shells only (no voxels)
  std::size_t components_capped = 0;     ///< closed by capping holes within the wrapper budget
  std::size_t holes_capped = 0;          ///< boundary loops closed by a fan from their centroid
  std::size_t orientation_flips = 0;     ///< triangles reversed
  std::size_t nonmanifold_splits = 0;    ///< non-manifold edges cut plus vertex copies made
  std::size_t cavities = 0;              ///< inward shells kept inside their outer shell's part
  std::size_t nested_dropped = 0;        ///< closed parts proven inside another part, dropped
  std::size_t wrapped_triangles = 0;     ///< input triangles given to the wrapper
  double voxel_size = 0.0;               ///< the wrapper's grid step (0 when nothing is wrapped)
  double extra_distance = 0.0;  ///< parts' surfaces lie within this of the input (mesh units)
  double seconds = 0.0;
  std::size_t shells = 0;  ///< thin shells made (several for a component cut into pieces)
};

struct RepairResult {
  std::vector<Mesh> parts;  ///< each closed, consistently outward-oriented, manifold
  /// parts[i]'s surface lies within part_extra[i] of the input (at most report.extra_distance).
  std::vector<double> part_extra;
  /// Per part, a weight per triangle for BoundingMeshOptions::plane_weights (empty: none). A thin
  /// shell's side strips get more, so that simplifying it keeps the outline of the open edge.
  std::vector<std::vector<float>> part_plane_weights;
  /// Per part, 1 where it is a voxel wrapper (a staircase, which options_for_part reduces to a
  /// vertex count instead of the epsilon stop), else 0; empty: none.
  std::vector<char> part_voxels;
  /// The input's vertex count, as given: options_for_part caps a voxel wrapper's part by it.
  std::size_t input_vertices = 0;
  RepairReport report;
};

/// Every point of every input triangle lies inside or on the union of the returned parts (up to
/// the weld tolerance), and every point of the parts' surfaces lies within
/// `report.extra_distance` of an input triangle. Deterministic. Throws Error for no triangles,
/// indices out of range, or non-finite coordinates.
RepairResult make_closed(const Mesh& input, const RepairOptions& options = {});

}  // namespace safehull
