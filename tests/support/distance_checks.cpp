// Point-surface distances by projection and a uniform grid; containment checks built on them.
#include <algorithm>
#include <array>
#include <cmath>
#include <map>

#include "checkers.hpp"
#include "parallel.hpp"

namespace safehull::test {

namespace {

double point_segment_distance(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = b - a;
  const double len2 = ab.squaredNorm();
  double t = len2 > 0 ? (p - a).dot(ab) / len2 : 0.0;
  t = std::min(1.0, std::max(0.0, t));
  return (p - (a + t * ab)).norm();
}

}  // namespace

double used_diagonal(const Mesh& mesh) {
  Vec3 lo = Vec3::Constant(INFINITY), hi = Vec3::Constant(-INFINITY);
  for (const Triangle& t : mesh.triangles)
    for (int v : t) {
      lo = lo.cwiseMin(mesh.vertices[v]);
      hi = hi.cwiseMax(mesh.vertices[v]);
    }
  return (hi - lo).norm();
}

double point_triangle_distance(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  // Independent of core's Voronoi-region code on purpose: when the projection onto the plane
  // falls inside, that is the nearest point; otherwise the nearest point is on an edge.
  const Vec3 n = (b - a).cross(c - a);
  const double n2 = n.squaredNorm();
  const double scale2 =
      std::max({(b - a).squaredNorm(), (c - b).squaredNorm(), (a - c).squaredNorm()});
  if (n2 > 1e-24 * scale2 * scale2) {
    const double h = (p - a).dot(n) / n2;
    const Vec3 q = p - h * n;
    if ((b - a).cross(q - a).dot(n) >= 0 && (c - b).cross(q - b).dot(n) >= 0 &&
        (a - c).cross(q - c).dot(n) >= 0)
      return std::abs(h) * std::sqrt(n2);
  }
  return std::min({point_segment_distance(p, a, b), point_segment_distance(p, b, c),
                   point_segment_distance(p, c, a)});
}

double point_mesh_distance(const Mesh& mesh, const Vec3& p) {
  double best = INFINITY;
  for (const Triangle& t : mesh.triangles)
    best = std::min(best, point_triangle_distance(p, mesh.vertices[t[0]], mesh.vertices[t[1]],
                                                  mesh.vertices[t[2]]));
  return best;
}

// ---- Uniform grid -------------------------------------------------------------------------

struct SurfaceDistance::Grid {
  std::vector<Vec3> a, b, c;  // triangle corners
  Vec3 origin = Vec3::Zero();
  double h = 1.0;
  int n[3] = {0, 0, 0};
  std::vector<int> offsets, items;  // triangles of cell i: items[offsets[i] .. offsets[i+1])

  std::size_t cell_index(int i, int j, int k) const {
    return (static_cast<std::size_t>(k) * n[1] + j) * n[0] + i;
  }
  int coord(double x, int axis) const {
    return static_cast<int>(std::floor((x - origin[axis]) / h));
  }

