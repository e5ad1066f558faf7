// Bounding convex decomposition: Mamou–Ghorbel dual-graph segmentation of a closed mesh into
// convex hulls whose union contains the input.
//
// The dual graph of the (bounding) mesh is clustered by dual-edge collapses, cheapest first;
// each cluster becomes the convex hull of its vertices, reduced to a vertex cap by growing it
// only (never by dropping vertices). Containment is then verified and repaired: every triangle
// of `original` and of `input` lies in one hull, and the hulls' union covers the solid exactly.
#pragma once

#include <cstddef>
#include <limits>
#include <vector>

#include "safehull/mesh.hpp"
#include "safehull/repair.hpp"

namespace safehull {

/// A convex polytope: vertices and outward (counter-clockwise) triangles of its boundary.
struct ConvexHull {
  Mesh mesh;
};

struct DecomposeOptions {
  std::size_t max_hulls = 16;          ///< hard cap on the hull count
  std::size_t max_hull_vertices = 32;  ///< each hull reduced conservatively to at most this many
  /// Below the hull cap, merging goes on while the cheapest merge has concavity at most this
  /// (mesh units): nearly convex parts become one hull. <= 0 picks 2% of the diagonal.
  double concavity = 0.0;
  /// alpha in cost = concavity / diagonal + alpha * aspect ratio (perimeter^2 / (4 pi area)).
  double aspect_weight = 1e-4;
  /// Interior coverage: the solid is checked exactly, cell by cell, on a grid of this many cells
  /// along its longest side; finer cells keep the growth that fills a void more local. 0
  /// disables the interior check (then only the surface is guaranteed to be covered).
  int interior_resolution = 24;
};

struct DecomposeResult {
  std::vector<ConvexHull> hulls;
  /// Largest distance of a hull point beyond `input` (mesh units), measured at each hull's
  /// vertices, edge midpoints and face centroids.
  double max_bulge = 0.0;
  double volume_ratio = 0.0;  ///< total hull volume (overlaps counted twice) / input volume
  double seconds = 0.0;
  std::size_t clusters = 0;  ///< clusters of the segmentation (= hulls)
  /// Convex pieces of the solid outside every reduced hull at the first check (then filled).
  std::size_t interior_uncovered = 0;
  /// Original triangles not in one hull before repair: a cluster's hull, or a reduced hull when
  /// the repairs came after the reduction (decompose tries both orders where it must).
  std::size_t original_repairs = 0;
};

/// `input` must be closed (every edge shared by two triangles) and consistently oriented (the
/// bounding mesh); `original` is what must be contained (defaults to `input` when empty): every
/// original triangle ends up inside one hull. Throws Error for open or malformed input.
DecomposeResult decompose(const Mesh& input, const DecomposeOptions& options,
                          const Mesh& original = Mesh{});

/// Largest distance beyond the closed mesh `closed` of the hulls' vertices, edge midpoints and
/// face centroids (0 when all lie inside).
double hull_bulge(const std::vector<ConvexHull>& hulls, const Mesh& closed);

/// Certified upper bound of how far any point of the hulls lies outside the closed,
/// consistently oriented mesh `closed` (branch and bound over the hull surfaces, where pieces
/// proven inside the solid count nothing). Bounds the distance a query can lose against
/// `closed` by using the hulls instead.
double certified_bulge(const std::vector<ConvexHull>& hulls, const Mesh& closed);

/// Certified upper bound of the distance from any point of the hulls' surfaces to `original`,
/// the input as loaded, whose make_closed result is `repaired`: what a distance query can lose
/// by using the hulls instead of the input. Closed input (nothing wrapped or capped): the
/// certified bulge beyond the repaired solid plus the repair's extra distance (points inside
/// the solid count nothing). Open input has no inside: the one-sided distance from the hull
/// surfaces to the input triangles, so the thin shell's thickness counts too.
double certified_loss(const std::vector<ConvexHull>& hulls, const RepairResult& repaired,
                      const Mesh& original);

}  // namespace safehull
