// Internal stages of the decomposition, shared between its translation units.
#pragma once

#include <memory>
#include <vector>

#include "hull3d.hpp"
#include "safehull/mesh.hpp"

namespace safehull::detail {

struct SegmentOptions {
  std::size_t max_clusters = 16;
  std::size_t max_hull_vertices = 32;  ///< below the cap, no merge whose hull has more
  double concavity = 0.0;              ///< absolute; merging below the cluster cap stops above it
  double aspect_weight = 1e-3;         ///< alpha of cost = concavity / diagonal + alpha * aspect
  double size_weight = 0.02;           ///< beta of + beta * area / total area (balance)
  double virtual_distance = 0.0;       ///< components closer than this get virtual dual edges
};

/// Mamou–Ghorbel dual-graph clustering. Returns the clusters as ascending triangle lists, in
/// ascending order of their first triangle. `near`, when given, receives the clusters of the
/// variant that prices the merges near the cap by the exact bulge of their hulls, or nothing
/// when that variant does not apply (no cluster concave near the cap).
std::vector<std::vector<int>> segment(const Mesh& mesh, const SegmentOptions& options,
                                      std::vector<std::vector<int>>* near = nullptr);

/// The state refine_clusters leaves for refine_deeper.
struct RefineCache;

/// The clusters (ascending triangle lists of the closed `mesh`) after moving triangles out of
/// the cluster whose hull bulges most, near its worst point or near a corner of the hull face
/// that point lies on, to the clusters beside them, a few times, each time only when that
/// lowers the larger bulge of the clusters involved (the exact distance outside the solid on a
/// grid over their hulls' faces, spaced half of `threshold`).
/// Only clusters bulging more than 1.75 `threshold` are touched; `clusters` when nothing moves.
/// The result is a partition of the same triangles, in the order segment() returns. `largest`,
/// when given, receives the largest grid bulge of the refined clusters' hulls when anything moved
/// (0 otherwise): a lower bound of the bulge of any hulls containing them.
/// `deeper`, when given and anything moved, receives what refine_deeper needs (else null); it
/// refers to `mesh`, which must outlive it.
std::vector<std::vector<int>> refine_clusters(const Mesh& mesh,
                                              const std::vector<std::vector<int>>& clusters,
                                              double threshold, double* largest = nullptr,
                                              std::shared_ptr<RefineCache>* deeper = nullptr);

/// A second refinement of the clusters given to the refine_clusters that made `cache`, with its
/// caches: it refines clusters bulging more than 1.4 `threshold` (and makes up to 16 moves).
/// Empty when that gives nothing new; `largest` its lower bound as refine_clusters'. Consumes
/// `cache` (call it once).
std::vector<std::vector<int>> refine_deeper(RefineCache& cache, double* largest = nullptr);

/// A convex polytope during reduction and repair: its vertices and outward triangles.
struct Polytope {
  std::vector<Vec3> vertices;
  std::vector<Triangle> faces;
};

/// Hull of `points` with positive volume: a flat or collinear set is thickened by `thickness`
/// along the directions it lacks (outward on both sides, so it still contains the points).
Polytope solid_hull(const std::vector<Vec3>& points, double thickness);

class OutsideBound;

/// Conservative reduction to at most `max_vertices` vertices: outward edge collapses whose new
/// vertex lies on or outside every plane around the edge (the new hull contains the old one),
/// cheapest first: by how far they leave the solid behind `outside` when given (plus a little of
/// the growth), else by the distance beyond the starting hull; a bounding box or tetrahedron
/// when no collapse is possible. The result contains the input polytope up to rounding (repair
/// with grow_to_contain). `worst`, when given with `outside`: the largest probed bulge of the
/// hulls reduced so far for the same decomposition, raised to this one's; a costlier second try
/// is only made for hulls that reach it, once it is above 0 (the others cannot set the
/// decomposition's bulge).
Polytope reduce_vertices(const Polytope& hull, std::size_t max_vertices,
                         const OutsideBound* outside = nullptr, double* worst = nullptr);

/// Scale `hull` about its vertex centroid just enough that every point lies within `tol` inside
/// every face plane computed from the returned vertices. Returns the scale factor applied - 1.
double grow_to_contain(Polytope& hull, const std::vector<Vec3>& points, double tol);

class VerticalRays;

/// A point inside the solid behind the surface cluster `triangles` of `mesh` (against its
/// mean normal), as deep as the hull of the cluster and the point can reach without leaving
/// the solid by more than the cluster's own hull does (probed at faces through the point).
/// A hull that reaches into the solid spends its vertices on the outer surface instead of a
/// base across the cluster's rim, and covers the interior behind it. False when none found.
bool inner_apex(const Mesh& mesh, const std::vector<int>& triangles, const OutsideBound& outside,
                Vec3& apex);

/// The parts of the closed solid `solid` that lie in no hull, as the vertex sets of convex
/// pieces (empty when the hulls cover it), found exactly by subtracting the hulls (face planes
/// `planes`, boxes `boxes`) from `resolution` grid cells along the solid's longest side.
/// Requires every triangle of `solid` to lie in some hull. `eps` is the plane tolerance; pieces
/// thinner than `sliver` are ignored (each of their points lies within `sliver` of a hull).
/// `cells`, when given, receives a mark for each grid cell that held a piece; given marks from
/// an earlier call with the same solid and resolution, only the marked cells are searched (for
/// hulls that have only grown since, no other cell can hold a piece).
std::vector<std::vector<Vec3>> uncovered_pieces(const std::vector<Polytope>& hulls,
                                                const std::vector<std::vector<Plane>>& planes,
                                                const std::vector<Box>& boxes, const Mesh& solid,
                                                const VerticalRays& rays, int resolution,
                                                double eps, double sliver,
                                                std::vector<char>* cells = nullptr);

/// Hull of `points` by Qhull (merged facets, triangulated): convex to Qhull's precision even
/// for many nearly coplanar points. False when Qhull fails (fewer than 4 points, flat input).
bool qhull_polytope(const std::vector<Vec3>& points, Polytope& out);

/// Largest n.p - d over the face planes: <= 0 inside, the distance beyond the hull when a face is
/// nearest.
double plane_excess(const std::vector<Plane>& planes, const Vec3& p);

}  // namespace safehull::detail
