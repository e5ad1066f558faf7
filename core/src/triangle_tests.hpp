// Conservative triangle intersection tests for the contraction validity check. Internal to core.
// "Conservative" means: touching, or too close to call in floating point, counts as intersecting,
// so a contraction is refused rather than risking a self-intersection.
#pragma once

#include <Eigen/Core>

namespace safehull::detail {

struct TriangleRef {
  Eigen::Vector3d p[3];
  int id[3];  ///< vertex indices, to recognise shared vertices (ids must be distinct per triangle)
};

/// True when the two triangles intersect anywhere except in the vertices (or the edge) they share.
/// `tolerance` is a length below which distances count as zero.
bool triangles_intersect(const TriangleRef& a, const TriangleRef& b, double tolerance);

}  // namespace safehull::detail
