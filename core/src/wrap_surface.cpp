// The boundary of a well-composed union of grid cubes as a triangle mesh with few triangles.
//
// Faces: a cube side between a solid cell and an outside cell. Coplanar faces facing the same
// way are merged greedily into rectangles; the surface (as a point set) is exactly the union of
// the unit faces, so any distance bound per unit face holds for the merged mesh.
//
// No T-junctions, still a closed manifold: a rectangle's border keeps a grid point only when it
// is a corner of some rectangle (its own or another's). Take a border segment pq between two
// consecutive kept points of rectangle A. Each unit grid edge on pq carries exactly two unit
// faces (well-composed), one of A's and one of some rectangle B whose side contains that edge.
// Where the other rectangle changes from B to B' along pq, the grid point between them ends a
// side of B, so it is a corner of B and would have been kept: one rectangle B lies across all of
// pq, and its border also runs straight from p to q (p and q are corners or lie on B's side, so
// B keeps them; nothing in between is a corner). So every mesh edge has exactly two polygons,
// used in opposite directions (the unit faces are consistently oriented). A kept point is never
// inside a rectangle (four coplanar faces around a point close its cycle of faces, so no other
// rectangle reaches it), so the polygons around it are those of its unit faces, in the same
// cyclic order: one disk per vertex, as for the unit faces. Dropped points lie inside a
// rectangle or between two, and only disappear.
//
// Triangulation: a rectangle with only its four corners is two triangles; otherwise a fan from a
// corner whose two sides hold no other point (no triangle degenerates: the fanned edges lie on
// the other two sides), else a fan from the rectangle's centre. (Fanning every rectangle without
// a centre, n - 2 triangles, gives 11% fewer triangles but slivers: the bounding mesh of the 45k
// soup at 2000 vertices then has a 6.8% bound instead of 4.4%, and is no faster.)
#include <algorithm>
#include <cstdint>
#include <numeric>

#include "safehull/disjoint_sets.hpp"
#include "wrap_voxels.hpp"

