// Bounding convex decomposition: Mamou–Ghorbel dual-graph segmentation of a closed mesh into
// convex hulls whose union contains the input.
#pragma once

#include <cstddef>
#include <limits>
#include <vector>

#include "safehull/mesh.hpp"

namespace safehull {

/// A convex polytope: vertices and outward (counter-clockwise) triangles of its boundary.
struct ConvexHull {
  Mesh mesh;
};

struct DecomposeOptions {
  std::size_t max_hulls = 16;          ///< stop merging at this cluster count
  std::size_t max_hull_vertices = 32;  ///< each hull reduced conservatively to at most this many
  /// Stop merging when the cheapest merge has concavity above this (mesh units); <= 0 picks 2% of
  /// the diagonal.
  double concavity = 0.0;
};

struct DecomposeResult {
  std::vector<ConvexHull> hulls;
  double max_bulge = 0.0;      ///< largest distance of a hull point beyond the input (mesh units)
  double volume_ratio = 0.0;   ///< total hull volume / input volume
  double seconds = 0.0;
};

/// `input` must be closed and manifold (the bounding mesh); `original` is what must be contained
/// (defaults to `input` when empty): every original triangle ends up inside the union of the hulls.
DecomposeResult decompose(const Mesh& input, const DecomposeOptions& options,
                          const Mesh& original = Mesh{});

}  // namespace safehull
