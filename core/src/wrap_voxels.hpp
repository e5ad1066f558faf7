// Conservative closed wrapper for triangles that do not form a closed manifold. Internal to core.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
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

/// A box of grid cells: cell (x, y, z) is the cube [origin + h (x, y, z), origin + h (x+1, y+1,
/// z+1)].
struct VoxelGrid {
  static constexpr std::uint8_t kEmpty = 0, kMarked = 1, kOutside = 2, kAdded = 3;
  Vec3 origin = Vec3::Zero();
  double h = 0.0;
  long n[3] = {0, 0, 0};
  std::vector<std::uint8_t> cell;

  double coord(int axis, long i) const { return origin[axis] + static_cast<double>(i) * h; }
  std::size_t index(long x, long y, long z) const {
    return static_cast<std::size_t>(x + n[0] * (y + n[1] * z));
  }
  void unindex(std::size_t id, long& x, long& y, long& z) const {
    x = static_cast<long>(id % static_cast<std::size_t>(n[0]));
    const std::size_t r = id / static_cast<std::size_t>(n[0]);
    y = static_cast<long>(r % static_cast<std::size_t>(n[1]));
    z = static_cast<long>(r / static_cast<std::size_t>(n[1]));
  }
  bool filled(std::size_t id) const { return cell[id] == kMarked || cell[id] == kAdded; }
};

/// Distance bound of the face of solid cell `cell` on its side `axis`, `up` (1: positive side).
using FaceBound = std::function<double(std::size_t cell, int axis, int up)>;

/// The closed surface between outside cells and the rest, for a well-composed solid whose
/// border cells are outside: one mesh per connected shell, outward, coplanar faces merged into
/// rectangles without T-junctions (wrap_surface.cpp). `bound` is the largest face bound; when it
/// exceeds `give_up` no surface is built.
std::vector<Mesh> voxel_surface(const VoxelGrid& g, const FaceBound& bound_face, double give_up,
                                double& bound);

/// Voxel shell of `triangles` (points and segments allowed: degenerate triangles): the boundary of
/// a solid union of grid cubes that contains every point of every triangle, with its enclosed
/// space filled. `distance_budget` (> 0) is the extra distance aimed at; the grid is coarsened
/// only when it would exceed `max_cells`, and `extra_distance` always tells the truth.
VoxelWrap wrap_with_voxels(const std::vector<std::array<Vec3, 3>>& triangles,
                           double distance_budget, std::size_t max_cells = std::size_t(1) << 27);

}  // namespace safehull::detail
