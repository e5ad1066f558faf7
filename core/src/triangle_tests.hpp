// Conservative triangle intersection tests for the contraction validity check. Internal to core.
// "Conservative" means: touching, or too close to call in floating point, counts as intersecting,
// so a contraction is refused rather than risking a self-intersection.
#pragma once

#include <Eigen/Core>

namespace safehull::detail {

struct TriangleRef {
  Eigen::Vector3d p[3];
  int id[3];  ///< vertex indices, to recognise shared vertices (ids must be distinct per triangle)
  Eigen::Vector3d n = Eigen::Vector3d::Zero();  ///< unit normal, set by set_plane
  double d = 0.0;                               ///< n.p[0]
  bool valid = false;                           ///< false: zero area, or set_plane not called
};

/// Computes the plane of t from its points; call before triangles_intersect (once per triangle,
/// however many others it is tested against).
void set_plane(TriangleRef& t);

/// True when the two triangles intersect anywhere except in the vertices (or the edge) they share.
/// A triangle without a valid plane (degenerate) counts as intersecting.
/// `tolerance` is a length below which distances count as zero.
/// `sides_tested`: the caller has already found that neither triangle's unshared vertices lie
/// strictly on one side of the other's plane (that quick rejection is then skipped; the answer is
/// the same).
bool triangles_intersect(const TriangleRef& a, const TriangleRef& b, double tolerance,
                         bool sides_tested = false);

}  // namespace safehull::detail
