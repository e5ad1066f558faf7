// Real-world input: make any triangle soup into closed, oriented, manifold pieces that contain it.
#pragma once

#include <cstddef>
#include <vector>

#include "safehull/mesh.hpp"

namespace safehull {

struct RepairOptions {
  /// Weld tolerance as a fraction of the bounding-box diagonal.
  double weld_tolerance = 1e-6;
  /// Resolution target of the conservative wrapper for parts that stay open: its extra distance
  /// is at most this (mesh units). <= 0 picks 0.5% of the diagonal.
  double wrapper_distance = 0.0;
};

struct RepairReport {
  std::size_t vertices_welded = 0;
  std::size_t degenerate_removed = 0;
  std::size_t duplicates_removed = 0;
  std::size_t unreferenced_removed = 0;
  std::size_t components = 0;
  std::size_t components_closed = 0;    ///< passed through (after repair) as closed manifolds
  std::size_t components_wrapped = 0;   ///< replaced by a conservative closed wrapper
  std::size_t orientation_flips = 0;
  std::size_t nonmanifold_splits = 0;
  double extra_distance = 0.0;          ///< added to the distance bound by the wrapper (mesh units)
  double seconds = 0.0;
};

struct RepairResult {
  std::vector<Mesh> parts;  ///< each closed, consistently outward-oriented, manifold
  RepairReport report;
};

/// Every point of every input triangle lies inside or on the union of the returned parts.
RepairResult make_closed(const Mesh& input, const RepairOptions& options = {});

}  // namespace safehull
