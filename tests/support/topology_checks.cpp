// Topology facts, triangle-triangle intersections through a uniform grid, and an OFF reader.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <tuple>

#include "checkers.hpp"

namespace safehull::test {

namespace {

// Not safehull::DisjointSets: the checks stay independent of the code they check.
struct UnionFind {
  std::vector<int> parent;
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int find(int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  void unite(int a, int b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
};

}  // namespace

TopologyCheck check_topology(const Mesh& mesh) {
  TopologyCheck r;
  const std::size_t F = mesh.triangles.size();
  // (lo, hi, triangle, corner of lo in the triangle, +1 when the triangle runs lo -> hi)
  struct EdgeUse {
    int lo, hi, tri, dir;
    bool operator<(const EdgeUse& o) const {
      return std::tie(lo, hi, tri, dir) < std::tie(o.lo, o.hi, o.tri, o.dir);
    }
  };
  std::vector<EdgeUse> uses;
  std::vector<char> used(mesh.vertices.size(), 0);
  std::size_t faces = 0;
  for (std::size_t t = 0; t < F; ++t) {
    const Triangle& tri = mesh.triangles[t];
    if (tri[0] == tri[1] || tri[1] == tri[2] || tri[2] == tri[0]) {
      ++r.degenerate_triangles;
      continue;
    }
    ++faces;
    for (int k = 0; k < 3; ++k) {
      const int u = tri[k], v = tri[(k + 1) % 3];
      used[u] = 1;
      uses.push_back({std::min(u, v), std::max(u, v), static_cast<int>(t), u < v ? 1 : -1});
    }
  }
  std::sort(uses.begin(), uses.end());
  // Corners (t, k) of one vertex are joined across each edge at that vertex: a manifold vertex
  // ends with one group (its fan), a pinched vertex with several.
  UnionFind corners(3 * F), components(F);
  auto corner = [&](int t, int v) {
    const Triangle& tri = mesh.triangles[t];
    return 3 * t + (tri[0] == v ? 0 : tri[1] == v ? 1 : 2);
  };
  for (std::size_t i = 0; i < uses.size();) {
    std::size_t j = i;
    while (j < uses.size() && uses[j].lo == uses[i].lo && uses[j].hi == uses[i].hi) ++j;
    const std::size_t count = j - i;
    ++r.edges;
    if (count == 1) ++r.boundary_edges;
    if (count >= 3) ++r.nonmanifold_edges;
    if (count == 2 && uses[i].dir == uses[i + 1].dir) ++r.misoriented_edges;
    for (std::size_t k = i + 1; k < j; ++k) {
      components.unite(uses[i].tri, uses[k].tri);
      corners.unite(corner(uses[i].tri, uses[i].lo), corner(uses[k].tri, uses[i].lo));
      corners.unite(corner(uses[i].tri, uses[i].hi), corner(uses[k].tri, uses[i].hi));
    }
    i = j;
  }
  // Count fan groups per vertex.
  std::vector<std::vector<int>> groups(mesh.vertices.size());
  for (std::size_t t = 0; t < F; ++t) {
    const Triangle& tri = mesh.triangles[t];
    if (tri[0] == tri[1] || tri[1] == tri[2] || tri[2] == tri[0]) continue;
    for (int k = 0; k < 3; ++k) groups[tri[k]].push_back(corners.find(static_cast<int>(3 * t + k)));
  }
  for (std::vector<int>& g : groups) {
    std::sort(g.begin(), g.end());
    if (std::unique(g.begin(), g.end()) - g.begin() > 1) ++r.nonmanifold_vertices;
  }
  for (std::size_t t = 0; t < F; ++t) {
    const Triangle& tri = mesh.triangles[t];
    if (tri[0] == tri[1] || tri[1] == tri[2] || tri[2] == tri[0]) continue;
    if (components.find(static_cast<int>(t)) == static_cast<int>(t)) ++r.components;
  }
  r.vertices = static_cast<std::size_t>(std::count(used.begin(), used.end(), 1));
  r.euler_characteristic =
      static_cast<long>(r.vertices) - static_cast<long>(r.edges) + static_cast<long>(faces);
  r.closed = r.boundary_edges == 0;
  r.manifold =
      r.nonmanifold_edges == 0 && r.nonmanifold_vertices == 0 && r.degenerate_triangles == 0;
  r.oriented = r.misoriented_edges == 0;
  return r;
}

double enclosed_volume(const Mesh& mesh) {
  // Tetrahedra against the mean vertex keep the terms small far from the origin.
  Vec3 o = Vec3::Zero();
  for (const Vec3& v : mesh.vertices) o += v;
  if (!mesh.vertices.empty()) o /= static_cast<double>(mesh.vertices.size());
  double six = 0.0;
  for (const Triangle& t : mesh.triangles)
    six += (mesh.vertices[t[0]] - o).dot((mesh.vertices[t[1]] - o).cross(mesh.vertices[t[2]] - o));
  return six / 6.0;
}

// ---- Triangle-triangle intersection -------------------------------------------------------

namespace {

using Tri = std::array<Vec3, 3>;

// Keeps the part of a convex polygon where m . (x - o) >= 0 (Sutherland–Hodgman, one plane).
std::vector<Vec3> clip(const std::vector<Vec3>& poly, const Vec3& m, const Vec3& o) {
  std::vector<Vec3> out;
  for (std::size_t i = 0; i < poly.size(); ++i) {
    const Vec3& p = poly[i];
    const Vec3& q = poly[(i + 1) % poly.size()];
    const double fp = m.dot(p - o), fq = m.dot(q - o);
    if (fp >= 0) out.push_back(p);
    if ((fp >= 0) != (fq >= 0) && poly.size() > 1) out.push_back(p + (q - p) * (fp / (fp - fq)));
  }
  return out;
}

// The points spanning T1 ∩ T2 (a convex set): empty when they are disjoint. `eps` is the
// distance below which a vertex counts as on the other triangle's plane.
std::vector<Vec3> intersection(Tri t1, Tri t2, double eps) {
  Vec3 n2 = (t2[1] - t2[0]).cross(t2[2] - t2[0]);
  Vec3 n1 = (t1[1] - t1[0]).cross(t1[2] - t1[0]);
  if (n2.norm() < n1.norm()) {  // cut by the better-conditioned plane
    std::swap(t1, t2);
    std::swap(n1, n2);
  }
  if (!(n2.norm() > 0)) return {};  // both degenerate: ignored
  n2.normalize();
  double d[3];
  for (int i = 0; i < 3; ++i) d[i] = n2.dot(t1[i] - t2[0]);
  std::vector<Vec3> pts;
  const bool coplanar = std::abs(d[0]) <= eps && std::abs(d[1]) <= eps && std::abs(d[2]) <= eps;
  if (coplanar) {
    pts.assign(t1.begin(), t1.end());
  } else {
    if ((d[0] > eps && d[1] > eps && d[2] > eps) || (d[0] < -eps && d[1] < -eps && d[2] < -eps))
      return {};
    for (int i = 0; i < 3; ++i) {
      const int j = (i + 1) % 3;
      if (std::abs(d[i]) <= eps) pts.push_back(t1[i]);
      if ((d[i] > eps && d[j] < -eps) || (d[i] < -eps && d[j] > eps))
        pts.push_back(t1[i] + (t1[j] - t1[i]) * (d[i] / (d[i] - d[j])));
    }
    if (pts.size() > 2) {  // keep the two farthest apart (the segment's ends)
      std::size_t bi = 0, bj = 1;
      for (std::size_t i = 0; i < pts.size(); ++i)
        for (std::size_t j = i + 1; j < pts.size(); ++j)
          if ((pts[i] - pts[j]).squaredNorm() > (pts[bi] - pts[bj]).squaredNorm()) bi = i, bj = j;
      pts = {pts[bi], pts[bj]};
    }
  }
  // Clip to T2's prism: each edge's inward side (n2 x edge points into a counter-clockwise T2).
  for (int e = 0; e < 3 && !pts.empty(); ++e) {
    const Vec3& o = t2[e];
    const Vec3 m = n2.cross(t2[(e + 1) % 3] - o);
    if (pts.size() == 1) {
      if (m.dot(pts[0] - o) < 0) pts.clear();
    } else if (pts.size() == 2) {
      const double f0 = m.dot(pts[0] - o), f1 = m.dot(pts[1] - o);
      if (f0 < 0 && f1 < 0)
        pts.clear();
      else if (f0 < 0)
        pts[0] = pts[0] + (pts[1] - pts[0]) * (f0 / (f0 - f1));
      else if (f1 < 0)
        pts[1] = pts[1] + (pts[0] - pts[1]) * (f1 / (f1 - f0));
    } else {
      pts = clip(pts, m, o);
    }
  }
  return pts;
}

double segment_distance(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0 ? std::min(1.0, std::max(0.0, (p - a).dot(ab) / len2)) : 0.0;
  return (p - (a + t * ab)).norm();
}

bool pair_intersects(const Mesh& mesh, int i, int j) {
  const Triangle &a = mesh.triangles[i], &b = mesh.triangles[j];
  std::vector<int> shared;
  for (int u : a)
    if (std::find(b.begin(), b.end(), u) != b.end()) shared.push_back(u);
  std::sort(shared.begin(), shared.end());
  shared.erase(std::unique(shared.begin(), shared.end()), shared.end());
  if (shared.size() >= 3) return true;  // the same triangle twice
  const Tri t1 = {mesh.vertices[a[0]], mesh.vertices[a[1]], mesh.vertices[a[2]]};
  const Tri t2 = {mesh.vertices[b[0]], mesh.vertices[b[1]], mesh.vertices[b[2]]};
  Vec3 lo = t1[0], hi = t1[0];
  for (const Tri* t : {&t1, &t2})
    for (const Vec3& v : *t) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
  const double scale = (hi - lo).maxCoeff();
  const std::vector<Vec3> pts = intersection(t1, t2, 1e-10 * scale);
  if (shared.empty()) return !pts.empty();
  const double beyond = 1e-8 * scale;
  for (const Vec3& p : pts) {
    const double d = shared.size() == 1
                         ? (p - mesh.vertices[shared[0]]).norm()
                         : segment_distance(p, mesh.vertices[shared[0]], mesh.vertices[shared[1]]);
    if (d > beyond) return true;
  }
  return false;
}

}  // namespace

std::size_t count_self_intersections(const Mesh& mesh) {
  const std::size_t m = mesh.triangles.size();
  if (m < 2) return 0;
  std::vector<Vec3> lo(m), hi(m);
  Vec3 glo = Vec3::Constant(INFINITY), ghi = Vec3::Constant(-INFINITY);
  double extent = 0.0;
  for (std::size_t t = 0; t < m; ++t) {
    const Triangle& tri = mesh.triangles[t];
    lo[t] = mesh.vertices[tri[0]].cwiseMin(mesh.vertices[tri[1]]).cwiseMin(mesh.vertices[tri[2]]);
    hi[t] = mesh.vertices[tri[0]].cwiseMax(mesh.vertices[tri[1]]).cwiseMax(mesh.vertices[tri[2]]);
    glo = glo.cwiseMin(lo[t]);
    ghi = ghi.cwiseMax(hi[t]);
    extent += (hi[t] - lo[t]).maxCoeff();
  }
  // Boxes grow by the touching tolerance so that touching pairs share a cell.
  const double pad = 1e-9 * (ghi - glo).maxCoeff();
  for (std::size_t t = 0; t < m; ++t) lo[t].array() -= pad, hi[t].array() += pad;
  glo.array() -= pad;
  ghi.array() += pad;
  double h = std::max({2.0 * extent / m, (ghi - glo).maxCoeff() / 2000000.0, 1e-300});
  auto cell = [&](double x, int d) {
    return static_cast<std::int64_t>(std::floor((x - glo[d]) / h));
  };
  // Enlarge the cells until the number of (cell, triangle) entries stays moderate.
  for (;;) {
    double entries = 0;
    for (std::size_t t = 0; t < m; ++t) {
      double e = 1;
      for (int d = 0; d < 3; ++d) e *= double(cell(hi[t][d], d) - cell(lo[t][d], d) + 1);
      entries += e;
    }
    if (entries <= 16.0 * m + 1e6) break;
    h *= 1.5;
  }
  std::vector<std::pair<std::uint64_t, int>> entries;
  for (std::size_t t = 0; t < m; ++t) {
    std::int64_t r0[3], r1[3];
    for (int d = 0; d < 3; ++d) r0[d] = cell(lo[t][d], d), r1[d] = cell(hi[t][d], d);
    for (std::int64_t z = r0[2]; z <= r1[2]; ++z)
      for (std::int64_t y = r0[1]; y <= r1[1]; ++y)
        for (std::int64_t x = r0[0]; x <= r1[0]; ++x)
          entries.emplace_back(
              (std::uint64_t(x) << 42) | (std::uint64_t(y) << 21) | std::uint64_t(z),
              static_cast<int>(t));
  }
  std::sort(entries.begin(), entries.end());
  std::size_t count = 0;
  for (std::size_t i = 0; i < entries.size();) {
    std::size_t j = i;
    while (j < entries.size() && entries[j].first == entries[i].first) ++j;
    for (std::size_t p = i; p < j; ++p)
      for (std::size_t q = p + 1; q < j; ++q) {
        const int s = entries[p].second, t = entries[q].second;
        if ((lo[s].array() > hi[t].array()).any() || (lo[t].array() > hi[s].array()).any())
          continue;
        // Test each pair once: in the cell holding the low corner of the boxes' overlap.
        const Vec3 o = lo[s].cwiseMax(lo[t]);
        const std::uint64_t key = (std::uint64_t(cell(o[0], 0)) << 42) |
                                  (std::uint64_t(cell(o[1], 1)) << 21) |
                                  std::uint64_t(cell(o[2], 2));
        if (key != entries[i].first) continue;
        if (pair_intersects(mesh, s, t)) ++count;
      }
    i = j;
  }
  return count;
}

// ---- OFF ----------------------------------------------------------------------------------

Mesh read_off(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open");
  std::stringstream text;
  for (std::string line; std::getline(in, line);) {
    const std::size_t hash = line.find('#');
    text << (hash == std::string::npos ? line : line.substr(0, hash)) << '\n';
  }
  std::string header;
  text >> header;
  if (header != "OFF") throw std::runtime_error(path + ": not an OFF file");
  std::size_t nv = 0, nf = 0, ne = 0;
  if (!(text >> nv >> nf >> ne)) throw std::runtime_error(path + ": bad OFF counts");
  Mesh mesh;
  mesh.vertices.resize(nv);
  for (Vec3& v : mesh.vertices)
    if (!(text >> v.x() >> v.y() >> v.z())) throw std::runtime_error(path + ": bad vertex");
  for (std::size_t f = 0; f < nf; ++f) {
    int k = 0;
    if (!(text >> k) || k < 3) throw std::runtime_error(path + ": bad face");
    std::vector<int> ids(k);
    for (int& id : ids)
      if (!(text >> id) || id < 0 || static_cast<std::size_t>(id) >= nv)
        throw std::runtime_error(path + ": bad vertex index");
    for (int i = 1; i + 1 < k; ++i) mesh.triangles.push_back({ids[0], ids[i], ids[i + 1]});
  }
  return mesh;
}

}  // namespace safehull::test