namespace safehull::detail {
namespace {

struct Rect {
  int axis, up;
  int level, u0, v0, u1, v1;  // cells [u0, u1) x [v0, v1) along axes (axis+1)%3, (axis+2)%3
};

// Greedy merge of the faces of one plane: `cells` lists them in scan order (`slow`-major), `mask`
// (n_u x n_v, zero on entry and on exit) marks them; grows along the fast axis first.
using Cell2 = std::array<int, 2>;
void merge_plane(const Cell2* begin, const Cell2* end, bool u_fast, long nu,
                 std::vector<std::uint8_t>& mask, int axis, int up, long level,
                 std::vector<Rect>& out) {
  for (const Cell2* c = begin; c != end; ++c) mask[std::size_t((*c)[0] + nu * (*c)[1])] = 1;
  auto free = [&](long u, long v) { return mask[std::size_t(u + nu * v)] != 0; };
  for (const Cell2* c = begin; c != end; ++c) {
    const long u = (*c)[0], v = (*c)[1];
    if (!free(u, v)) continue;
    long du = 1, dv = 1;
    if (u_fast) {
      while (free(u + du, v)) ++du;
      for (;; ++dv) {
        long k = 0;
        while (k < du && free(u + k, v + dv)) ++k;
        if (k < du) break;
      }
    } else {
      while (free(u, v + dv)) ++dv;
      for (;; ++du) {
        long k = 0;
        while (k < dv && free(u + du, v + k)) ++k;
        if (k < dv) break;
      }
    }
    for (long y = v; y < v + dv; ++y)
      for (long x = u; x < u + du; ++x) mask[std::size_t(x + nu * y)] = 0;
    out.push_back({axis, up, int(level), int(u), int(v), int(u + du), int(v + dv)});
  }
}

int popcount(std::uint64_t x) {  // portable: the builtin is a library call without -mpopcnt
  x -= (x >> 1) & 0x5555555555555555ULL;
  x = (x & 0x3333333333333333ULL) + ((x >> 2) & 0x3333333333333333ULL);
  x = (x + (x >> 4)) & 0x0f0f0f0f0f0f0f0fULL;
  return int((x * 0x0101010101010101ULL) >> 56);
}

}  // namespace

std::vector<Mesh> voxel_surface(const VoxelGrid& g, const FaceBound& bound_face, double give_up,
                                double& bound) {
  const long n0 = g.n[0], n1 = g.n[1], n2 = g.n[2];
  const long step[3] = {1, n0, n0 * n1};
  // Faces by plane (axis, up, level), each list in memory scan order of its cells: counted in a
  // first pass over the grid, stored in a second.
  const long maxn = std::max({n0, n1, n2}) + 1;
  auto for_each_face = [&](auto&& f) {
    long i[3];
    for (i[2] = 0; i[2] + 1 < n2; ++i[2])
      for (i[1] = 0; i[1] + 1 < n1; ++i[1]) {
        std::size_t id = g.index(0, i[1], i[2]);
        for (i[0] = 0; i[0] + 1 < n0; ++i[0], ++id) {
          const bool out = g.cell[id] == VoxelGrid::kOutside;
          for (int a = 0; a < 3; ++a) {
            const std::size_t nid = id + std::size_t(step[a]);
            if (out == (g.cell[nid] == VoxelGrid::kOutside)) continue;
            const int up = out ? 0 : 1;  // up: the solid cell is below the plane
            f(out ? nid : id, a, up, std::size_t((2 * a + up) * maxn + i[a] + 1),
              Cell2{int(i[(a + 1) % 3]), int(i[(a + 2) % 3])});
          }
        }
      }
  };
  std::vector<std::size_t> start(std::size_t(6 * maxn) + 1, 0);
  bound = 0.0;
  for_each_face([&](std::size_t solid, int a, int up, std::size_t plane, const Cell2&) {
    bound = std::max(bound, bound_face(solid, a, up));
    ++start[plane + 1];
  });
  if (bound > give_up) return {};
  for (std::size_t k = 1; k < start.size(); ++k) start[k] += start[k - 1];
  std::vector<Cell2> cells(start.back());
  {
    std::vector<std::size_t> fill(start.begin(), start.end() - 1);
    for_each_face([&](std::size_t, int, int, std::size_t plane, const Cell2& cell) {
      cells[fill[plane]++] = cell;
    });
  }

  std::vector<Rect> rects;
  rects.reserve(cells.size() / 2);
  std::vector<std::uint8_t> mask;
  for (int a = 0; a < 3; ++a) {
    const long nu = g.n[(a + 1) % 3] + 1, nv = g.n[(a + 2) % 3] + 1;
    mask.assign(std::size_t(nu * nv), 0);
    // Scan order is z-major, then y, then x: u = x (axis 2) or y (axis 0) varies fastest,
    // but for axis 1 (u = z, v = x) v does.
    for (int up = 0; up < 2; ++up)
      for (long level = 0; level < maxn; ++level) {
        const std::size_t k = std::size_t((2 * a + up) * maxn + level);
        if (start[k] < start[k + 1])
          merge_plane(cells.data() + start[k], cells.data() + start[k + 1], a != 1, nu, mask, a, up,
                      level, rects);
      }
  }
  cells.clear();
  cells.shrink_to_fit();

  // Kept points: rectangle corners, one bit per grid point, numbered in grid order (the rank of
  // their bit).
  const long vn[3] = {n0 + 1, n1 + 1, n2 + 1};
  const long vstep[3] = {1, vn[0], vn[0] * vn[1]};
  const std::size_t points = std::size_t(vn[0] * vn[1] * vn[2]);
  std::vector<std::uint64_t> bits((points + 63) / 64, 0);
  auto point_index = [&](const Rect& r, long u, long v) {
    long p[3];
    p[r.axis] = r.level;
    p[(r.axis + 1) % 3] = u;
    p[(r.axis + 2) % 3] = v;
    return std::size_t(p[0] + vn[0] * (p[1] + vn[1] * p[2]));
  };
  for (const Rect& r : rects)
    for (int k = 0; k < 4; ++k) {
      const std::size_t id = point_index(r, k & 1 ? r.u1 : r.u0, k & 2 ? r.v1 : r.v0);
      bits[id >> 6] |= std::uint64_t(1) << (id & 63);
    }
  std::vector<std::uint32_t> rank(bits.size() + 1, 0);
  for (std::size_t w = 0; w < bits.size(); ++w)
    rank[w + 1] = rank[w] + std::uint32_t(popcount(bits[w]));
  std::vector<Vec3> vertices;
  vertices.reserve(rank.back() + rects.size());
  for (std::size_t w = 0; w < bits.size(); ++w) {
    for (std::uint64_t m = bits[w]; m; m &= m - 1) {
      const std::size_t id = 64 * w + std::size_t(__builtin_ctzll(m));
      const long x = long(id % std::size_t(vn[0])), yz = long(id / std::size_t(vn[0]));
      vertices.emplace_back(g.coord(0, x), g.coord(1, yz % vn[1]), g.coord(2, yz / vn[1]));
    }
  }
  auto kept = [&](std::size_t id) { return (bits[id >> 6] >> (id & 63)) & 1; };
  auto vertex_of = [&](std::size_t id) {
    const std::uint64_t below = bits[id >> 6] & ((std::uint64_t(1) << (id & 63)) - 1);
    return int(rank[id >> 6] + std::uint32_t(popcount(below)));
  };

  std::vector<Triangle> triangles;
  triangles.reserve(3 * rects.size());
  std::vector<int> ring;
  std::array<int, 4> corner_at;    // ring position of each corner
  std::array<bool, 4> side_plain;  // side k (from corner k) holds no other point
  for (const Rect& r : rects) {
    ring.clear();
    const int b = (r.axis + 1) % 3, c = (r.axis + 2) % 3;
    // Counter-clockwise in (u, v), seen from +axis: along +u, +v, -u, -v.
    const long cu[4] = {r.u0, r.u1, r.u1, r.u0}, cv[4] = {r.v0, r.v0, r.v1, r.v1};
    for (int s = 0; s < 4; ++s) {
      const std::size_t start = point_index(r, cu[s], cv[s]);
      const long length = s % 2 == 0 ? r.u1 - r.u0 : r.v1 - r.v0;
      const long stride = (s < 2 ? 1 : -1) * vstep[s % 2 == 0 ? b : c];
      corner_at[s] = int(ring.size());
      ring.push_back(vertex_of(start));
      const std::size_t before = ring.size();
      for (long k = 1; k < length; ++k) {
        const std::size_t id = std::size_t(long(start) + k * stride);
        if (kept(id)) ring.push_back(vertex_of(id));
      }
      side_plain[s] = ring.size() == before;
    }
    const int n = int(ring.size());
    auto at = [&](int k) { return ring[std::size_t(((k % n) + n) % n)]; };
    auto emit = [&](int x, int y, int z) {
      if (r.up)
        triangles.push_back({x, y, z});
      else
        triangles.push_back({x, z, y});
    };
    if (n == 4) {
      emit(at(0), at(1), at(2));
      emit(at(0), at(2), at(3));
      continue;
    }
    int fan = -1;
    for (int s = 0; s < 4 && fan < 0; ++s)
      if (side_plain[s] && side_plain[(s + 3) % 4]) fan = corner_at[s];
    if (fan >= 0) {
      for (int k = 1; k + 1 < n; ++k) emit(at(fan), at(fan + k), at(fan + k + 1));
      continue;
    }
    const int centre = int(vertices.size());
    Vec3 m;
    m[r.axis] = g.coord(r.axis, r.level);
    m[b] = 0.5 * (g.coord(b, r.u0) + g.coord(b, r.u1));
    m[c] = 0.5 * (g.coord(c, r.v0) + g.coord(c, r.v1));
    vertices.push_back(m);
    for (int k = 0; k < n; ++k) emit(centre, at(k), at(k + 1));
  }
  // Shells by connectivity; vertices numbered by first use, in triangle order.
  DisjointSets sets(vertices.size());
  for (const Triangle& t : triangles)
    for (int k = 1; k < 3; ++k) sets.unite(t[0], t[k]);
  std::vector<int> shell_of_root(vertices.size(), -1), local(vertices.size(), -1);
  std::vector<int> shell_of(triangles.size());
  std::vector<std::size_t> shell_triangles;
  for (std::size_t i = 0; i < triangles.size(); ++i) {
    const int root = sets.find(triangles[i][0]);
    if (shell_of_root[root] < 0) {
      shell_of_root[root] = int(shell_triangles.size());
      shell_triangles.push_back(0);
    }
    shell_of[i] = shell_of_root[root];
    ++shell_triangles[std::size_t(shell_of[i])];
  }
  std::vector<Mesh> shells(shell_triangles.size());
  if (shells.size() == 1) {  // the common case: renumber in place
    Mesh& m = shells[0];
    m.vertices.reserve(vertices.size());
    for (Triangle& t : triangles)
      for (int& v : t) {
        int& l = local[v];
        if (l < 0) {
          l = int(m.vertices.size());
          m.vertices.push_back(vertices[v]);
        }
        v = l;
      }
    m.triangles = std::move(triangles);
    return shells;
  }
  for (std::size_t k = 0; k < shells.size(); ++k) {
    shells[k].triangles.reserve(shell_triangles[k]);
    shells[k].vertices.reserve(shell_triangles[k] / 2 + 2);  // closed: V = T / 2 + 2 - 2 genus
  }
  for (std::size_t i = 0; i < triangles.size(); ++i) {
    const Triangle& t = triangles[i];
    Mesh& m = shells[std::size_t(shell_of[i])];
    Triangle out;
    for (int k = 0; k < 3; ++k) {
      int& l = local[t[k]];
      if (l < 0) {
        l = int(m.vertices.size());
        m.vertices.push_back(vertices[t[k]]);
      }
      out[k] = l;
    }
    m.triangles.push_back(out);
  }
  return shells;
}

}  // namespace safehull::detail