  double query(const Vec3& p) const {
    if (a.empty()) return INFINITY;
    int cp[3];
    for (int d = 0; d < 3; ++d) cp[d] = coord(p[d], d);
    // Chebyshev distance (in cells) from p's cell to the grid and to its farthest corner.
    int k0 = 0, kmax = 0;
    for (int d = 0; d < 3; ++d) {
      k0 = std::max({k0, -cp[d], cp[d] - (n[d] - 1)});
      kmax = std::max({kmax, std::abs(cp[d]), std::abs(cp[d] - (n[d] - 1))});
    }
    double best = INFINITY;
    for (int k = k0; k <= kmax; ++k) {
      // Everything not yet visited lies in cells at least k - 1 cells away: stop when the
      // best distance found cannot be beaten there.
      if (k >= 1 && best <= (k - 1) * h) break;
      const int lo[3] = {std::max(0, cp[0] - k), std::max(0, cp[1] - k), std::max(0, cp[2] - k)};
      const int hi[3] = {std::min(n[0] - 1, cp[0] + k), std::min(n[1] - 1, cp[1] + k),
                         std::min(n[2] - 1, cp[2] + k)};
      for (int z = lo[2]; z <= hi[2]; ++z)
        for (int y = lo[1]; y <= hi[1]; ++y) {
          const bool face = std::abs(z - cp[2]) == k || std::abs(y - cp[1]) == k;
          for (int x = lo[0]; x <= hi[0]; ++x) {
            if (!face && std::abs(x - cp[0]) != k) {
              // Jump over the shell's interior in x.
              if (x < cp[0] + k) x = std::max(x, cp[0] + k - 1);
              continue;
            }
            const std::size_t cell = cell_index(x, y, z);
            if (offsets[cell] == offsets[cell + 1]) continue;
            // Distance from p to the cell's box: skip cells that cannot beat the best.
            Vec3 lo_c = origin + h * Vec3(x, y, z);
            Vec3 d = (lo_c - p).cwiseMax(p - (lo_c + Vec3::Constant(h))).cwiseMax(0.0);
            if (d.norm() >= best) continue;
            for (int i = offsets[cell]; i < offsets[cell + 1]; ++i) {
              const int t = items[i];
              best = std::min(best, point_triangle_distance(p, a[t], b[t], c[t]));
            }
          }
        }
    }
    return best;
  }
};

SurfaceDistance::SurfaceDistance(const Mesh& mesh) : grid_(std::make_unique<Grid>()) {
  Grid& g = *grid_;
  for (const Triangle& t : mesh.triangles) {
    g.a.push_back(mesh.vertices[t[0]]);
    g.b.push_back(mesh.vertices[t[1]]);
    g.c.push_back(mesh.vertices[t[2]]);
  }
  const std::size_t m = g.a.size();
  if (m == 0) return;
  Vec3 lo = Vec3::Constant(INFINITY), hi = Vec3::Constant(-INFINITY);
  double extent = 0.0;
  for (std::size_t t = 0; t < m; ++t) {
    Vec3 tlo = g.a[t].cwiseMin(g.b[t]).cwiseMin(g.c[t]);
    Vec3 thi = g.a[t].cwiseMax(g.b[t]).cwiseMax(g.c[t]);
    lo = lo.cwiseMin(tlo);
    hi = hi.cwiseMax(thi);
    extent += (thi - tlo).maxCoeff();
  }
  const Vec3 size = hi - lo;
  // Cells about the size of a triangle, at most ~8 cells per triangle in total.
  g.h = std::max({1.5 * extent / m, size.maxCoeff() / 1024.0, 1e-300});
  const double max_cells = std::max(8.0 * m, 4096.0);
  while ((size.x() / g.h + 1) * (size.y() / g.h + 1) * (size.z() / g.h + 1) > max_cells)
    g.h *= 1.25;
  g.origin = lo;
  for (int d = 0; d < 3; ++d) g.n[d] = std::max(1, static_cast<int>(size[d] / g.h) + 1);
  const std::size_t cells = static_cast<std::size_t>(g.n[0]) * g.n[1] * g.n[2];
  g.offsets.assign(cells + 1, 0);
  auto range = [&](std::size_t t, int r0[3], int r1[3]) {
    Vec3 tlo = g.a[t].cwiseMin(g.b[t]).cwiseMin(g.c[t]);
    Vec3 thi = g.a[t].cwiseMax(g.b[t]).cwiseMax(g.c[t]);
    for (int d = 0; d < 3; ++d) {
      r0[d] = std::min(g.n[d] - 1, std::max(0, g.coord(tlo[d], d)));
      r1[d] = std::min(g.n[d] - 1, std::max(0, g.coord(thi[d], d)));
    }
  };
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<int> fill;
    if (pass == 1) {
      for (std::size_t i = 0; i < cells; ++i) g.offsets[i + 1] += g.offsets[i];
      g.items.resize(g.offsets[cells]);
      fill.assign(g.offsets.begin(), g.offsets.end() - 1);
    }
    for (std::size_t t = 0; t < m; ++t) {
      int r0[3], r1[3];
      range(t, r0, r1);
      for (int z = r0[2]; z <= r1[2]; ++z)
        for (int y = r0[1]; y <= r1[1]; ++y)
          for (int x = r0[0]; x <= r1[0]; ++x) {
            const std::size_t cell = g.cell_index(x, y, z);
            if (pass == 0)
              ++g.offsets[cell + 1];
            else
              g.items[fill[cell]++] = static_cast<int>(t);
          }
    }
  }
}

