// Conservative triangle intersection tests for the contraction validity check. Internal to core.
// "Conservative" means: touching, or too close to call in floating point, counts as intersecting,
// so a contraction is refused rather than risking a self-intersection.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#ifdef __SSE2__
#include <emmintrin.h>
#endif

namespace safehull::detail {

struct TriangleRef {
  Eigen::Vector3d p[3];
  int id[3];  ///< vertex indices, to recognise shared vertices (ids must be distinct per triangle)
  Eigen::Vector3d n = Eigen::Vector3d::Zero();  ///< unit normal, set by set_plane
  double d = 0.0;                               ///< n.p[0]
  bool valid = false;                           ///< false: zero area, or set_plane not called
};

/// Computes the plane of t from its points; call before triangles_intersect (once per triangle,
/// however many others it is tested against). Inline: the self-intersection check calls it for
/// ~30 triangles a contraction, and the call cost a quarter of it.
inline void set_plane(TriangleRef& t) {
  Eigen::Vector3d n = (t.p[1] - t.p[0]).cross(t.p[2] - t.p[0]);
  const double len = n.norm();
  if (!(len > 0)) {
    t.n = Eigen::Vector3d::Zero();
    t.d = 0.0;
    t.valid = false;
    return;
  }
  n /= len;
  t.n = n;
  t.d = n.dot(t.p[0]);
  t.valid = true;
}

/// True when the two triangles intersect anywhere except in the vertices (or the edge) they share.
/// A triangle without a valid plane (degenerate) counts as intersecting.
/// `tolerance` is a length below which distances count as zero.
/// `sides_tested`: the caller has already found that neither triangle's unshared vertices lie
/// strictly on one side of the other's plane (that quick rejection is then skipped; the answer is
/// the same).
bool triangles_intersect(const TriangleRef& a, const TriangleRef& b, double tolerance,
                         bool sides_tested = false);

/// Whether closed boxes overlap, one fixed box against many, without a branch (overlaps come at
/// no predictable place) and on SSE2 pairs: a box is stored as (lo, -hi), the query as (hi, -lo),
/// and the two are apart exactly when some stored entry is greater (lo > hi', or -hi > -lo', that
/// is hi < lo'; negation is exact and a NaN compares false either way, as in the six scalar
/// comparisons lo > hi', hi < lo'). Three packed compares instead of six.
struct BoxQuery {
  static void store(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, double* box) {
    for (int i = 0; i < 3; ++i) box[i] = lo[i], box[3 + i] = -hi[i];
  }
#ifdef __SSE2__
  BoxQuery(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi)
      : v{_mm_set_pd(hi.y(), hi.x()), _mm_set_pd(-lo.x(), hi.z()), _mm_set_pd(-lo.z(), -lo.y())} {}
  bool meets(const double* box) const {  ///< box: as store() wrote it
    const __m128d apart = _mm_or_pd(
        _mm_or_pd(_mm_cmpgt_pd(_mm_loadu_pd(box), v[0]), _mm_cmpgt_pd(_mm_loadu_pd(box + 2), v[1])),
        _mm_cmpgt_pd(_mm_loadu_pd(box + 4), v[2]));
    return _mm_movemask_pd(apart) == 0;
  }
  __m128d v[3];
#else
  BoxQuery(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
    for (int i = 0; i < 3; ++i) v[i] = hi[i], v[3 + i] = -lo[i];
  }
  bool meets(const double* box) const {
    bool apart = false;
    for (int i = 0; i < 6; ++i) apart |= box[i] > v[i];
    return !apart;
  }
  double v[6];
#endif
};

}  // namespace safehull::detail
