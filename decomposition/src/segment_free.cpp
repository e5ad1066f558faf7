// Normal rays cast through a uniform grid of triangles (segment_free.hpp).
#include "segment_free.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace safehull::detail {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Triangles binned by their boxes into cubic cells, about one triangle's size each.
struct Grid {
  Vec3 lo;
  double cell = 1.0;
  std::array<int, 3> n{1, 1, 1};
  std::vector<int> start;  // cell c holds items[start[c], start[c + 1])
  std::vector<int> items;

  int index(int x, int y, int z) const { return (z * n[1] + y) * n[0] + x; }
  int coordinate(double v, int axis) const {
    const int i = static_cast<int>(std::floor((v - lo[axis]) / cell));
    return std::clamp(i, 0, n[axis] - 1);
  }
};

Grid build_grid(const Mesh& mesh) {
  Grid g;
  const auto& V = mesh.vertices;
  Vec3 hi = V[0];
  g.lo = V[0];
  for (const Vec3& v : V) g.lo = g.lo.cwiseMin(v), hi = hi.cwiseMax(v);
  const double extent = std::max((hi - g.lo).maxCoeff(), 1e-300);
  const double per_axis = std::max(1.0, std::cbrt(static_cast<double>(mesh.triangles.size())));
  g.cell = extent / per_axis;
  for (int k = 0; k < 3; ++k)
    g.n[k] = std::clamp(static_cast<int>(std::ceil((hi[k] - g.lo[k]) / g.cell)), 1, 256);
  const int cells = g.n[0] * g.n[1] * g.n[2];
  std::vector<std::array<int, 6>> spans(mesh.triangles.size());
  std::vector<int> count(cells + 1, 0);
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    Vec3 a = V[tri[0]], b = a;
    for (int k = 1; k < 3; ++k) a = a.cwiseMin(V[tri[k]]), b = b.cwiseMax(V[tri[k]]);
    auto& s = spans[t];
    for (int k = 0; k < 3; ++k) s[k] = g.coordinate(a[k], k), s[3 + k] = g.coordinate(b[k], k);
    for (int z = s[2]; z <= s[5]; ++z)
      for (int y = s[1]; y <= s[4]; ++y)
        for (int x = s[0]; x <= s[3]; ++x) ++count[g.index(x, y, z) + 1];
  }
  for (int c = 0; c < cells; ++c) count[c + 1] += count[c];
  g.start = count;
  g.items.resize(count[cells]);
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& s = spans[t];
    for (int z = s[2]; z <= s[5]; ++z)
      for (int y = s[1]; y <= s[4]; ++y)
        for (int x = s[0]; x <= s[3]; ++x) g.items[count[g.index(x, y, z)]++] = static_cast<int>(t);
  }
  return g;
}

// Distance along the ray o + s d (s > `near`) to triangle (a, b, c), infinity when missed.
double hit(const Vec3& o, const Vec3& d, const Vec3& a, const Vec3& b, const Vec3& c, double near) {
  const Vec3 e1 = b - a, e2 = c - a;
  const Vec3 p = d.cross(e2);
  const double det = e1.dot(p);
  if (det == 0.0) return kInf;  // the ray runs along the triangle's plane
  const Vec3 s = o - a;
  const double u = s.dot(p) / det;
  if (u < 0.0 || u > 1.0) return kInf;
  const Vec3 q = s.cross(e1);
  const double v = d.dot(q) / det;
  if (v < 0.0 || u + v > 1.0) return kInf;
  const double t = e2.dot(q) / det;
  return t > near ? t : kInf;
}

}  // namespace

std::vector<double> free_half_lengths(const Mesh& mesh, const std::vector<Vec3>& normals,
                                      const std::vector<Vec3>& face_normals) {
  const auto& V = mesh.vertices;
  const auto& T = mesh.triangles;
  std::vector<double> out(V.size(), kInf);
  if (T.empty()) return out;
  const Grid g = build_grid(mesh);
  const double near = 1e-9 * g.cell * std::max({g.n[0], g.n[1], g.n[2]});
  std::vector<unsigned> seen(T.size(), 0u);  // triangles tested for the current ray
  for (std::size_t v = 0; v < V.size(); ++v) {
    const Vec3& o = V[v];
    const Vec3& d = normals[v];
    if (d.isZero()) continue;
    const unsigned stamp = static_cast<unsigned>(v) + 1u;
    // Cell walk (Amanatides-Woo): the nearest hit counts once it lies within the cells
    // walked so far.
    std::array<int, 3> cell, step;
    std::array<double, 3> next, delta;
    for (int k = 0; k < 3; ++k) {
      cell[k] = g.coordinate(o[k], k);
      step[k] = d[k] > 0.0 ? 1 : -1;
      const double wall = g.lo[k] + (cell[k] + (d[k] > 0.0 ? 1 : 0)) * g.cell;
      next[k] = d[k] != 0.0 ? (wall - o[k]) / d[k] : kInf;
      delta[k] = d[k] != 0.0 ? g.cell / std::abs(d[k]) : kInf;
    }
    double best = kInf;
    int best_t = -1;
    for (;;) {
      const int c = g.index(cell[0], cell[1], cell[2]);
      for (int i = g.start[c]; i < g.start[c + 1]; ++i) {
        const int t = g.items[i];
        if (seen[t] == stamp) continue;
        seen[t] = stamp;
        const auto& tri = T[t];
        const int iv = static_cast<int>(v);
        if (tri[0] == iv || tri[1] == iv || tri[2] == iv) continue;  // the ray's own fan
        const double s = hit(o, d, V[tri[0]], V[tri[1]], V[tri[2]], near);
        if (s < best) best = s, best_t = t;
      }
      const int k =
          next[0] <= next[1] ? (next[0] <= next[2] ? 0 : 2) : (next[1] <= next[2] ? 1 : 2);
      if (best <= next[k]) break;
      cell[k] += step[k];
      if (cell[k] < 0 || cell[k] >= g.n[k]) break;
      next[k] += delta[k];
    }
    if (best_t >= 0 && face_normals[best_t].dot(d) < 0.0) out[v] = 0.5 * best;
  }
  return out;
}

}  // namespace safehull::detail
