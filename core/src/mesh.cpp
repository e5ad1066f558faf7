#include "safehull/mesh.hpp"

#include "safehull/disjoint_sets.hpp"
#include "safehull/error.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <numeric>
#include <unordered_map>

namespace safehull {

Box bounding_box(const Mesh& mesh) {
  Box box;
  bool any = false;
  auto add = [&](const Vec3& p) {
    if (!any) {
      box.min = box.max = p;
      any = true;
    } else {
      box.min = box.min.cwiseMin(p);
      box.max = box.max.cwiseMax(p);
    }
  };
  if (mesh.triangles.empty()) {
    for (const Vec3& p : mesh.vertices) add(p);
  } else {
    for (const Triangle& t : mesh.triangles)
      for (int i : t) add(mesh.vertices[i]);
  }
  return box;
}

double diagonal(const Mesh& mesh) {
  return bounding_box(mesh).diagonal();
}

void check_coordinates(const Mesh& mesh, const std::string& file) {
  for (const Vec3& p : mesh.vertices) {
    if (!std::isfinite(p.x()) || !std::isfinite(p.y()) || !std::isfinite(p.z()))
      throw Error(file, "vertex with a non-finite coordinate (NaN or infinity)");
    const double largest = p.cwiseAbs().maxCoeff();
    if (largest > kMaxCoordinate) {
      char text[32];
      std::snprintf(text, sizeof text, "%.3g", largest);
      throw Error(file, std::string("vertex coordinate ") + text +
                            " is beyond 1e18 in magnitude (a wrong scale or unit?)");
    }
  }
}

double signed_volume(const Mesh& mesh) {
  // Sum of tetrahedra against the first vertex keeps the terms small for meshes far from the
  // origin.
  if (mesh.triangles.empty()) return 0.0;
  const Vec3 o = mesh.vertices[mesh.triangles[0][0]];
  double six_v = 0.0;
  for (const Triangle& t : mesh.triangles) {
    const Vec3 a = mesh.vertices[t[0]] - o, b = mesh.vertices[t[1]] - o,
               c = mesh.vertices[t[2]] - o;
    six_v += a.dot(b.cross(c));
  }
  return six_v / 6.0;
}

// ---------------------------------------------------------------------------------------------
// Welding

namespace {

struct CellKey {
  std::int64_t x, y, z;
  bool operator==(const CellKey& o) const { return x == o.x && y == o.y && z == o.z; }
};

struct CellHash {
  std::size_t operator()(const CellKey& k) const {
    std::uint64_t h = static_cast<std::uint64_t>(k.x) * 0x9E3779B97F4A7C15ull;
    h ^= static_cast<std::uint64_t>(k.y) * 0xC2B2AE3D27D4EB4Full + (h << 6) + (h >> 2);
    h ^= static_cast<std::uint64_t>(k.z) * 0x165667B19E3779F9ull + (h << 6) + (h >> 2);
    return static_cast<std::size_t>(h);
  }
};

// Clamped so that far-away coordinates or tiny tolerances cannot overflow: clamping only merges
// cells, and every candidate is still checked by its true distance.
std::int64_t cell_coordinate(double value, double cell) {
  const double c = std::floor(value / cell);
  const double limit = 4.0e18;
  if (!(c > -limit)) return -static_cast<std::int64_t>(limit);
  if (!(c < limit)) return static_cast<std::int64_t>(limit);
  return static_cast<std::int64_t>(c);
}

// Bit pattern of a coordinate with -0 turned into +0, so that exact welding treats them as equal.
std::uint64_t exact_bits(double v) {
  if (v == 0.0) v = 0.0;
  std::uint64_t bits;
  std::memcpy(&bits, &v, sizeof bits);
  return bits;
}

bool finite(const Vec3& p) {
  return std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z());
}

// representative[i] = index of the surviving vertex i merges into (itself when it survives).
std::vector<int> exact_representatives(const std::vector<Vec3>& vertices) {
  std::vector<int> rep(vertices.size());
  std::unordered_map<CellKey, int, CellHash> first;
  first.reserve(vertices.size());
  for (std::size_t i = 0; i < vertices.size(); ++i) {
    const Vec3& p = vertices[i];
    rep[i] = static_cast<int>(i);
    if (!finite(p)) continue;  // NaN never equals anything
    CellKey key{static_cast<std::int64_t>(exact_bits(p.x())),
                static_cast<std::int64_t>(exact_bits(p.y())),
                static_cast<std::int64_t>(exact_bits(p.z()))};
    auto inserted = first.emplace(key, static_cast<int>(i));
    rep[i] = inserted.first->second;
  }
  return rep;
}

// Greedy in index order rather than union-find: a vertex joins the smallest-index survivor
// within `tolerance`, and only survivors are ever joined. Chains therefore cannot drift: every
// vertex moves by at most `tolerance`, whatever the density of the mesh (union-find would let
// a chain of near neighbours collapse an arbitrarily long run of vertices into one point).
//
// Survivors sit in a hash grid of cells 2 * tolerance wide, so the ball of radius `tolerance`
// around a point meets at most two cells per axis (the point's own and the one on its nearer
// side): 8 lookups instead of 27. Each cell is a singly linked list of survivors (no per-cell
// allocation); candidates are checked by their true distance.
std::vector<int> tolerant_representatives(const std::vector<Vec3>& vertices, double tolerance) {
  const std::size_t n = vertices.size();
  std::vector<int> rep(n), next(n, -1);
  std::unordered_map<CellKey, int, CellHash> head;
  head.reserve(n);
  const double cell = 2.0 * tolerance, tol2 = tolerance * tolerance;
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3& p = vertices[i];
    rep[i] = static_cast<int>(i);
    if (!finite(p)) continue;
    std::int64_t own[3], side[3];
    for (int k = 0; k < 3; ++k) {
      own[k] = cell_coordinate(p[k], cell);
      const double frac = p[k] / cell - std::floor(p[k] / cell);
      side[k] = frac < 0.5 ? -1 : 1;
    }
    int best = -1;
    for (int m = 0; m < 8; ++m) {
      const CellKey key{own[0] + ((m & 1) ? side[0] : 0), own[1] + ((m & 2) ? side[1] : 0),
                        own[2] + ((m & 4) ? side[2] : 0)};
      auto it = head.find(key);
      if (it == head.end()) continue;
      for (int s = it->second; s >= 0; s = next[s])
        if ((best < 0 || s < best) && (vertices[s] - p).squaredNorm() <= tol2) best = s;
    }
    if (best >= 0) {
      rep[i] = best;
    } else {
      auto inserted = head.emplace(CellKey{own[0], own[1], own[2]}, static_cast<int>(i));
      if (!inserted.second) {
        next[i] = inserted.first->second;
        inserted.first->second = static_cast<int>(i);
      }
    }
  }
  return rep;
}

}  // namespace

