// Quadrics of squared plane distances, stored as the 10 distinct entries of a symmetric 4x4 matrix.
// Internal to core.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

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

/// A quadric kept in float (40 bytes instead of 80), relative to an anchor point p near the
/// planes it sums (a vertex, an edge's midpoint) and in units of a length `scale` (the mesh's
/// diagonal): Q(x) = (x-p)^T A (x-p) - 2 b'^T (x-p) + c' with A unitless, b' / scale and
/// c' / scale^2 stored. Relative to a nearby anchor, b' and c' are small, so rounding them to
/// 6e-8 of their magnitude shifts the costs of nearby points by about 1e-7 of the local plane
/// offsets squared, not of the mesh's size (relative to the mesh's centre a flat face's zero cost
/// came out as noise of 1e-4 of the diagonal, squared). Costs evaluated from it are estimates for
/// ordering contractions and for the epsilon stop, never the reported distance, which is
/// certified exactly afterwards.
struct PackedQuadric {
  float a00 = 0, a01 = 0, a02 = 0, a11 = 0, a12 = 0, a22 = 0;
  float b0 = 0, b1 = 0, b2 = 0;
  float c = 0;

  static PackedQuadric pack(const Quadric& q, const Eigen::Vector3d& p, double scale) {
    const Eigen::Vector3d b = q.b() - q.A() * p;
    const double s = 1.0 / scale;
    PackedQuadric r;
    r.a00 = float(q.a00), r.a01 = float(q.a01), r.a02 = float(q.a02);
    r.a11 = float(q.a11), r.a12 = float(q.a12), r.a22 = float(q.a22);
    r.b0 = float(b.x() * s), r.b1 = float(b.y() * s), r.b2 = float(b.z() * s);
    r.c = float(q(p) * s * s);
    return r;
  }
  Quadric unpack(const Eigen::Vector3d& p, double scale) const {
    // Expanding (x-p)^T A (x-p) - 2 b'^T (x-p) + c': b = A p + b', c = c' + 2 b'.p + p^T A p.
#if defined(__SSE2__)
    // The same products and sums in the same order, two lanes at a time (SSE2 rounds each lane
    // as the scalar code does, so the result is bit for bit the scalar one): this runs three
    // times an objective, and the compiler's own vectorisation spent half its time shuffling.
    Quadric q;
    const __m128d a00_01 = load_pair(&a00), a02_11 = load_pair(&a02), a12_22 = load_pair(&a12);
    const __m128d b0_1 = load_pair(&b0), b2_c = load_pair(&b2);
    _mm_storeu_pd(&q.a00, a00_01);
    _mm_storeu_pd(&q.a02, a02_11);
    _mm_storeu_pd(&q.a12, a12_22);
    const __m128d px = _mm_set1_pd(p.x()), py = _mm_set1_pd(p.y()), pz = _mm_set1_pd(p.z());
    // (ap0, ap1) = (a00, a01) px + (a01, a11) py + (a02, a12) pz.
    const __m128d ap0_1 = _mm_add_pd(
        _mm_add_pd(_mm_mul_pd(a00_01, px), _mm_mul_pd(_mm_unpackhi_pd(a00_01, a02_11), py)),
        _mm_mul_pd(_mm_unpacklo_pd(a02_11, a12_22), pz));
    const double ap2 = q.a02 * p.x() + q.a12 * p.y() + q.a22 * p.z();
    const __m128d br0_1 = _mm_mul_pd(b0_1, _mm_set1_pd(scale));
    const double br2 = _mm_cvtsd_f64(b2_c) * scale;
    _mm_storeu_pd(&q.b0, _mm_add_pd(ap0_1, br0_1));
    q.b2 = ap2 + br2;
    // x0 px + x1 py + x2 pz for (x0, x1) in lanes.
    const __m128d pxy = _mm_set_pd(p.y(), p.x());
    auto dot = [&](__m128d x01, double x2) {
      const __m128d t = _mm_mul_pd(x01, pxy);
      return _mm_cvtsd_f64(_mm_add_sd(t, _mm_unpackhi_pd(t, t))) + x2 * p.z();
    };
    q.c = _mm_cvtsd_f64(_mm_unpackhi_pd(b2_c, b2_c)) * (scale * scale) + 2.0 * dot(br0_1, br2) +
          dot(ap0_1, ap2);
#else
    Quadric q;
    q.a00 = a00, q.a01 = a01, q.a02 = a02, q.a11 = a11, q.a12 = a12, q.a22 = a22;
    const double ap0 = q.a00 * p.x() + q.a01 * p.y() + q.a02 * p.z();
    const double ap1 = q.a01 * p.x() + q.a11 * p.y() + q.a12 * p.z();
    const double ap2 = q.a02 * p.x() + q.a12 * p.y() + q.a22 * p.z();
    const double br0 = b0 * scale, br1 = b1 * scale, br2 = b2 * scale;
    q.b0 = ap0 + br0, q.b1 = ap1 + br1, q.b2 = ap2 + br2;
    q.c = double(c) * (scale * scale) + 2.0 * (br0 * p.x() + br1 * p.y() + br2 * p.z()) +
          (ap0 * p.x() + ap1 * p.y() + ap2 * p.z());
#endif
    return q;
  }

 private:
#if defined(__SSE2__)
  // Two neighbouring floats, as doubles (the fields pair up in declaration order).
  static __m128d load_pair(const float* f) {
    return _mm_cvtps_pd(_mm_castsi128_ps(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(f))));
  }
#endif
};

// unpack reads and writes the fields in pairs.
static_assert(sizeof(PackedQuadric) == 10 * sizeof(float) && sizeof(Quadric) == 10 * sizeof(double),
              "quadric fields are packed in declaration order");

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
