#include "solid.hpp"

#include <algorithm>
#include <cmath>

namespace safehull::detail {

namespace {

// Where the vertical line through (x, y) crosses triangle (a, b, c): its height and the sign of
// the triangle's facing in z (+1 up), or sign 0 when it misses. A line through an edge or a
// vertex shared by triangles that face the same way is given to exactly one of them (the
// top-left rule of rasterisers, on edge functions that are exactly zero there), so crossings
// are neither lost nor counted twice; where the faces fold over (a silhouette) it meets both or
// neither, and their opposite signs cancel, as they should.
struct Crossing {
  double z = 0.0;
  int sign = 0;
};

bool owns_edge(double ex, double ey) {  // edge direction, counter-clockwise triangle
  return ey < 0.0 || (ey == 0.0 && ex > 0.0);
}

// Twice the signed area of the triangle's xy footprint, as cross() needs it; kept with each
// entry of a bin (a line test per entry, many per triangle).
double footprint(const Vec3& a, const Vec3& b, const Vec3& c) {
  return (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
}

// `d`: footprint(a, b, c).
Crossing cross(double x, double y, const Vec3& a, const Vec3& b, const Vec3& c, double d) {
  Crossing out;
  if (d == 0.0) return out;
  const int sign = d > 0.0 ? 1 : -1;
  // Edge functions of the edges opposite a, b and c, positive inside for either orientation
  // (negated rather than multiplied by the sign: the same numbers, fewer instructions).
  const Vec3* p[3] = {&a, &b, &c};
  double e[3];
  for (int k = 0; k < 3; ++k) {
    const Vec3& u = *p[(k + 1) % 3];
    const Vec3& w = *p[(k + 2) % 3];
    const double f = (u.x() - x) * (w.y() - y) - (u.y() - y) * (w.x() - x);
    e[k] = sign > 0 ? f : -f;
    if (e[k] < 0.0) return out;
    if (e[k] == 0.0) {
      const double ex = sign * (w.x() - u.x()), ey = sign * (w.y() - u.y());
      if (!owns_edge(ex, ey)) return out;
    }
  }
  const double ad = std::abs(d);
  out.z = (e[0] * a.z() + e[1] * b.z() + e[2] * c.z()) / ad;
  out.sign = sign;
  return out;
}

}  // namespace

VerticalRays::VerticalRays(const Mesh& mesh) : mesh_(mesh) {
  const Box box = bounding_box(mesh);
  lo_ = box.min;
  const Vec3 size = box.size();
  const double n = std::max<double>(1.0, std::sqrt(static_cast<double>(mesh.triangles.size())));
  cell_ = std::max({size.x(), size.y(), 1e-300}) / n;
  nx_ = std::max(1, static_cast<int>(std::ceil(size.x() / cell_)));
  ny_ = std::max(1, static_cast<int>(std::ceil(size.y() / cell_)));
  // Two passes over the triangles (count, then place) build the bins as one flat array.
  const std::size_t bins = static_cast<std::size_t>(nx_) * ny_;
  start_.assign(bins + 1, 0);
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<std::size_t> fill;
    if (pass == 1) {
      for (std::size_t b = 0; b < bins; ++b) start_[b + 1] += start_[b];
      entries_.resize(start_[bins]);
      fill.assign(start_.begin(), start_.end() - 1);
    }
    for (int t = 0; t < static_cast<int>(mesh.triangles.size()); ++t) {
      const Triangle& tri = mesh.triangles[t];
      Vec3 a = mesh.vertices[tri[0]], b = a;
      for (int k = 1; k < 3; ++k) {
        a = a.cwiseMin(mesh.vertices[tri[k]]);
        b = b.cwiseMax(mesh.vertices[tri[k]]);
      }
      const int x0 = std::clamp(static_cast<int>((a.x() - lo_.x()) / cell_), 0, nx_ - 1);
      const int x1 = std::clamp(static_cast<int>((b.x() - lo_.x()) / cell_), 0, nx_ - 1);
      const int y0 = std::clamp(static_cast<int>((a.y() - lo_.y()) / cell_), 0, ny_ - 1);
      const int y1 = std::clamp(static_cast<int>((b.y() - lo_.y()) / cell_), 0, ny_ - 1);
      for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) {
          const std::size_t bin = static_cast<std::size_t>(y) * nx_ + x;
          if (pass == 0)
            ++start_[bin + 1];
          else
            entries_[fill[bin]++] = {
                a.x(),
                b.x(),
                a.y(),
                b.y(),
                a.z(),
                b.z(),
                footprint(mesh.vertices[tri[0]], mesh.vertices[tri[1]], mesh.vertices[tri[2]]),
                t};
        }
    }
  }
}

