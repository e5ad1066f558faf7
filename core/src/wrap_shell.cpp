// Thin shell around an open surface S: each vertex v (one copy per fan of triangles around it)
// gets two offset points v+ = v + d_v n_v and v- = v - d_v n_v, with n_v strictly on the front
// side of every triangle of its fan. Over each triangle T = (a, b, c) stand two half-prisms,
// T..T+ and T-..T, each cut into three tetrahedra by the order of the vertex copies (for copies
// v0 < v1 < v2: (v0 v1 v2 v2'), (v0 v1 v1' v2'), (v0 v0' v1' v2'), so a side quad (u, w, w', u')
// with u < w always gets the diagonal u-w', whichever prism it belongs to). The shell is
//   top sheet (a+ b+ c+), bottom sheet (a- c- b-), and at each boundary edge ab the side quads
//   (a b b+ a+) and (b a a- b-), split by that same rule.
//
// Why it contains S. As chains, the shell is the sum of the boundaries of all the tetrahedra:
// faces inside a prism, between the two halves of one prism (T itself), and between the prisms
// of two triangles across an interior edge (the same quad, split the same way, oriented
// oppositely) cancel. Each tetrahedron is checked to be positively oriented, with a margin above
// the rounding of the check, on the very coordinates written. Then the winding number of the
// shell at any point off the shell is the number of tetrahedra containing it, never negative,
// and at least one inside any of them; it is constant off the shell, so points on inner faces
// get the value of their neighbourhood. Every point of T lies in its two half-prisms (T is
// their common face, its boundary edges are on the shell), so S lies inside or on the shell.
// Nothing else is needed: the argument does not ask the shell to be embedded. It is checked not
// to cross itself anyway (the bounding mesh promises an embedded result, and keeps what it gets).
//
// Extra distance: a point of a top triangle (a+ b+ c+) is a convex combination of its corners,
// and the distance to T is convex, so it is at most max |v+ - v| over the corners; likewise for
// the bottom and the side triangles (whose corners lie within d of the edge ab).
//
// Offsets: d_v starts at the requested offset; a vertex whose tetrahedra fail (slivers, sharp
// folds: the second-order term of a side tetrahedron's volume can beat the first) has its
// offset halved, all copies of it together, a few times at most. A shell that crosses itself
// (sheets closer than the offset) has all offsets lowered below the gap of the closest
// crossing pair; crossings between triangles of S itself end the attempt at once (no offset
// mends them; thicken_in_pieces cuts them apart). Offsets are rounded to float32 when the
// coordinates allow, so that STL output needs no moves for them.
#include "wrap_shell.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <numeric>

#include "constrained_minimizer.hpp"
#include "safehull/disjoint_sets.hpp"
#include "triangle_grid.hpp"
#include "triangle_tests.hpp"

