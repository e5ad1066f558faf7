// Gruber's estimate of the bulge of a hull reduced to a vertex cap (segment_estimate.hpp).
#include "segment_estimate.hpp"

#include <algorithm>
#include <cmath>

namespace safehull::detail {

double reduction_estimate(const std::vector<Vec3>& points, const std::vector<Triangle>& faces,
                          std::size_t vertices, std::size_t cap, double trigger,
                          std::vector<double>& defect, std::vector<double>& area) {
  if (vertices <= cap) return 0.0;  // no reduction at all
  // A hull just above the cap loses only a few vertices: ramp up to the full estimate at 2 cap.
  const double ramp = std::min(1.0, static_cast<double>(vertices - cap) / static_cast<double>(cap));
  const double scale = ramp * kReductionFactor / static_cast<double>(cap);
  // The defects of a convex polytope sum to 4 pi, so by Cauchy-Schwarz the integral is at most
  // sqrt(4 pi area), and its area at most that of its box: most hulls are ruled out without
  // computing an angle, many without visiting a face.
  if (faces.empty()) return 0.0;
  Vec3 lo = points[0], hi = lo;  // the box of the points is that of their hull
  for (const Vec3& p : points) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  const Vec3 d = hi - lo;
  const double box_area = 2.0 * (d.x() * d.y() + d.y() * d.z() + d.z() * d.x());
  if (scale * std::sqrt(4.0 * M_PI * box_area) <= trigger) return 0.0;
  double total = 0.0;
  for (const Triangle& f : faces)
    total += (points[f[1]] - points[f[0]]).cross(points[f[2]] - points[f[0]]).norm();
  if (scale * std::sqrt(2.0 * M_PI * total) <= trigger) return 0.0;
  defect.assign(points.size(), 2.0 * M_PI);
  area.assign(points.size(), 0.0);
  for (const Triangle& f : faces) {
    const Vec3 e[3] = {points[f[1]] - points[f[0]], points[f[2]] - points[f[1]],
                       points[f[0]] - points[f[2]]};
    const double a = e[0].cross(e[2]).norm() / 6.0;
    for (int k = 0; k < 3; ++k) {
      // The angle at corner k, between the edges leaving it (atan2 is accurate near 0 and pi).
      const Vec3& out = e[k];
      const Vec3 in = -e[(k + 2) % 3];
      defect[f[k]] -= std::atan2(out.cross(in).norm(), out.dot(in));
      area[f[k]] += a;
    }
  }
  double integral = 0.0;
  for (std::size_t v = 0; v < points.size(); ++v)
    integral += std::sqrt(std::max(0.0, defect[v]) * area[v]);
  const double estimate = scale * integral;
  return estimate > trigger ? estimate : 0.0;
}

}  // namespace safehull::detail