std::size_t weld_vertices(Mesh& mesh, double tolerance) {
  const std::size_t n = mesh.vertices.size();
  std::vector<int> rep;
  if (tolerance < 0.0 || !std::isfinite(tolerance)) {
    rep.resize(n);
    std::iota(rep.begin(), rep.end(), 0);
  } else if (tolerance == 0.0) {
    rep = exact_representatives(mesh.vertices);
  } else {
    rep = tolerant_representatives(mesh.vertices, tolerance);
  }
  std::size_t merged = 0;
  for (std::size_t i = 0; i < n; ++i) merged += rep[i] != static_cast<int>(i);

  // Remap, drop triangles with a repeated index, then compact the vertices that are still used,
  // keeping their original order (so the output does not depend on triangle order).
  std::vector<Triangle> triangles;
  triangles.reserve(mesh.triangles.size());
  std::vector<char> used(n, 0);
  for (const Triangle& t : mesh.triangles) {
    const Triangle r{rep[t[0]], rep[t[1]], rep[t[2]]};
    if (r[0] == r[1] || r[1] == r[2] || r[0] == r[2]) continue;
    for (int v : r) used[v] = 1;
    triangles.push_back(r);
  }
  std::vector<int> new_index(n, -1);
  std::vector<Vec3> vertices;
  vertices.reserve(n - merged);
  for (std::size_t i = 0; i < n; ++i) {
    if (!used[i]) continue;
    new_index[i] = static_cast<int>(vertices.size());
    vertices.push_back(mesh.vertices[i]);
  }
  for (Triangle& t : triangles)
    for (int& v : t) v = new_index[v];
  mesh.vertices = std::move(vertices);
  mesh.triangles = std::move(triangles);
  return merged;
}