namespace safehull::detail {
namespace {

// Rounds of halving the offsets of vertices whose prisms fail or cross: down to 2^-13 of the
// requested offset.
constexpr int kRounds = 14;
// Crossing pairs reported at most (they tell thicken_in_pieces where to cut: with too few, a
// surface crossing itself in many places is cut over and over).
constexpr std::size_t kMaxPairs = std::size_t(1) << 20;

std::uint64_t edge_key(int a, int b) {
  return std::uint64_t(std::uint32_t(a)) << 32 | std::uint32_t(b);
}

// Signed volume test of tetrahedron (p0, p1, p2, p3) with the required sign, against a bound
// on the rounding of the determinant itself (differences of coordinates up to `magnitude`).
bool positive(const Vec3& p0, const Vec3& p1, const Vec3& p2, const Vec3& p3, double sign,
              double magnitude) {
  const Vec3 e1 = p1 - p0, e2 = p2 - p0, e3 = p3 - p0;
  const double det = sign * e1.dot(e2.cross(e3));
  const double l1 = e1.norm(), l2 = e2.norm(), l3 = e3.norm();
  const double rounding = 1e-13 * (l1 * l2 * l3 + magnitude * (l1 * l2 + l2 * l3 + l1 * l3));
  return det > rounding;
}

double to_float(double x) {
  volatile float f = static_cast<float>(x);  // volatile: see float_rounding.cpp
  return static_cast<double>(f);
}

// Two triangles with two vertices in common, their third vertices on opposite sides of the
// common edge: they meet in that edge only, also when flat with opposite normals (the side quads
// of two fans that meet at a vertex of S in an X: triangles_intersect calls that a fold).
bool edge_neighbours_apart(const TriangleRef& a, const TriangleRef& b) {
  int ia = -1, ib = -1, shared = 0;  // the unshared corners
  for (int i = 0; i < 3; ++i) {
    bool in_b = false, in_a = false;
    for (int j = 0; j < 3; ++j) {
      in_b = in_b || a.id[i] == b.id[j];
      in_a = in_a || b.id[i] == a.id[j];
    }
    shared += in_b;
    if (!in_b) ia = i;
    if (!in_a) ib = i;
  }
  if (shared != 2 || ia < 0 || ib < 0) return false;
  const Vec3& s0 = a.p[(ia + 1) % 3];
  const Vec3 e = a.p[(ia + 2) % 3] - s0;
  return e.cross(a.p[ia] - s0).dot(e.cross(b.p[ib] - s0)) < 0.0;
}

// Pairs of triangles of the mesh that cross (a triangle without a plane pairs with itself), at
// most `limit` of them. Vertices at equal positions count as one, so shells that touch at a
// vertex where several fans of S meet pass; anything else that meets, or comes within
// `tolerance`, does not.
std::vector<std::array<int, 2>> crossing_pairs(const Mesh& m, double tolerance, std::size_t limit) {
  std::vector<std::array<int, 2>> pairs;
  const std::size_t nv = m.vertices.size(), nt = m.triangles.size();
  std::vector<int> order(nv), canonical(nv);
  std::iota(order.begin(), order.end(), 0);
  auto less = [&](int a, int b) {
    const Vec3 &p = m.vertices[a], &q = m.vertices[b];
    for (int i = 0; i < 3; ++i)
      if (p[i] != q[i]) return p[i] < q[i];
    return a < b;
  };
  std::sort(order.begin(), order.end(), less);
  for (std::size_t i = 0; i < nv; ++i)
    canonical[order[i]] = i > 0 && m.vertices[order[i]] == m.vertices[order[i - 1]]
                              ? canonical[order[i - 1]]
                              : order[i];
  std::vector<TriangleRef> ref(nt);
  std::vector<Vec3> lo(nt), hi(nt);
  double total = 0.0;
  for (std::size_t t = 0; t < nt; ++t) {
    for (int k = 0; k < 3; ++k) {
      ref[t].p[k] = m.vertices[m.triangles[t][k]];
      ref[t].id[k] = canonical[m.triangles[t][k]];
    }
    set_plane(ref[t]);
    if (!ref[t].valid) pairs.push_back({int(t), int(t)});
    lo[t] = ref[t].p[0].cwiseMin(ref[t].p[1]).cwiseMin(ref[t].p[2]) - Vec3::Constant(tolerance);
    hi[t] = ref[t].p[0].cwiseMax(ref[t].p[1]).cwiseMax(ref[t].p[2]) + Vec3::Constant(tolerance);
    total += (hi[t] - lo[t]).norm();
  }
  TriangleGrid grid;
  grid.reset(std::max(2.0 * total / double(std::max<std::size_t>(nt, 1)), 1e-300), nt);
  for (std::size_t t = 0; t < nt; ++t) grid.insert(int(t), lo[t], hi[t]);
  std::vector<int> seen(nt, -1);
  for (std::size_t t = 0; t < nt && pairs.size() < limit; ++t) {
    if (!ref[t].valid) continue;
    grid.query(lo[t], hi[t], [&](int u) {
      if (u <= int(t) || seen[u] == int(t) || !ref[u].valid) return;
      seen[u] = int(t);
      if ((lo[u].array() > hi[t].array()).any() || (hi[u].array() < lo[t].array()).any()) return;
      if (!edge_neighbours_apart(ref[t], ref[u]) && triangles_intersect(ref[t], ref[u], tolerance))
        pairs.push_back({int(t), u});
    });
  }
  return pairs;
}

// Height of triangle t over its longest edge, and that edge's corner (the edge runs from it).
double height(const std::vector<Vec3>& p, const Triangle& t, int& longest) {
  double best = -1.0;
  for (int k = 0; k < 3; ++k) {
    const double l = (p[t[(k + 1) % 3]] - p[t[k]]).squaredNorm();
    if (l > best) best = l, longest = k;
  }
  const Vec3 n = (p[t[1]] - p[t[0]]).cross(p[t[2]] - p[t[0]]);
  return best > 0.0 ? n.norm() / std::sqrt(best) : 0.0;
}

bool flat(const std::vector<Vec3>& p, const Triangle& t, double& h) {
  int k = 0;
  h = height(p, t, k);
  return !(h > 1e-9 * (p[t[(k + 1) % 3]] - p[t[k]]).norm());
}

}  // namespace

Vec3 outward_direction(const std::vector<Vec3>& normals) {
  std::vector<HalfSpace> cone;
  for (const Vec3& n : normals) cone.push_back({n, 1.0});
  const MinimizerResult r = minimize_constrained(Eigen::Matrix3d::Identity(), Vec3::Zero(), cone);
  const double len = r.x.norm();
  // |x| = 1 / min n.x at the optimum; beyond 20 the offset leans more than 87 degrees.
  if (!r.feasible || !(len > 0.0) || len > 20.0) return Vec3::Zero();
  Vec3 x = r.x / len;
  for (const Vec3& n : normals)
    if (!(n.dot(x) > 0.04)) return Vec3::Zero();
  return x;
}

// Zero-area caps (a vertex c on the opposite edge ab) have no plane for the prisms. Flipping ab
// with the neighbour across it, (a b c) + (b a x) -> (a x c) + (x b c), covers the same points
// when c lies on ab exactly and moves none farther than the cap's height otherwise: allowed up
// to `slack` (make_closed passes its weld tolerance, which the promise allows anyway). Fails for
// caps on the boundary, needles (two vertices nearly equal) and flips that would pinch an edge.
bool flip_caps(const std::vector<Vec3>& p, std::vector<Triangle>& tris, double slack,
               double& moved) {
  std::vector<int> caps;
  double h = 0.0;
  for (std::size_t t = 0; t < tris.size(); ++t)
    if (flat(p, tris[t], h)) caps.push_back(int(t));
  if (caps.empty()) return true;
  std::vector<std::pair<std::uint64_t, int>> edges;  // directed edge -> triangle
  for (std::size_t t = 0; t < tris.size(); ++t)
    for (int k = 0; k < 3; ++k) edges.emplace_back(edge_key(tris[t][k], tris[t][(k + 1) % 3]), t);
  std::sort(edges.begin(), edges.end());
  auto find = [&](int a, int b) -> std::pair<std::uint64_t, int>* {
    const auto it =
        std::lower_bound(edges.begin(), edges.end(), std::make_pair(edge_key(a, b), -1));
    return it != edges.end() && it->first == edge_key(a, b) ? &*it : nullptr;
  };
  for (std::size_t round = 0; !caps.empty(); ++round) {
    if (round > tris.size()) return false;
    const int t = caps.back();
    caps.pop_back();
    int k = 0;
    h = height(p, tris[t], k);
    if (!flat(p, tris[t], h)) continue;  // an earlier flip fixed it
    const int a = tris[t][k], b = tris[t][(k + 1) % 3], c = tris[t][(k + 2) % 3];
    const auto* across = find(b, a);
    if (!(h <= slack) || !across) return false;
    const int u = across->second;
    int x = -1;
    for (int v : tris[u])
      if (v != a && v != b) x = v;
    if (x == c || find(c, x) || find(x, c)) return false;
    const Triangle t1 = {a, x, c}, t2 = {x, b, c};
    double h1 = 0.0, h2 = 0.0;
    if (flat(p, t1, h1) || flat(p, t2, h2)) return false;
    moved = std::max(moved, h);
    // Relink: (a b) becomes the diagonal (c x) of u's new triangle, (b a) its twin (x c) in
    // t's; (a x) moves to t, (b c) to u. All found before any key changes (binary search).
    auto *ab = find(a, b), *ba = find(b, a), *ax = find(a, x), *bc = find(b, c);
    *ab = {edge_key(c, x), u};
    *ba = {edge_key(x, c), t};
    ax->second = t;
    bc->second = u;
    tris[t] = t1;
    tris[u] = t2;
    std::sort(edges.begin(), edges.end());
  }
  return true;
}

ShellWrap thicken_surface(const std::vector<Vec3>& positions, std::vector<Triangle> triangles,
                          double offset, double slack) {
  ShellWrap out;
  const int nt = int(triangles.size());
  double moved = 0.0;
  if (nt == 0 || !(offset > 0.0) || !flip_caps(positions, triangles, slack, moved)) return out;
  // Directed edges; the reverse of each, when present, is its neighbour across the edge.
  std::vector<std::pair<std::uint64_t, int>> directed;  // (a, b) -> corner of a
  directed.reserve(3 * std::size_t(nt));
  for (int t = 0; t < nt; ++t)
    for (int k = 0; k < 3; ++k)
      directed.emplace_back(edge_key(triangles[t][k], triangles[t][(k + 1) % 3]), 3 * t + k);
  std::sort(directed.begin(), directed.end());
  for (std::size_t i = 1; i < directed.size(); ++i)
    if (directed[i].first == directed[i - 1].first) return out;  // not oriented, or not manifold
  auto corner_of = [&](int a, int b) {
    const auto it =
        std::lower_bound(directed.begin(), directed.end(), std::make_pair(edge_key(a, b), -1));
    return it != directed.end() && it->first == edge_key(a, b) ? it->second : -1;
  };
  auto vertex_at = [&](int c) { return triangles[c / 3][c % 3]; };
  auto next = [](int c) { return c % 3 == 2 ? c - 2 : c + 1; };

  // One copy of each vertex per fan: corners at the same vertex joined across interior edges.
  DisjointSets sets(3 * std::size_t(nt));
  std::vector<int> boundary;  // corners starting a boundary edge
  for (int c = 0; c < 3 * nt; ++c) {
    const int a = vertex_at(c), b = vertex_at(next(c));
    const int r = corner_of(b, a);
    if (r < 0) {
      boundary.push_back(c);
      continue;
    }
    sets.unite(next(r), c);  // both at a
  }
  std::vector<int> copy_of_corner(3 * std::size_t(nt)), copy_of_root(3 * std::size_t(nt), -1);
  std::vector<int> source;  // vertex of each copy
  for (int c = 0; c < 3 * nt; ++c) {
    const int root = sets.find(c);
    if (copy_of_root[root] < 0) {
      copy_of_root[root] = int(source.size());
      source.push_back(vertex_at(c));
    }
    copy_of_corner[c] = copy_of_root[root];
  }
  const int nc = int(source.size());

  // Unit normals; offset directions outward of the whole fan. Copies of one vertex share the
  // direction of all its triangles when there is one, so their shells meet in one segment.
  std::vector<Vec3> normal(nt);
  for (int t = 0; t < nt; ++t) {
    const Vec3 &a = positions[triangles[t][0]], &b = positions[triangles[t][1]],
               &c = positions[triangles[t][2]];
    const Vec3 n = (b - a).cross(c - a);
    const double len = n.norm();
    if (!(len > 1e-10 * (b - a).norm() * (c - a).norm())) return out;  // no plane
    normal[t] = n / len;
  }
  std::vector<std::vector<Vec3>> fan(nc), around(positions.size());
  std::vector<int> copies(positions.size(), 0);
  for (int c = 0; c < 3 * nt; ++c) {
    fan[copy_of_corner[c]].push_back(normal[c / 3]);
    around[vertex_at(c)].push_back(normal[c / 3]);
  }
  for (int i = 0; i < nc; ++i) ++copies[source[i]];
  std::vector<Vec3> direction(nc);
  for (int i = 0; i < nc; ++i) {
    const int v = source[i];
    if (copies[v] > 1) direction[i] = outward_direction(around[v]);
    if (copies[v] == 1 || direction[i] == Vec3::Zero()) direction[i] = outward_direction(fan[i]);
    if (direction[i] == Vec3::Zero()) out.stuck.push_back(v);
  }
  if (!out.stuck.empty()) {
    std::sort(out.stuck.begin(), out.stuck.end());
    out.stuck.erase(std::unique(out.stuck.begin(), out.stuck.end()), out.stuck.end());
    return out;
  }
  fan.clear();
  around.clear();
  // Copies of one vertex keep one offset, so that their segments stay equal where they meet.
  std::vector<int> first_copy(nc);
  {
    std::vector<int> order(nc);
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(),
              [&](int x, int y) { return source[x] != source[y] ? source[x] < source[y] : x < y; });
    for (int k = 0; k < nc; ++k)
      first_copy[order[k]] =
          k > 0 && source[order[k]] == source[order[k - 1]] ? first_copy[order[k - 1]] : order[k];
  }

