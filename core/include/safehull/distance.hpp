// Distances between points and triangle meshes: a bounding volume hierarchy over triangles.
#pragma once

#include <functional>
#include <memory>
#include <vector>

#include "safehull/mesh.hpp"

namespace safehull {

/// Closest-point queries against a fixed triangle soup. Build once, query from any thread.
class MeshDistance {
 public:
  explicit MeshDistance(const Mesh& mesh);
  ~MeshDistance();
  MeshDistance(MeshDistance&&) noexcept;
  MeshDistance& operator=(MeshDistance&&) noexcept;

  /// Unsigned distance from p to the nearest triangle.
  double distance(const Vec3& p) const;
  /// The same where it exceeds `floor`; otherwise some value <= floor (found sooner: the
  /// search stops at the first triangle that close).
  double distance_above(const Vec3& p, double floor) const;
  /// The same, seeded with `hint`: -1, or what an earlier query of this object left there (its
  /// nearest triangle). A query near an earlier one then prunes with that triangle's distance
  /// from the start, and stops at once where it is within `floor`. Above `floor` the value is
  /// the same with any hint.
  double distance_above(const Vec3& p, double floor, int& hint) const;
  /// Nearest point on the mesh to p; `triangle` receives its triangle index when not null.
  Vec3 closest_point(const Vec3& p, int* triangle = nullptr) const;

 private:
  struct Tree;
  std::unique_ptr<Tree> tree_;
};

/// Bounds of the one-sided Hausdorff distance max_{x in from} d(x, to).
struct DistanceBounds {
  double lower = 0.0;  ///< attained at a sampled point
  double upper = 0.0;  ///< certified: no point of `from` is farther than this from `to`
};

/// Branch and bound over the triangles of `from` (distance is 1-Lipschitz): refines until
/// upper - lower <= max(relative_tolerance * upper, absolute_tolerance, 1e-9 of the diagonal).
/// With `inside`, an exact inside test of the closed surface `to`, points inside count 0: the
/// result bounds how far `from` gets outside the solid (a piece counts 0 when its centre is
/// inside and it lies in the ball about the centre that meets no surface).
DistanceBounds one_sided_distance(const Mesh& from, const Mesh& to,
                                  double relative_tolerance = 0.05,
                                  const std::function<bool(const Vec3&)>& inside = {},
                                  double absolute_tolerance = 0.0);

}  // namespace safehull
