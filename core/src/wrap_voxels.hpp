// Conservative closed wrapper for triangles that do not form a closed manifold. Internal to core.
#pragma once

#include <array>
#include <cstddef>
#include <vector>

#include "safehull/mesh.hpp"

namespace safehull::detail {

struct VoxelWrap {
  std::vector<Mesh> parts;    ///< closed, outward, manifold: one per connected shell
  double extra_distance = 0;  ///< every wrapper point lies within this of a wrapped triangle
  double voxel_size = 0;
  std::size_t marked_voxels = 0;  ///< voxels that touch a wrapped triangle
  std::size_t fixed_voxels = 0;   ///< added to remove non-manifold voxel configurations
};

/// Voxel shell of `triangles` (points and segments allowed: degenerate triangles): the boundary of
/// a solid union of grid cubes that contains every point of every triangle, with its enclosed
/// space filled. `distance_budget` (> 0) is the extra distance aimed at; the grid is coarsened
/// only when it would exceed `max_cells`, and `extra_distance` always tells the truth.
VoxelWrap wrap_with_voxels(const std::vector<std::array<Vec3, 3>>& triangles,
                           double distance_budget, std::size_t max_cells = std::size_t(1) << 27);

}  // namespace safehull::detail
