#include "triangle_tests.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace safehull::detail {

using Eigen::Vector2d;
using Eigen::Vector3d;

namespace {

struct Plane {
  Vector3d n;  // unit normal
  double d;
  bool valid;
};

// 2D helpers for the coplanar case, in the plane's dominant projection.
double cross2(const Vector2d& a, const Vector2d& b, const Vector2d& c) {
  return (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
}

Vector2d project(const Vector3d& p, int drop) {
  return drop == 0   ? Vector2d(p.y(), p.z())
         : drop == 1 ? Vector2d(p.z(), p.x())
                     : Vector2d(p.x(), p.y());
}

// Does 2D segment pq meet 2D triangle abc (ccw or cw) anywhere, boundaries included within tol?
bool segment_meets_triangle_2d(const Vector2d& p, const Vector2d& q, const Vector2d* t,
                               double tol) {
  const double orient = cross2(t[0], t[1], t[2]) > 0 ? 1.0 : -1.0;
  auto inside = [&](const Vector2d& x) {
    for (int i = 0; i < 3; ++i) {
      const Vector2d& a = t[i];
      const Vector2d& b = t[(i + 1) % 3];
      const double len = (b - a).norm();
      if (orient * cross2(a, b, x) < -tol * len) return false;
    }
    return true;
  };
  // A point (the crossing of a segment with the plane comes as p == q): one inside() says all,
  // and the second, the same pure test again, cost a third of the call.
  const bool point = p == q;
  if (inside(p) || (!point && inside(q))) return true;
  const double pq = (q - p).norm();
  if (!(pq > 0)) return false;  // a point: inside() said all
  for (int i = 0; i < 3; ++i) {
    const Vector2d& a = t[i];
    const Vector2d& b = t[(i + 1) % 3];
    const double ab = (b - a).norm();
    const double s1 = cross2(p, q, a), s2 = cross2(p, q, b);
    const double s3 = cross2(a, b, p), s4 = cross2(a, b, q);
    if (std::abs(s1) <= tol * pq && std::abs(s2) <= tol * pq) {
      // Collinear (grid lines of a flat region): they meet only if the intervals overlap.
      const Vector2d dir = (q - p) / pq;
      const double p1 = dir.dot(q - p), a0 = dir.dot(a - p), a1 = dir.dot(b - p);
      if (std::max(std::min(0.0, p1), std::min(a0, a1)) <=
          std::min(std::max(0.0, p1), std::max(a0, a1)) + tol)
        return true;
      continue;
    }
    const bool cross_pq =
        (s1 <= tol * pq && s2 >= -tol * pq) || (s1 >= -tol * pq && s2 <= tol * pq);
    const bool cross_ab =
        (s3 <= tol * ab && s4 >= -tol * ab) || (s3 >= -tol * ab && s4 <= tol * ab);
    if (cross_pq && cross_ab) return true;
  }
  return false;
}

// Does segment pq meet triangle t (with plane pl) anywhere, boundaries included within tol?
bool segment_meets_triangle(const Vector3d& p, const Vector3d& q, const Vector3d* t,
                            const Plane& pl, double tol) {
  const double dp = pl.n.dot(p) - pl.d, dq = pl.n.dot(q) - pl.d;
  if ((dp > tol && dq > tol) || (dp < -tol && dq < -tol)) return false;
  int drop = 0;
  pl.n.cwiseAbs().maxCoeff(&drop);
  const Vector2d t2[3] = {project(t[0], drop), project(t[1], drop), project(t[2], drop)};
  if (std::abs(dp) <= tol && std::abs(dq) <= tol)
    return segment_meets_triangle_2d(project(p, drop), project(q, drop), t2, tol);
  // The segment crosses the plane once: test the crossing point (and, to stay conservative when
  // an endpoint grazes the plane, the grazing endpoint).
  Vector3d x;
  if (std::abs(dp) <= tol)
    x = p;
  else if (std::abs(dq) <= tol)
    x = q;
  else
    x = p + (q - p) * (dp / (dp - dq));
  const Vector2d x2 = project(x, drop);
  return segment_meets_triangle_2d(x2, x2, t2, tol);
}

}  // namespace

bool triangles_intersect(const TriangleRef& a, const TriangleRef& b, double tol,
                         bool sides_tested) {
  int shared_a[3], shared_b[3], shared = 0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      if (a.id[i] == b.id[j]) shared_a[shared] = i, shared_b[shared] = j, ++shared;
  if (!a.valid || !b.valid) return true;  // degenerate: refuse
  const Plane pa{a.n, a.d, true}, pb{b.n, b.d, true};
  if (shared >= 3) return true;
  if (shared == 2) {
    // Two triangles on one edge meet elsewhere only when folded flat onto each other.
    return pa.n.dot(pb.n) < -(1.0 - 1e-10);
  }
  // Quick rejection: the unshared vertices of one triangle strictly on one side of the other's
  // plane (shared vertices lie on both planes and decide nothing).
  auto separated = [&](const Plane& pl, const TriangleRef& t, const int* shared_t) {
    int pos = 0, neg = 0, count = 0;
    for (int i = 0; i < 3; ++i) {
      if (shared == 1 && i == shared_t[0]) continue;
      const double d = pl.n.dot(t.p[i]) - pl.d;
      pos += d > tol;
      neg += d < -tol;
      ++count;
    }
    return pos == count || neg == count;
  };
  if (!sides_tested && (separated(pa, b, shared_b) || separated(pb, a, shared_a))) return false;
  if (shared == 1) {
    // Beyond the shared vertex s, the triangles meet iff the edge of one opposite s meets the
    // other.
    const int ia = shared_a[0], ib = shared_b[0];
    return segment_meets_triangle(a.p[(ia + 1) % 3], a.p[(ia + 2) % 3], b.p, pb, tol) ||
           segment_meets_triangle(b.p[(ib + 1) % 3], b.p[(ib + 2) % 3], a.p, pa, tol);
  }
  for (int i = 0; i < 3; ++i) {
    if (segment_meets_triangle(a.p[i], a.p[(i + 1) % 3], b.p, pb, tol)) return true;
    if (segment_meets_triangle(b.p[i], b.p[(i + 1) % 3], a.p, pa, tol)) return true;
  }
  return false;
}

}  // namespace safehull::detail
