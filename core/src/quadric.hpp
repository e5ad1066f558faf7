// Quadrics of squared plane distances, stored as the 10 distinct entries of a symmetric 4x4 matrix.
// Internal to core.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace safehull::detail {

/// Q(x) = x^T A x - 2 b^T x + c: the sum of w * (n.x - d)^2 over planes (n, d).
struct Quadric {
  double a00 = 0, a01 = 0, a02 = 0, a11 = 0, a12 = 0, a22 = 0;
  double b0 = 0, b1 = 0, b2 = 0;
  double c = 0;

  /// w * (n.x - d)^2 for a unit normal n.
  static Quadric plane(const Eigen::Vector3d& n, double d, double w = 1.0) {
    Quadric q;
    q.a00 = w * n.x() * n.x();
    q.a01 = w * n.x() * n.y();
    q.a02 = w * n.x() * n.z();
    q.a11 = w * n.y() * n.y();
    q.a12 = w * n.y() * n.z();
    q.a22 = w * n.z() * n.z();
    q.b0 = w * d * n.x();
    q.b1 = w * d * n.y();
    q.b2 = w * d * n.z();
    q.c = w * d * d;
    return q;
  }

  Quadric& operator+=(const Quadric& o) {
    a00 += o.a00, a01 += o.a01, a02 += o.a02, a11 += o.a11, a12 += o.a12, a22 += o.a22;
    b0 += o.b0, b1 += o.b1, b2 += o.b2, c += o.c;
    return *this;
  }
  Quadric& operator-=(const Quadric& o) {
    a00 -= o.a00, a01 -= o.a01, a02 -= o.a02, a11 -= o.a11, a12 -= o.a12, a22 -= o.a22;
    b0 -= o.b0, b1 -= o.b1, b2 -= o.b2, c -= o.c;
    return *this;
  }
  friend Quadric operator+(Quadric a, const Quadric& b) { return a += b; }
  friend Quadric operator-(Quadric a, const Quadric& b) { return a -= b; }

  Eigen::Matrix3d A() const {
    Eigen::Matrix3d m;
    m << a00, a01, a02, a01, a11, a12, a02, a12, a22;
    return m;
  }
  Eigen::Vector3d b() const { return {b0, b1, b2}; }

  double operator()(const Eigen::Vector3d& x) const {
    const double ax = a00 * x.x() + a01 * x.y() + a02 * x.z();
    const double ay = a01 * x.x() + a11 * x.y() + a12 * x.z();
    const double az = a02 * x.x() + a12 * x.y() + a22 * x.z();
    return x.x() * ax + x.y() * ay + x.z() * az - 2.0 * (b0 * x.x() + b1 * x.y() + b2 * x.z()) + c;
  }
};

// The bevel term of Eq. 4 for an edge between unit normals n0 and n1: weight * (b.x - d)^2 with
// b the unit bisector plane through the edge. The paper's alpha = <n0,n1> makes x^T Q(e) x bound
// the squared distance to the edge's two half-planes for <n0,n1> >= 0, but not for sharp edges
// (a thin blade or a deep fold, <n0,n1> < 0): a point beyond the ridge, close to both planes but
// far from both half-planes, gets a cost below its squared distance. Solving the 2D cross-section
// (rays at +-phi, the point beyond the tip needs (1 + a)(1 + 2 alpha) >= 1) gives the smallest
// alpha that holds there, alpha = -a / (2 (1 + a)); with |n0 + n1|^2 = 2 (1 + a) its weight on the
// unit bisector plane is simply -a. The test "bevel bound" checks both branches numerically.
inline Quadric bevel_quadric(const Eigen::Vector3d& n0, const Eigen::Vector3d& n1,
                             const Eigen::Vector3d& p, const Eigen::Vector3d& q) {
  const double a = n0.dot(n1);
  Eigen::Vector3d b;
  double weight;
  if (a >= 0) {
    b = (n0 + n1).normalized();
    weight = a * (n0 + n1).squaredNorm();
  } else {
    // n0 + n1 vanishes for a full fold; the bisector direction is better found as edge x (n0 - n1).
    b = (q - p).cross(n0 - n1);
    const double len = b.norm();
    if (!(len > 0)) return Quadric{};
    b /= len;
    weight = -a;
  }
  return Quadric::plane(b, b.dot(p), weight);
}

}  // namespace safehull::detail