// ---------------------------------------------------------------------------------------------
// Topology

namespace {

struct HalfEdge {
  int lo, hi;     // undirected key
  int triangle;   // index into triangles
  int corner_lo;  // corner (3 * triangle + k) of the triangle at vertex lo
  int corner_hi;
  bool forward;  // triangle walks lo -> hi
  bool operator<(const HalfEdge& o) const {
    if (lo != o.lo) return lo < o.lo;
    if (hi != o.hi) return hi < o.hi;
    return triangle < o.triangle;
  }
};

bool degenerate(const Triangle& t) {
  return t[0] == t[1] || t[1] == t[2] || t[0] == t[2];
}

}  // namespace

Topology analyse_topology(const Mesh& mesh) {
  Topology topo;
  const std::size_t nt = mesh.triangles.size();
  std::vector<HalfEdge> edges;
  edges.reserve(3 * nt);
  for (std::size_t t = 0; t < nt; ++t) {
    const Triangle& tri = mesh.triangles[t];
    if (degenerate(tri)) {
      ++topo.degenerate_triangles;
      continue;
    }
    for (int k = 0; k < 3; ++k) {
      const int a = tri[k], b = tri[(k + 1) % 3];
      const int ca = static_cast<int>(3 * t + k), cb = static_cast<int>(3 * t + (k + 1) % 3);
      if (a < b)
        edges.push_back({a, b, static_cast<int>(t), ca, cb, true});
      else
        edges.push_back({b, a, static_cast<int>(t), cb, ca, false});
    }
  }
  std::sort(edges.begin(), edges.end());

  // Triangles sharing an edge form components; triangle corners sharing an edge form the fans
  // around each vertex. A vertex whose corners fall into more than one fan touches the rest of
  // the mesh through a single point (bow-tie): it is non-manifold even if all its edges are fine.
  DisjointSets components(nt), corners(3 * nt);
  for (std::size_t i = 0; i < edges.size();) {
    std::size_t j = i;
    std::size_t forward = 0;
    while (j < edges.size() && edges[j].lo == edges[i].lo && edges[j].hi == edges[i].hi) {
      forward += edges[j].forward;
      if (j > i) {
        components.unite(edges[i].triangle, edges[j].triangle);
        corners.unite(edges[i].corner_lo, edges[j].corner_lo);
        corners.unite(edges[i].corner_hi, edges[j].corner_hi);
      }
      ++j;
    }
    const std::size_t count = j - i;
    if (count == 1)
      ++topo.boundary_edges;
    else if (count >= 3)
      ++topo.nonmanifold_edges;
    else if (forward != 1)
      ++topo.misoriented_edges;
    i = j;
  }

  for (std::size_t t = 0; t < nt; ++t)
    if (!degenerate(mesh.triangles[t]) &&
        components.find(static_cast<int>(t)) == static_cast<int>(t))
      ++topo.components;

  // Count distinct fan roots per vertex: sort (vertex, root) pairs.
  std::vector<std::pair<int, int>> fans;
  fans.reserve(3 * nt);
  for (std::size_t t = 0; t < nt; ++t) {
    if (degenerate(mesh.triangles[t])) continue;
    for (int k = 0; k < 3; ++k)
      fans.emplace_back(mesh.triangles[t][k], corners.find(static_cast<int>(3 * t + k)));
  }
  std::sort(fans.begin(), fans.end());
  fans.erase(std::unique(fans.begin(), fans.end()), fans.end());
  for (std::size_t i = 1; i < fans.size(); ++i)
    if (fans[i].first == fans[i - 1].first && (i < 2 || fans[i - 2].first != fans[i].first))
      ++topo.nonmanifold_vertices;
  return topo;
}

void append_mesh(Mesh& to, const Mesh& from) {
  const int offset = static_cast<int>(to.vertices.size());
  to.vertices.insert(to.vertices.end(), from.vertices.begin(), from.vertices.end());
  to.triangles.reserve(to.triangles.size() + from.triangles.size());
  for (const Triangle& t : from.triangles)
    to.triangles.push_back({t[0] + offset, t[1] + offset, t[2] + offset});
}

}  // namespace safehull