SurfaceDistance::~SurfaceDistance() = default;
SurfaceDistance::SurfaceDistance(SurfaceDistance&&) noexcept = default;
SurfaceDistance& SurfaceDistance::operator=(SurfaceDistance&&) noexcept = default;

double SurfaceDistance::operator()(const Vec3& p) const {
  return grid_->query(p);
}

std::vector<double> surface_distances(const Mesh& mesh, const std::vector<Vec3>& points,
                                      unsigned threads) {
  std::vector<double> out(points.size(), INFINITY);
  if (points.empty()) return out;
  const SurfaceDistance distance(mesh);
  detail::parallel_for(points.size(), threads, [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) out[i] = distance(points[i]);
  });
  return out;
}

double max_distance_to(const Mesh& target, const std::vector<Vec3>& points) {
  double worst = 0.0;
  for (double d : surface_distances(target, points)) worst = std::max(worst, d);
  return worst;
}

bool inside_or_on(const Mesh& closed, const Vec3& p, double tol) {
  return winding_number(closed, p) >= 0.5 || point_mesh_distance(closed, p) <= tol;
}

double max_distance_outside(const Mesh& container, const std::vector<Vec3>& points) {
  const std::vector<double> w = winding_numbers(container, points);
  std::vector<Vec3> outside;
  for (std::size_t i = 0; i < points.size(); ++i)
    if (!(w[i] >= 0.5)) outside.push_back(points[i]);
  return outside.empty() ? 0.0 : max_distance_to(container, outside);
}

bool near_some(const std::vector<Vec3>& x, const std::vector<Vec3>& y, double tol) {
  for (const Vec3& p : x) {
    bool found = false;
    for (const Vec3& q : y) found |= (p - q).norm() <= tol;
    if (!found) return false;
  }
  return true;
}

double max_distance_outside_components(const Mesh& mesh, const std::vector<Vec3>& points) {
  // Components by shared positions (union-find over vertices with exactly equal coordinates).
  std::vector<int> parent(mesh.vertices.size());
  for (std::size_t i = 0; i < parent.size(); ++i) parent[i] = static_cast<int>(i);
  auto find = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  std::map<std::array<double, 3>, int> first;
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    const Vec3& v = mesh.vertices[i];
    auto [it, fresh] = first.emplace(std::array<double, 3>{v.x(), v.y(), v.z()}, int(i));
    if (!fresh) parent[find(int(i))] = find(it->second);
  }
  for (const Triangle& t : mesh.triangles)
    for (int k = 1; k < 3; ++k) parent[find(t[k])] = find(t[0]);
  std::map<int, Mesh> parts;
  for (const Triangle& t : mesh.triangles) {
    Mesh& m = parts[find(t[0])];
    const int base = static_cast<int>(m.vertices.size());
    for (int k = 0; k < 3; ++k) m.vertices.push_back(mesh.vertices[t[k]]);
    m.triangles.push_back({base, base + 1, base + 2});
  }
  std::vector<char> inside(points.size(), 0);
  for (const auto& [root, part] : parts) {
    const std::vector<double> w = winding_numbers(part, points);
    for (std::size_t i = 0; i < points.size(); ++i) inside[i] |= std::abs(w[i]) >= 0.5;
  }
  std::vector<Vec3> outside;
  for (std::size_t i = 0; i < points.size(); ++i)
    if (!inside[i]) outside.push_back(points[i]);
  return outside.empty() ? 0.0 : max_distance_to(mesh, outside);
}

}  // namespace safehull::test
