// Inside tests and distances against a closed mesh, for coverage and bulge measurement.
#pragma once

#include <optional>
#include <vector>

#include "safehull/distance.hpp"
#include "safehull/mesh.hpp"

namespace safehull::detail {

/// Winding number along vertical rays: triangles binned by their xy footprint; the winding number
/// of p is the signed count of crossings above p (+1 where the surface faces up). Exact for a
/// closed mesh unless the ray meets an edge or vertex exactly, which the callers' generic sample
/// positions avoid.
class VerticalRays {
 public:
  explicit VerticalRays(const Mesh& mesh);
  int winding(const Vec3& p) const;
  /// The winding number, and in `gap` vertical_gap(p, floor) from the same pass: once a
  /// crossing within `floor` is found the pass stops, and the winding number is then partial.
  int winding(const Vec3& p, double& gap, double floor) const;
  /// A triangle of a bin with its bounding box: most triangles of a bin miss a given line,
  /// and the box rejects them without reaching the mesh.
  struct Entry {
    double x0, x1, y0, y1, z0, z1;
    double d;  // twice the signed area of the triangle's footprint
    int triangle;
  };
  struct Span {
    const Entry* first;
    const Entry* last;
    const Entry* begin() const { return first; }
    const Entry* end() const { return last; }
  };
  /// Triangles whose footprint may contain (x, y).
  Span cell(double x, double y) const;
  /// Distance along the vertical through p to the nearest crossing (infinity if none); once
  /// one is found within `floor`, some value <= floor.
  double vertical_gap(const Vec3& p, double floor = 0.0) const;

 private:
  const Mesh& mesh_;
  Vec3 lo_;
  double cell_ = 1.0;
  int nx_ = 1, ny_ = 1;
  std::vector<std::size_t> start_;  // bin b holds entries_[start_[b], start_[b + 1])
  std::vector<Entry> entries_;
};

/// How far a point lies outside a closed mesh: 0 inside (winding number along z), else the
/// exact distance (a closest-point query), or with `exact` false a cheap upper bound, the
/// distance to the nearest surface crossing along the x, y and z lines through the point (each
/// a path to the surface, so no shorter than the true distance). The lines fail next to flat
/// faces they only graze, where they can miss the surface.
class OutsideBound {
 public:
  /// `exact` false: never the closest-point query; a point no line meets the surface from
  /// counts as a diagonal away. The segmentation wants that: its samples of a merged hull are
  /// sparse, and a merge whose new faces only graze flat faces is better refused than trusted.
  explicit OutsideBound(const Mesh& mesh, bool exact = true);
  /// `floor`: the caller only needs the bound when it exceeds this; smaller values may be
  /// returned as any number <= floor (the remaining axes are then skipped).
  double operator()(const Vec3& p, double floor = 0.0) const;
  /// The same, with a hint for the exact distance (see MeshDistance::distance_above): probes
  /// near each other pass the same one along.
  double operator()(const Vec3& p, double floor, int& hint) const;

 private:
  Mesh permuted_[2];
  std::vector<VerticalRays> rays_;
  std::optional<MeshDistance> exact_;
  double diagonal_ = 0.0;
};

/// Distance from p to triangle (a, b, c).
double point_triangle_distance(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c);

/// The largest distance outside the solid over the barycentric grid of `n` steps a side on the
/// triangle (p0, p1, p2), if above `worst` (else `worst`): `lines`, an upper bound, clears most
/// points before `exact(q, floor)`, the distance itself, is asked. Returns as soon as the value
/// reaches `cap`; `at` receives the point of the last new maximum. The pricing of hull faces
/// near the cap (segment_union.cpp) and of refined clusters (refine_clusters.cpp) share it.
template <class Exact>
double grid_bulge(const Vec3& p0, const Vec3& p1, const Vec3& p2, int n, const OutsideBound& lines,
                  Exact&& exact, double worst, double cap, Vec3* at = nullptr) {
  for (int i = 0; i <= n; ++i)
    for (int j = 0; i + j <= n; ++j) {
      const Vec3 q =
          p0 + (p1 - p0) * (static_cast<double>(i) / n) + (p2 - p0) * (static_cast<double>(j) / n);
      if (lines(q, worst) <= worst) continue;
      const double d = exact(q, worst);
      if (d <= worst) continue;
      worst = d;
      if (at) *at = q;
      if (worst >= cap) return worst;
    }
  return worst;
}

/// Largest distance to `closed` over the points that lie outside it (winding number < 1).
double max_distance_outside(const Mesh& closed, const VerticalRays& rays,
                            const std::vector<Vec3>& points);

}  // namespace safehull::detail