VerticalRays::Span VerticalRays::cell(double x, double y) const {
  const double fx = (x - lo_.x()) / cell_, fy = (y - lo_.y()) / cell_;
  if (!(fx >= 0.0 && fy >= 0.0 && fx <= nx_ && fy <= ny_)) return {nullptr, nullptr};
  const int ix = std::min(static_cast<int>(fx), nx_ - 1);
  const int iy = std::min(static_cast<int>(fy), ny_ - 1);
  const std::size_t bin = static_cast<std::size_t>(iy) * nx_ + ix;
  const Entry* base = entries_.data();
  return {base + start_[bin], base + start_[bin + 1]};
}

// A line through (x, y) strictly outside a triangle's box misses the triangle, as cross() finds
// (a negative edge function) unless rounding blurs it, within an ulp or so of a vertex: the
// line would then meet the vertex, which the callers' generic positions avoid anyway.
static bool misses(const VerticalRays::Entry& e, double x, double y) {
  return x < e.x0 || x > e.x1 || y < e.y0 || y > e.y1;
}

double VerticalRays::vertical_gap(const Vec3& p, double floor) const {
  double best = std::numeric_limits<double>::infinity();
  for (const Entry& e : cell(p.x(), p.y())) {
    // A triangle wholly farther in z than the best crossing so far cannot beat it.
    if (misses(e, p.x(), p.y()) || e.z0 - p.z() >= best || p.z() - e.z1 >= best) continue;
    const Triangle& tri = mesh_.triangles[e.triangle];
    const Vec3& a = mesh_.vertices[tri[0]];
    const Vec3& b = mesh_.vertices[tri[1]];
    const Vec3& c = mesh_.vertices[tri[2]];
    const Crossing x0 = cross(p.x(), p.y(), a, b, c, e.d);
    if (x0.sign != 0) best = std::min(best, std::abs(x0.z - p.z()));
    if (best <= floor) break;
  }
  return best;
}

OutsideBound::OutsideBound(const Mesh& mesh, bool exact) : diagonal_(diagonal(mesh)) {
  rays_.emplace_back(mesh);
  if (exact) {
    exact_.emplace(mesh);
    return;
  }
  // Cyclic coordinate permutations keep the orientation, so each copy is still outward.
  for (int k = 0; k < 2; ++k) {
    permuted_[k].triangles = mesh.triangles;
    for (const Vec3& v : mesh.vertices)
      permuted_[k].vertices.push_back(k == 0 ? Vec3(v.y(), v.z(), v.x())
                                             : Vec3(v.z(), v.x(), v.y()));
  }
  rays_.emplace_back(permuted_[0]);
  rays_.emplace_back(permuted_[1]);
}

double OutsideBound::operator()(const Vec3& p, double floor) const {
  int hint = -1;
  return (*this)(p, floor, hint);
}

double OutsideBound::operator()(const Vec3& p, double floor, int& hint) const {
  if (exact_) {
    // Near the surface (most probes) the distance search stops at the first triangle closer
    // than the floor, sooner than the winding test; the answer, <= floor, is then allowed.
    if (floor > 0.0) {
      // A crossing of the vertical through p is a point of the surface: one well within the
      // floor answers for the distance without the tree (the margin covers its rounding).
      const double within = floor - 1e-9 * diagonal_;
      if (within > 0.0) {
        const double gap = rays_[0].vertical_gap(p, within);
        if (gap <= within) return gap;
      }
      const double d = exact_->distance_above(p, floor, hint);
      if (d <= floor) return d;
      return rays_[0].winding(p) >= 1 ? 0.0 : d;
    }
    return rays_[0].winding(p) >= 1 ? 0.0 : exact_->distance_above(p, floor, hint);
  }
  // One pass along z gives the winding number and that line's crossing nearest to p; a crossing
  // within the floor answers for either (inside, the answer 0 is below the floor too).
  double best;
  const int w = rays_[0].winding(p, best, floor);
  if (best <= floor) return best;
  if (w >= 1) return 0.0;
  best = std::min(best, rays_[1].vertical_gap(Vec3(p.y(), p.z(), p.x()), floor));
  if (best <= floor) return best;
  best = std::min(best, rays_[2].vertical_gap(Vec3(p.z(), p.x(), p.y()), floor));
  return std::isfinite(best) ? best : diagonal_;
}

