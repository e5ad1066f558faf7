// Independent checkers for tests: inside/outside, distances, sampling, topology, intersections.
//
// They use the plain Mesh struct and their own geometry only, never safehull's algorithms, so a
// test that asserts containment or a distance bound with them does not trust the code under test.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "safehull/mesh.hpp"

namespace safehull::test {

// ---- Winding number -----------------------------------------------------------------------

/// Signed solid angle of triangle (a, b, c) seen from p (van Oosterom–Strackee), in [-2pi, 2pi].
double solid_angle(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& p);

/// Generalised winding number of p: sum of solid angles / 4 pi, exact per triangle, O(n).
/// For a closed outward mesh: 1 inside, 0 outside, 0.5 on the surface, k inside k nested shells.
double winding_number(const Mesh& mesh, const Vec3& p);

/// The same winding number through a hierarchy (Jacobson et al. 2013): for a box of triangles
/// not containing p, their solid angle equals that of their boundary loops closed by a fan from
/// the box centre (the two surfaces bound a region inside the box, which p is outside of). This is
/// an identity, not an approximation: results agree with winding_number to rounding. When every
/// edge cancels (a closed mesh, after merging exactly equal positions), the winding number is the
/// signed count of a ray's crossings, found through the same tree; rays passing within 1e-9
/// (barycentric) of an edge or vertex, along a plane, or starting on the surface are retried in
/// other directions, then left to the exact sum. Build once (O(n log n)), query from any thread.
class WindingNumber {
 public:
  explicit WindingNumber(const Mesh& mesh);
  ~WindingNumber();
  WindingNumber(WindingNumber&&) noexcept;
  WindingNumber& operator=(WindingNumber&&) noexcept;
  double operator()(const Vec3& p) const;

 private:
  struct Tree;
  std::unique_ptr<Tree> tree_;
};

/// Winding numbers of many points, hierarchical and parallel over points (results do not depend
/// on the thread count; 0 picks std::thread::hardware_concurrency()).
std::vector<double> winding_numbers(const Mesh& mesh, const std::vector<Vec3>& points,
                                    unsigned threads = 0);

// ---- Distances ----------------------------------------------------------------------------

/// Diagonal of the bounding box of the vertices the triangles use (unused vertices ignored).
double used_diagonal(const Mesh& mesh);

/// Distance from p to triangle (a, b, c): projection onto the plane when it falls inside,
/// otherwise the nearest of the three edges. Degenerate triangles are handled as segments.
double point_triangle_distance(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c);

/// Distance from p to the nearest triangle, brute force over every triangle.
double point_mesh_distance(const Mesh& mesh, const Vec3& p);

/// Distance to a mesh's surface through a uniform grid of triangles (exact: the search stops only
/// when no unvisited cell can hold anything nearer). Query from any thread.
class SurfaceDistance {
 public:
  explicit SurfaceDistance(const Mesh& mesh);
  ~SurfaceDistance();
  SurfaceDistance(SurfaceDistance&&) noexcept;
  SurfaceDistance& operator=(SurfaceDistance&&) noexcept;
  double operator()(const Vec3& p) const;

 private:
  struct Grid;
  std::unique_ptr<Grid> grid_;
};

/// Distances of many points to the surface (grid, parallel over points).
std::vector<double> surface_distances(const Mesh& mesh, const std::vector<Vec3>& points,
                                      unsigned threads = 0);

/// Largest distance from a point of `points` to the surface of `target` (0 for no points).
double max_distance_to(const Mesh& target, const std::vector<Vec3>& points);

/// Whether every point of `x` has a point of `y` within `tol` (brute force).
bool near_some(const std::vector<Vec3>& x, const std::vector<Vec3>& y, double tol);

/// Inside or on a closed mesh: winding number >= 0.5 or within `tol` of the surface.
bool inside_or_on(const Mesh& closed, const Vec3& p, double tol);

/// Largest distance to the surface of `container` over the points with winding number < 0.5
/// (0 when every point is inside): how far a containment promise is broken.
double max_distance_outside(const Mesh& container, const std::vector<Vec3>& points);

/// The same, orientation-blind and per component: a point is inside when |winding number| >=
/// 0.5 for some connected component (joined at equal positions). For files whose closed parts
/// are stored inside out or overlap each other.
double max_distance_outside_components(const Mesh& mesh, const std::vector<Vec3>& points);

// ---- Sampling -----------------------------------------------------------------------------

/// Uniform double in [0, 1) from a 32-bit Mersenne Twister, 53 bits, the same on every platform.
class Random {
 public:
  explicit Random(std::uint32_t seed);
  ~Random();
  double uniform();
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  Vec3 in_box(const Vec3& lo, const Vec3& hi);

 private:
  struct Engine;
  std::unique_ptr<Engine> engine_;
};

/// `n` points on the triangles, area-weighted, deterministic for a seed.
std::vector<Vec3> sample_surface(const Mesh& mesh, std::size_t n, std::uint32_t seed);

/// `n` points with winding number >= 0.5, by rejection in the bounding box. Returns fewer when the
/// solid fills too little of its box to find them in 1000 n + 10000 tries.
std::vector<Vec3> sample_interior(const Mesh& closed, std::size_t n, std::uint32_t seed);

// ---- Topology and intersections -----------------------------------------------------------

struct TopologyCheck {
  bool closed = false;    ///< no boundary edges
  bool manifold = false;  ///< no non-manifold edges or vertices, no degenerate triangles
  bool oriented = false;  ///< every two-triangle edge used once in each direction
  std::size_t boundary_edges = 0;
  std::size_t nonmanifold_edges = 0;     ///< three or more triangles
  std::size_t nonmanifold_vertices = 0;  ///< incident triangles not one edge-connected fan
  std::size_t misoriented_edges = 0;
  std::size_t degenerate_triangles = 0;  ///< repeated vertex index
  std::size_t vertices = 0;              ///< referenced by a triangle
  std::size_t edges = 0;
  std::size_t components = 0;     ///< edge-connected
  long euler_characteristic = 0;  ///< V - E + F; 2 - 2 genus per closed component
  bool ok() const { return closed && manifold && oriented; }
};
TopologyCheck check_topology(const Mesh& mesh);

/// Volume enclosed by a closed mesh (divergence theorem; positive when oriented outward).
double enclosed_volume(const Mesh& mesh);

/// Pairs of triangles that intersect: non-adjacent pairs that touch or cross, and pairs sharing a
/// vertex or an edge (by index) that meet anywhere beyond the shared element (folds, overlaps,
/// duplicates). Uniform grid over triangles; tolerance 1e-10 of the pair's size.
std::size_t count_self_intersections(const Mesh& mesh);

/// Minimal OFF reader (triangles and fans of polygons), for tests that must not depend on io.
Mesh read_off(const std::string& path);

}  // namespace safehull::test