  double magnitude = 0.0;
  for (int i = 0; i < nc; ++i)
    magnitude = std::max(magnitude, positions[source[i]].cwiseAbs().maxCoeff());
  magnitude += offset;
  // Float offsets only where float rounding is far below the offset.
  const bool float_points = std::ldexp(magnitude, -23) < 1e-3 * offset;

  double extent = INFINITY;
  {
    Vec3 lo = Vec3::Constant(INFINITY), hi = Vec3::Constant(-INFINITY);
    for (int i = 0; i < nc; ++i) {
      lo = lo.cwiseMin(positions[source[i]]);
      hi = hi.cwiseMax(positions[source[i]]);
    }
    extent = (hi - lo).norm();
  }
  const double tolerance = 1e-9 * extent;

  // Surface triangles that cross one another cannot be mended by smaller offsets.
  auto surface_crossing = [&](int s, int t) {
    TriangleRef r[2];
    for (int j = 0; j < 2; ++j) {
      for (int k = 0; k < 3; ++k) {
        const int v = triangles[j == 0 ? s : t][k];
        r[j].p[k] = positions[v];
        r[j].id[k] = v;
      }
      set_plane(r[j]);
    }
    return triangles_intersect(r[0], r[1], tolerance);
  };

  std::vector<double> d(nc, offset);
  std::vector<Vec3> up(nc), down(nc);
  std::vector<char> bad(nc);
  std::vector<int> owner;  // surface triangle of each shell triangle
  Mesh& m = out.mesh;
  for (int round = 0; round < kRounds; ++round) {
    for (int i = 0; i < nc; ++i) {
      const Vec3& p = positions[source[i]];
      up[i] = p + d[i] * direction[i];
      down[i] = p - d[i] * direction[i];
      if (float_points)
        for (int k = 0; k < 3; ++k) {
          up[i][k] = to_float(up[i][k]);
          down[i][k] = to_float(down[i][k]);
        }
    }
    std::fill(bad.begin(), bad.end(), 0);
    bool ok = true;
    for (int t = 0; t < nt; ++t) {
      int o[3] = {0, 1, 2};
      const int* cc = &copy_of_corner[3 * std::size_t(t)];
      std::sort(o, o + 3, [&](int x, int y) { return cc[x] < cc[y]; });
      // Sorted copies are an even permutation of the triangle's order when they start a
      // rotation of (0, 1, 2).
      const double parity = (o[1] == (o[0] + 1) % 3) ? 1.0 : -1.0;
      const Vec3 b0 = positions[source[cc[o[0]]]], b1 = positions[source[cc[o[1]]]],
                 b2 = positions[source[cc[o[2]]]];
      for (int side = 0; side < 2; ++side) {
        const std::vector<Vec3>& off = side == 0 ? up : down;
        const Vec3 &u0 = off[cc[o[0]]], &u1 = off[cc[o[1]]], &u2 = off[cc[o[2]]];
        const double s = parity * (side == 0 ? 1.0 : -1.0);
        if (positive(b0, b1, b2, u2, s, magnitude) && positive(b0, b1, u1, u2, -s, magnitude) &&
            positive(b0, u0, u1, u2, s, magnitude))
          continue;
        ok = false;
        for (int k = 0; k < 3; ++k) bad[cc[k]] = 1;
      }
    }
    if (ok) {
      // The shell: copies' up points, down points, then the boundary copies themselves.
      m = Mesh{};
      owner.clear();
      m.vertices = up;
      m.vertices.insert(m.vertices.end(), down.begin(), down.end());
      std::vector<int> rim(nc, -1);
      for (int c : boundary)
        for (int cc : {c, next(c)}) {
          const int i = copy_of_corner[cc];
          if (rim[i] < 0) {
            rim[i] = int(m.vertices.size());
            m.vertices.push_back(positions[source[i]]);
          }
        }
      for (int t = 0; t < nt; ++t) {
        const int* cc = &copy_of_corner[3 * std::size_t(t)];
        m.triangles.push_back({cc[0], cc[1], cc[2]});
        m.triangles.push_back({nc + cc[0], nc + cc[2], nc + cc[1]});
        owner.insert(owner.end(), 2, t);
      }
      out.first_side = m.triangles.size();
      for (int c : boundary) {  // the triangle runs a -> b
        const int a = copy_of_corner[c], b = copy_of_corner[next(c)];
        const int A = rim[a], B = rim[b];
        if (a < b) {
          m.triangles.push_back({A, B, b});
          m.triangles.push_back({A, b, a});
          m.triangles.push_back({B, A, nc + b});
          m.triangles.push_back({A, nc + a, nc + b});
        } else {
          m.triangles.push_back({A, B, a});
          m.triangles.push_back({B, b, a});
          m.triangles.push_back({B, A, nc + a});
          m.triangles.push_back({B, nc + a, nc + b});
        }
        owner.insert(owner.end(), 4, c / 3);
      }
      const std::vector<std::array<int, 2>> pairs = crossing_pairs(m, tolerance, kMaxPairs);
      if (pairs.empty()) {
        double extra = 0.0;
        for (int i = 0; i < nc; ++i) {
          const Vec3& p = positions[source[i]];
          extra = std::max({extra, (up[i] - p).norm(), (down[i] - p).norm()});
        }
        out.extra_distance = (extra + moved) * (1.0 + 1e-12);
        return out;
      }
      m = Mesh{};
      bool hard = false;
      double lowest = INFINITY;
      out.crossing.clear();
      for (const auto& pr : pairs) {
        const int s = std::min(owner[pr[0]], owner[pr[1]]);
        const int t = std::max(owner[pr[0]], owner[pr[1]]);
        out.crossing.push_back({s, t});
        // Sheets closer than the offsets: a vertex's offset must stay below about half its
        // height over the other triangle's plane (a lower bound of its distance).
        for (int j = 0; j < 2; ++j) {
          const int here = j == 0 ? s : t, there = j == 0 ? t : s;
          const Vec3& a = positions[triangles[there][0]];
          for (int k = 0; k < 3; ++k) {
            const int i = copy_of_corner[3 * std::size_t(here) + k];
            const double gap = std::abs(normal[there].dot(positions[source[i]] - a));
            lowest = std::min(lowest, std::max(0.4 * gap, d[i] / 16));
          }
        }
        hard = hard || (s != t && surface_crossing(s, t));
      }
      std::sort(out.crossing.begin(), out.crossing.end());
      out.crossing.erase(std::unique(out.crossing.begin(), out.crossing.end()), out.crossing.end());
      if (hard) break;
      // Every offset comes down, not only those near the crossing: the bound counts the
      // largest offset in full, and a uniformly thinner shell simplifies as well (kuka's base
      // at --vertices 1000: 1.26% of the diagonal with local offsets, 0.80% uniform).
      for (double& x : d) x = std::min(x, lowest);
      continue;
    }
    for (int i = 0; i < nc; ++i)
      if (bad[i]) bad[first_copy[i]] = 1;
    for (int i = 0; i < nc; ++i)
      if (bad[first_copy[i]]) d[i] *= 0.5;
  }
  m = Mesh{};
  return out;
}

}  // namespace safehull::detail