int VerticalRays::winding(const Vec3& p) const {
  int w = 0;
  for (const Entry& e : cell(p.x(), p.y())) {
    if (e.z1 <= p.z() || misses(e, p.x(), p.y())) continue;
    const Triangle& tri = mesh_.triangles[e.triangle];
    const Vec3& a = mesh_.vertices[tri[0]];
    const Vec3& b = mesh_.vertices[tri[1]];
    const Vec3& c = mesh_.vertices[tri[2]];
    const Crossing x0 = cross(p.x(), p.y(), a, b, c, e.d);
    if (x0.sign != 0 && x0.z > p.z()) w += x0.sign;
  }
  return w;
}

int VerticalRays::winding(const Vec3& p, double& gap, double floor) const {
  int w = 0;
  gap = std::numeric_limits<double>::infinity();
  for (const Entry& e : cell(p.x(), p.y())) {
    if ((e.z1 <= p.z() && p.z() - e.z1 >= gap) || misses(e, p.x(), p.y())) continue;
    const Triangle& tri = mesh_.triangles[e.triangle];
    const Crossing x0 = cross(p.x(), p.y(), mesh_.vertices[tri[0]], mesh_.vertices[tri[1]],
                              mesh_.vertices[tri[2]], e.d);
    if (x0.sign == 0) continue;
    if (x0.z > p.z()) w += x0.sign;
    gap = std::min(gap, std::abs(x0.z - p.z()));
    if (gap <= floor) break;
  }
  return w;
}

double point_triangle_distance(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  // Closest point by Voronoi regions (Ericson, Real-Time Collision Detection 5.1.5).
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) return ap.norm();
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) return bp.norm();
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {
    const double s = d1 / (d1 - d3);
    return (p - (a + s * ab)).norm();
  }
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) return cp.norm();
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {
    const double s = d2 / (d2 - d6);
    return (p - (a + s * ac)).norm();
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
    const double s = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return (p - (b + s * (c - b))).norm();
  }
  const double denom = va + vb + vc;
  if (!(std::abs(denom) > 0.0)) {  // degenerate triangle: nearest of its edges
    const double e[3] = {(p - a).norm(), (p - b).norm(), (p - c).norm()};
    return *std::min_element(e, e + 3);
  }
  const double v = vb / denom, w = vc / denom;
  return (p - (a + v * ab + w * ac)).norm();
}

double max_distance_outside(const Mesh& closed, const VerticalRays& rays,
                            const std::vector<Vec3>& points) {
  double worst = 0.0;
  const auto& V = closed.vertices;
  for (const Vec3& p : points) {
    if (rays.winding(p) >= 1) continue;
    // Triangles under p give a quick upper bound; only a point that could beat the current
    // maximum is measured against every triangle (with early exit).
    double d = std::numeric_limits<double>::infinity();
    for (const VerticalRays::Entry& e : rays.cell(p.x(), p.y())) {
      const Triangle& tri = closed.triangles[e.triangle];
      d = std::min(d, point_triangle_distance(p, V[tri[0]], V[tri[1]], V[tri[2]]));
    }
    if (d <= worst) continue;
    for (const Triangle& tri : closed.triangles) {
      d = std::min(d, point_triangle_distance(p, V[tri[0]], V[tri[1]], V[tri[2]]));
      if (d <= worst) break;
    }
    worst = std::max(worst, d);
  }
  return worst;
}

}  // namespace safehull::detail
