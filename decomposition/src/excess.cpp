#include "excess.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace safehull::detail {

namespace {

constexpr int kCells = 4;  // per side of each face of the cube of directions

// Cell of a unit vector on the cube of directions: the dominant axis and sign, then a
// kCells x kCells grid over that face.
int direction_cell(const Vec3& n) {
  int k = 0;
  for (int a = 1; a < 3; ++a)
    if (std::abs(n[a]) > std::abs(n[k])) k = a;
  const double m = std::abs(n[k]);
  if (!(m > 0.0)) return 0;
  const int face = 2 * k + (n[k] < 0.0 ? 1 : 0);
  const auto grid = [&](double x) {
    return std::clamp(static_cast<int>((x / m + 1.0) * 0.5 * kCells), 0, kCells - 1);
  };
  return (face * kCells + grid(n[(k + 1) % 3])) * kCells + grid(n[(k + 2) % 3]);
}

}  // namespace

PlaneGroups::PlaneGroups(const std::vector<Plane>& planes, const Vec3& inside) : inside_(inside) {
  std::vector<std::pair<int, int>> keyed;  // (cell, plane), sorted: groups in cell order
  for (int i = 0; i < static_cast<int>(planes.size()); ++i)
    keyed.emplace_back(direction_cell(planes[i].n), i);
  std::sort(keyed.begin(), keyed.end());
  for (std::size_t i = 0; i < keyed.size();) {
    std::size_t j = i;
    Group g;
    g.begin = static_cast<int>(planes_.size());
    Vec3 sum = Vec3::Zero();
    for (; j < keyed.size() && keyed[j].first == keyed[i].first; ++j) {
      planes_.push_back(planes[keyed[j].second]);
      sum += planes_.back().n;
    }
    g.end = static_cast<int>(planes_.size());
    g.axis = sum.norm() > 0.0 ? Vec3(sum.normalized()) : Vec3(1.0, 0.0, 0.0);
    g.depth = std::numeric_limits<double>::infinity();
    for (int k = g.begin; k < g.end; ++k) {
      g.cos_spread = std::min(g.cos_spread, planes_[k].n.dot(g.axis));
      g.depth = std::min(g.depth, planes_[k].d - planes_[k].n.dot(inside_));
    }
    g.cos_spread = std::clamp(g.cos_spread, -1.0, 1.0);
    g.sin_spread = std::sqrt(std::max(0.0, 1.0 - g.cos_spread * g.cos_spread));
    groups_.push_back(g);
    i = j;
  }
}

double PlaneGroups::excess(const Vec3& p) const {
  const Vec3 r = p - inside_;
  const double len = r.norm();
  // Margin for the rounding of the bound (the planes' own values are computed exactly as
  // plane_excess computes them).
  const double slack = 1e-9 * (len + 1.0);
  double worst = -std::numeric_limits<double>::infinity();
  for (const Group& g : groups_) {
    if (worst > -std::numeric_limits<double>::infinity()) {
      // n.p - d = n.r - (d - n.inside) <= max over the cone of n.r - depth.
      double reach = len;
      if (len > 0.0 && g.cos_spread > -1.0) {
        const double c = std::clamp(g.axis.dot(r) / len, -1.0, 1.0);
        if (c < g.cos_spread) {  // r outside the cone: its nearest normal is on the rim
          const double s = std::sqrt(std::max(0.0, 1.0 - c * c));
          reach = len * (c * g.cos_spread + s * g.sin_spread);
        }
      }
      if (reach - g.depth + slack < worst) continue;
    }
    for (int k = g.begin; k < g.end; ++k)
      worst = std::max(worst, planes_[k].n.dot(p) - planes_[k].d);
  }
  return worst;
}

}  // namespace safehull::detail
