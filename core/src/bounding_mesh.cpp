// The bounding mesh (Gaschler et al., TUM-I1522): one-sided simplification by constrained edge
// contraction.
//
// Why the result contains the input. Contracting edge (k, r) to x replaces the fan of triangles
// around k and r by the cone from x over the fan's boundary ring. As chains, new fan - old fan is
// the boundary of the sum of the tetrahedra (x, T) over the old fan triangles T, so the generalised
// winding number of every point changes by the number of those tetrahedra containing it, counted
// with their orientation. When x lies strictly on the outer side of the plane of every old T
// (Eq. 1), every tetrahedron is positively oriented and no winding number decreases: what was
// inside stays inside. The inner mode flips every inequality. The check is made in floating point
// with a margin well above its rounding error, so it holds for the exact numbers written.
//
// Mesh representation: a corner table (vertex and opposite corner per triangle corner), enough for
// a closed manifold and light on memory; edges carry an id shared by their two corners so that
// edge quadrics survive relinking.
#include "safehull/bounding_mesh.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <utility>

#include "constrained_minimizer.hpp"
#include "edge_heap.hpp"
#include "quadric.hpp"
#include "safehull/distance.hpp"
#include "safehull/error.hpp"
#include "triangle_grid.hpp"
#include "triangle_tests.hpp"

namespace safehull {
namespace {

using detail::EdgeHeap;
using detail::HalfSpace;
using detail::PackedQuadric;
using detail::Quadric;

// Every third bit: one coordinate's share of a 63-bit Morton code.
inline std::uint64_t spread_bits(std::uint64_t x) {
  x &= 0x1fffff;
  x = (x | x << 32) & 0x1f00000000ffffULL;
  x = (x | x << 16) & 0x1f0000ff0000ffULL;
  x = (x | x << 8) & 0x100f00f00f00f00fULL;
  x = (x | x << 4) & 0x10c30c30c30c30c3ULL;
  x = (x | x << 2) & 0x1249249249249249ULL;
  return x;
}

// Corners are never negative here; the unsigned remainder is a few instructions shorter, and
// these run in every fan walk.
inline int next_corner(int c) {
  return unsigned(c) % 3u == 2u ? c - 2 : c + 1;
}
inline int prev_corner(int c) {
  return unsigned(c) % 3u == 0u ? c + 2 : c - 1;
}

struct Candidate {
  bool feasible = false;
  Vec3 x;                        // absolute position
  double cost;                   // the minimised objective (quadric plus midpoint pull) at x
  int active[3] = {-1, -1, -1};  // triangles whose planes hold x
};

// Per-edge flags of the last exact evaluation.
enum : std::uint8_t {
  kHasPoint = 1,  // edge_point_ and edge_active_ hold the last feasible optimum
  kExact = 2,     // ... and that optimum is still exact (the edge is in the heap with its cost)
  kRefined = 4,   // the heap holds the edge's subset bound (see subset_bound)
};

class Simplifier {
 public:
  Simplifier(const Mesh& input, const BoundingMeshOptions& options)
      : input_(input), options_(options) {}

  BoundingMeshResult run();

 private:
  void build();
  Vec3 unit_normal_of_input(int t) const;
  Quadric triangle_quadric(int t) const;  // the plane of input triangle t (centred coordinates)
  Candidate evaluate(int edge);
  void walk_two_fans(int su, int sw, std::vector<int>& fu, std::vector<int>& fw);
  void objective(int edge, Eigen::Matrix3d& G, Vec3& g, Quadric& q, double& mu, Vec3& mid) const;
  float unconstrained_bound(int edge) const;
  float subset_bound(int edge);
  void solve(int edge);
  void dirty(int edge, std::uint32_t changed_stamp);
  bool satisfies_changed(int edge) const;  // against the planes of changed_triangles_
  bool link_condition(int k, int r, int a, int b);
  bool geometry_valid(int k, int r, int t0, int t1, const Vec3& x);
  void contract(int edge, const Vec3& x);
  void update_grid_for_fan(int k, bool insert);
  void rebuild_grid();
  void tri_box(int t, Vec3& lo, Vec3& hi) const;
  HalfSpace plane(int t) const;
  Mesh extract() const;
  int vertex(int c) const { return corner_vertex_[c]; }
  // Packed quadrics are anchored at their vertex, or their edge's midpoint (see PackedQuadric),
  // and re-anchored whenever a contraction moves that point.
  Vec3 vertex_anchor(int v) const { return position_[v] - origin_; }
  Vec3 edge_anchor(int e) const {
    const int c = edge_corner_[e];
    return 0.5 * (position_[vertex(next_corner(c))] + position_[vertex(prev_corner(c))]) - origin_;
  }
  Quadric vertex_quadric(int v) const {
    return vertex_quadric_[v].unpack(vertex_anchor(v), diagonal_);
  }
  Quadric edge_quadric(int e) const { return edge_quadric_[e].unpack(edge_anchor(e), diagonal_); }
  Quadric* find_fan_quadric(int e) {
    for (auto& [id, q] : fan_quadrics_)
      if (id == e) return &q;
    return nullptr;
  }
  // The cost quadric of contracting an edge: Q(u) + Q(w) - Q(u, w).
  Quadric contraction_quadric(int e, int u, int w) const {
    return vertex_quadric(u) + vertex_quadric(w) - edge_quadric(e);
  }

  template <class F>
  void for_corners_around(int v, F&& f) const {
    const int start = vertex_corner_[v];
    int c = start;
    do {
      f(c);
      c = next_corner(opposite_[next_corner(c)]);
    } while (c != start);
  }

  const Mesh& input_;
  const BoundingMeshOptions& options_;
  double sign_ = 1.0;  // +1 outer, -1 inner
  Vec3 origin_;        // quadrics and the grid live in coordinates relative to the bbox centre
  double diagonal_ = 1.0;
  double margin_ = 0.0;     // required clearance of x above every plane
  double tolerance_ = 0.0;  // lengths below this count as zero in the intersection test

  std::vector<Vec3> position_;
  std::vector<int> input_triangle_;  // input index of each triangle (internal order, see build)
  std::vector<int> corner_vertex_, opposite_, corner_edge_;
  std::vector<int> vertex_corner_;
  // In float (see PackedQuadric): the edge quadrics alone took a third of the working set.
  std::vector<PackedQuadric> vertex_quadric_, edge_quadric_;
  std::vector<int> edge_corner_;
  // The last evaluation of each edge: its contraction point and the triangles active there, so
  // that an edge whose constraints changed only in inactive planes keeps its (still optimal) point.
  std::vector<Vec3> edge_point_;
  std::vector<std::array<int, 3>> edge_active_;
  std::vector<std::uint8_t> edge_flags_;
  // Unconstrained minimum of the edge's current objective, rounded down to a float: still a lower
  // bound, in half the memory.
  std::vector<float> edge_floor_;
  std::vector<std::uint8_t> triangle_alive_;
  std::vector<std::uint32_t> mark_;  // per vertex, for the link condition
  std::uint32_t mark_stamp_ = 0;
  std::vector<std::uint32_t> triangle_mark_;
  std::uint32_t triangle_stamp_ = 0;
  EdgeHeap heap_;
  std::size_t live_vertices_ = 0, live_triangles_ = 0, live_edges_ = 0;
  std::size_t grid_built_at_ = 0;
  detail::TriangleGrid grid_;
  std::vector<HalfSpace> constraints_, subset_;  // scratch
  std::vector<int> constraint_triangles_;
  std::vector<int> scratch_edges_, scratch_triangles_;
  std::vector<int> fan_u_, fan_w_, scratch_back_u_, scratch_back_w_;
  struct CandidateBox {
    Vec3 lo, hi;
    bool ready;  // the plane of ref computed (on its first box overlap)
    detail::TriangleRef ref;
  };
  std::vector<CandidateBox> scratch_boxes_;
  std::vector<int> changed_triangles_;                 // k's fan after a contraction
  std::vector<HalfSpace> changed_planes_;              // and their planes
  std::vector<std::pair<int, Quadric>> fan_quadrics_;  // unpacked around a contraction
  std::vector<detail::TriangleRef> scratch_refs_;
  BoundingMeshResult result_;
};

Vec3 Simplifier::unit_normal_of_input(int t) const {
  const Triangle& tr = input_.triangles[input_triangle_[t]];
  const Vec3& a = input_.vertices[tr[0]];
  Vec3 n = (input_.vertices[tr[1]] - a).cross(input_.vertices[tr[2]] - a);
  const double len = n.norm();
  return len > 0 ? Vec3(n / len) : Vec3::Zero();
}

Quadric Simplifier::triangle_quadric(int t) const {
  const Vec3 n = unit_normal_of_input(t);
  return Quadric::plane(n,
                        n.dot(input_.vertices[input_.triangles[input_triangle_[t]][0]] - origin_));
}

void Simplifier::build() {
  const std::size_t nv = input_.vertices.size(), nt = input_.triangles.size();
  if (nt == 0) throw Error("", "bounding mesh: the mesh has no triangles");
  for (const Vec3& p : input_.vertices)
    if (!p.allFinite()) throw Error("", "bounding mesh: the mesh has non-finite coordinates");
  const Box box = bounding_box(input_);
  origin_ = 0.5 * (box.min + box.max);
  diagonal_ = std::max(box.diagonal(), 1e-300);
  // The clearance must dominate the rounding error of a plane test, about 1e-16 of the largest
  // coordinate, for every coordinate magnitude, and the minimiser's accuracy (it accepts points
  // within 1e-9 of the diagonal; the check in geometry_valid asks for half the clearance). It
  // stays small otherwise: every contraction on a flat region lifts the surface by it, and chains
  // of contractions add up.
  const double magnitude = std::max(box.max.cwiseAbs().maxCoeff(), box.min.cwiseAbs().maxCoeff());
  margin_ = 4e-9 * diagonal_ + 1e-13 * magnitude;
  // Float32 placement: the clearance must also absorb rounding a coordinate (half an ulp each).
  if (options_.float_vertices)
    margin_ = std::max(margin_, 4.0 * std::ldexp(std::max(magnitude, 1e-30), -23));
  tolerance_ = 1e-9 * diagonal_;

  for (const Triangle& tr : input_.triangles)
    for (int v : tr)
      if (v < 0 || std::size_t(v) >= nv)
        throw Error("", "bounding mesh: triangle index out of range");

  // Work in a spatial order: vertices by Morton code (ties by index), triangles by their first
  // vertex in that order. Fan walks and 2-ring updates then touch neighbouring memory; input
  // orders (subdivision, welded triangle soups) often scatter neighbours across the arrays.
  std::vector<int> vertex_order(nv), vertex_rank(nv);
  {
    std::vector<std::uint64_t> code(nv);
    const Vec3 scale = (box.max - box.min).cwiseMax(Vec3::Constant(1e-300)).cwiseInverse();
    for (std::size_t v = 0; v < nv; ++v) {
      const Vec3 f = (input_.vertices[v] - box.min).cwiseProduct(scale) * 2097151.0;
      code[v] = 0;
      for (int i = 0; i < 3; ++i)
        code[v] |= spread_bits(std::uint64_t(std::min(std::max(f[i], 0.0), 2097151.0))) << i;
    }
    std::iota(vertex_order.begin(), vertex_order.end(), 0);
    std::sort(vertex_order.begin(), vertex_order.end(),
              [&](int a, int b) { return code[a] != code[b] ? code[a] < code[b] : a < b; });
  }
  for (std::size_t i = 0; i < nv; ++i) vertex_rank[vertex_order[i]] = int(i);
  position_.resize(nv);
  for (std::size_t i = 0; i < nv; ++i) position_[i] = input_.vertices[vertex_order[i]];
  input_triangle_.resize(nt);
  {
    std::vector<int> first(nt);
    for (std::size_t t = 0; t < nt; ++t) {
      const Triangle& tr = input_.triangles[t];
      first[t] = std::min({vertex_rank[tr[0]], vertex_rank[tr[1]], vertex_rank[tr[2]]});
    }
    std::iota(input_triangle_.begin(), input_triangle_.end(), 0);
    std::sort(input_triangle_.begin(), input_triangle_.end(),
              [&](int a, int b) { return first[a] != first[b] ? first[a] < first[b] : a < b; });
  }
  corner_vertex_.resize(3 * nt);
  for (std::size_t t = 0; t < nt; ++t)
    for (int i = 0; i < 3; ++i)
      corner_vertex_[3 * t + i] = vertex_rank[input_.triangles[input_triangle_[t]][i]];

  // Pair up the two corners of every edge: sort directed edges by their undirected key.
  // (In a block: the directed edges are the largest temporary, gone before the rest is built.)
  std::size_t open = 0, nonmanifold = 0, misoriented = 0;
  {
    struct HalfEdge {
      int lo, hi, corner;
      bool forward;
    };
    std::vector<HalfEdge> half(3 * nt);
    std::size_t degenerate = 0;
    for (std::size_t c = 0; c < 3 * nt; ++c) {
      const int u = corner_vertex_[next_corner(int(c))], w = corner_vertex_[prev_corner(int(c))];
      if (u == w) ++degenerate;
      half[c] = {std::min(u, w), std::max(u, w), int(c), u < w};
    }
    if (degenerate) throw Error("", "bounding mesh: the mesh has degenerate triangles");
    // By lo with a counting sort (the corners stay ascending), then each lo's few entries by
    // (hi, corner): the order of a full sort by (lo, hi, corner) at a fraction of its work.
    std::vector<int> order(half.size());
    {
      std::vector<int> start(nv + 1, 0);
      for (const HalfEdge& h : half) ++start[h.lo + 1];
      for (std::size_t v = 0; v < nv; ++v) start[v + 1] += start[v];
      std::vector<int> fill(start.begin(), start.end() - 1);
      for (std::size_t c = 0; c < half.size(); ++c) order[fill[half[c].lo]++] = int(c);
      for (std::size_t v = 0; v < nv; ++v)
        std::sort(order.begin() + start[v], order.begin() + start[v + 1], [&](int a, int b) {
          return half[a].hi != half[b].hi ? half[a].hi < half[b].hi : a < b;
        });
    }
    auto at = [&](std::size_t i) -> const HalfEdge& { return half[order[i]]; };
    opposite_.assign(3 * nt, -1);
    corner_edge_.assign(3 * nt, -1);
    edge_corner_.reserve(3 * nt / 2);
    for (std::size_t i = 0; i < half.size();) {
      std::size_t j = i;
      while (j < half.size() && at(j).lo == at(i).lo && at(j).hi == at(i).hi) ++j;
      if (j - i == 1) {
        ++open;
      } else if (j - i > 2) {
        ++nonmanifold;
      } else if (at(i).forward == at(i + 1).forward) {
        ++misoriented;
      } else {
        const int e = int(edge_corner_.size());
        const int a = at(i).corner, b = at(i + 1).corner;
        opposite_[a] = b;
        opposite_[b] = a;
        corner_edge_[a] = corner_edge_[b] = e;
        edge_corner_.push_back(a);
      }
      i = j;
    }
  }

  if (open || nonmanifold || misoriented)
    throw Error("", "bounding mesh needs a closed, consistently oriented manifold mesh: " +
                        std::to_string(open) + " boundary edges, " + std::to_string(nonmanifold) +
                        " non-manifold edges, " + std::to_string(misoriented) +
                        " misoriented edges (repair the mesh first)");

  // Every vertex fan must be a single disc: walking around from one corner meets all its corners.
  vertex_corner_.assign(nv, -1);
  std::vector<int> corner_count(nv, 0);
  for (std::size_t c = 0; c < 3 * nt; ++c) {
    corner_count[corner_vertex_[c]]++;
    if (vertex_corner_[corner_vertex_[c]] < 0) vertex_corner_[corner_vertex_[c]] = int(c);
  }
  for (std::size_t v = 0; v < nv; ++v) {
    if (vertex_corner_[v] < 0) continue;
    int walked = 0;
    for_corners_around(int(v), [&](int) { ++walked; });
    if (walked != corner_count[v])
      throw Error("", "bounding mesh needs a manifold mesh: vertex " +
                          std::to_string(vertex_order[v]) +
                          " joins several surface sheets (repair the mesh first)");
    ++live_vertices_;
  }
  // Build-time arrays go before the working set is allocated: the peak is the main loop's.
  std::vector<int>().swap(vertex_order);
  std::vector<int>().swap(vertex_rank);
  std::vector<int>().swap(corner_count);
  live_triangles_ = nt;
  live_edges_ = edge_corner_.size();
  const std::size_t ne = edge_corner_.size();

  // Quadrics. Items (triangle planes, edge bevels) are owned by the vertices that span them; a
  // vertex quadric sums the items it owns, an edge quadric those owned by both ends, so that the
  // contraction update Q(k) + Q(r) - Q(k, r) counts each item once (inclusion-exclusion). Sums are
  // made in double and rounded to float once (the vertex sums in a temporary array).
  {
    std::vector<Vec3> normal(nt);
    for (std::size_t t = 0; t < nt; ++t) normal[t] = unit_normal_of_input(int(t));
    auto plane_of = [&](int t) {
      return Quadric::plane(normal[t], normal[t].dot(position_[corner_vertex_[3 * t]] - origin_));
    };
    std::vector<Quadric> vertex_sum(nv);
    for (std::size_t t = 0; t < nt; ++t) {
      const Quadric q = plane_of(int(t));
      for (int i = 0; i < 3; ++i) vertex_sum[corner_vertex_[3 * t + i]] += q;
    }
    edge_quadric_.resize(ne);
    for (std::size_t e = 0; e < ne; ++e) {
      const int c = edge_corner_[e];
      Quadric q = plane_of(c / 3) + plane_of(opposite_[c] / 3);
      if (options_.metric == Metric::modified) {
        const int p = corner_vertex_[next_corner(c)], w = corner_vertex_[prev_corner(c)];
        const Quadric b = detail::bevel_quadric(normal[c / 3], normal[opposite_[c] / 3],
                                                position_[p] - origin_, position_[w] - origin_);
        q += b;
        vertex_sum[p] += b;
        vertex_sum[w] += b;
      }
      edge_quadric_[e] = PackedQuadric::pack(q, edge_anchor(int(e)), diagonal_);
    }
    vertex_quadric_.resize(nv);
    for (std::size_t v = 0; v < nv; ++v)
      vertex_quadric_[v] = PackedQuadric::pack(vertex_sum[v], vertex_anchor(int(v)), diagonal_);
  }

  triangle_alive_.assign(nt, 1);
  heap_.reset(ne);
  edge_point_.assign(ne, Vec3::Zero());
  edge_active_.assign(ne, {-1, -1, -1});
  edge_flags_.assign(ne, 0);
  edge_floor_.assign(ne, 0.0f);
  mark_.assign(nv, 0);
  triangle_mark_.assign(nt, 0);
  rebuild_grid();
}

// The constraint of triangle t: x on the chosen side of its plane with the clearance margin_, in
// centred coordinates (a zero-area triangle gets c = 0: it bounds no volume, its tetrahedron is
// flat). Computed when needed rather than kept per triangle: the three corners are loaded by
// the fan walk anyway, and 32 bytes a triangle were a tenth of the working set.
HalfSpace Simplifier::plane(int t) const {
  const Vec3& a = position_[corner_vertex_[3 * t]];
  Vec3 n =
      (position_[corner_vertex_[3 * t + 1]] - a).cross(position_[corner_vertex_[3 * t + 2]] - a);
  const double len = n.norm();
  if (!(len > 0)) return {Vec3::Zero(), 0.0};
  n *= sign_ / len;
  return {n, n.dot(a - origin_) + margin_};
}

void Simplifier::tri_box(int t, Vec3& lo, Vec3& hi) const {
  const Vec3& a = position_[corner_vertex_[3 * t]];
  const Vec3& b = position_[corner_vertex_[3 * t + 1]];
  const Vec3& c = position_[corner_vertex_[3 * t + 2]];
  lo = a.cwiseMin(b).cwiseMin(c) - origin_ - Vec3::Constant(tolerance_);
  hi = a.cwiseMax(b).cwiseMax(c) - origin_ + Vec3::Constant(tolerance_);
}

void Simplifier::rebuild_grid() {
  // Cells about twice the mean edge length keep a few triangles a cell; the grid is rebuilt
  // whenever the triangle count halves, as triangles grow.
  double total = 0;
  std::size_t count = 0;
  for (std::size_t t = 0; t < triangle_alive_.size(); ++t) {
    if (!triangle_alive_[t]) continue;
    Vec3 lo, hi;
    tri_box(int(t), lo, hi);
    total += (hi - lo).norm();
    ++count;
  }
  const double cell = std::max(count ? 2.0 * total / double(count) : diagonal_, 1e-6 * diagonal_);
  grid_.reset(cell, live_triangles_);
  for (std::size_t t = 0; t < triangle_alive_.size(); ++t) {
    if (!triangle_alive_[t]) continue;
    Vec3 lo, hi;
    tri_box(int(t), lo, hi);
    grid_.insert(int(t), lo, hi);
  }
  grid_built_at_ = live_triangles_;
}

// The objective minimised for an edge: f(x) = q(x) + mu |x - mid|^2 = x^T G x - 2 g^T x + const.
// Rank-deficient quadrics (flat regions, cylinders) have a line or plane of minimisers; the tiny
// pull towards the edge midpoint picks the one nearest the edge and makes the problem strictly
// convex, changing the cost by a negligible amount. The cost, and the heap order, is q at the
// minimiser (ordering by f measurably changes which contractions win on curved input).
void Simplifier::objective(int edge, Eigen::Matrix3d& G, Vec3& g, Quadric& q, double& mu,
                           Vec3& mid) const {
  const int c = edge_corner_[edge];
  const int u = vertex(next_corner(c)), w = vertex(prev_corner(c));
  q = contraction_quadric(edge, u, w);
  G = q.A();
  mu = detail::kMidpointPull * std::max(G.trace(), 1e-300);
  mid = 0.5 * (position_[u] + position_[w]) - origin_;
  G.diagonal().array() += mu;
  g = q.b() + mu * mid;
}

// q at the unconstrained minimiser x0 of f, as the nearest float below: a lower bound of the
// constrained cost q(x*) for any constraint set, up to the pull (f(x0) <= f(x*) gives
// q(x0) <= q(x*) + mu |x* - mid|^2, some 1e-5 of the quadric's scale). A bound that is slightly off
// only reorders near-ties; the promise never depends on the order.
float Simplifier::unconstrained_bound(int edge) const {
  Eigen::Matrix3d G;
  Vec3 g, mid;
  Quadric q;
  double mu;
  objective(edge, G, g, q, mu, mid);
  const double f = q(Vec3(G.inverse() * g));
  return f > 0 ? detail::key_below(f) : 0.0f;
}

// A lower bound of the edge's constrained cost, much tighter than the unconstrained one: the
// optimum under a subset of its constraints, the planes of the triangles active at its last solve
// (as they are now, if still alive and around an end) and of its own two triangles. A relaxation
// never costs more than the problem. Most edges a contraction touches keep their active triangles
// (their planes move a little), so their bound stays close to the cost and they wait in the heap,
// often until a later change makes solving them moot; the unconstrained minimum, below the planes
// that matter, is 2-20 times too low. Holds up to the pull, like the unconstrained bound.
float Simplifier::subset_bound(int edge) {
  const int c = edge_corner_[edge];
  const int u = vertex(next_corner(c)), w = vertex(prev_corner(c));
  subset_.clear();
  int ids[5], n = 0;
  auto add = [&](int t) {
    if (t < 0 || !triangle_alive_[t]) return;
    for (int j = 0; j < n; ++j)
      if (ids[j] == t) return;
    const int* tv = &corner_vertex_[3 * t];
    if (tv[0] != u && tv[1] != u && tv[2] != u && tv[0] != w && tv[1] != w && tv[2] != w) return;
    const HalfSpace h = plane(t);
    if (h.c.x() == 0 && h.c.y() == 0 && h.c.z() == 0) return;
    ids[n++] = t;
    subset_.push_back(h);
  };
  for (int j = 0; j < 3; ++j) add(edge_active_[edge][j]);
  add(c / 3);
  add(opposite_[c] / 3);
  if (n == 0) return edge_floor_[edge];
  Eigen::Matrix3d G;
  Vec3 g, mid;
  Quadric q;
  double mu;
  objective(edge, G, g, q, mu, mid);
  const detail::MinimizerResult m = detail::minimize_constrained(G, g, subset_);
  if (!m.feasible) return edge_floor_[edge];
  const double bound = q(m.x);
  if (!(bound > 0)) return edge_floor_[edge];
  return std::max(edge_floor_[edge], detail::key_below(bound));
}

// The corners around vertex(su) and around vertex(sw), each in the order of for_corners_around
// from the given corner. The walks are chains of dependent loads at a random place of the mesh
// (the heap's next edge lies anywhere): four of them at once, both ways round both fans, wait
// for memory about a quarter as long.
void Simplifier::walk_two_fans(int su, int sw, std::vector<int>& fu, std::vector<int>& fw) {
  auto forward = [&](int c) { return next_corner(opposite_[next_corner(c)]); };
  auto backward = [&](int c) { return prev_corner(opposite_[prev_corner(c)]); };
  fu.assign(1, su);
  fw.assign(1, sw);
  std::vector<int>&bu = scratch_back_u_, &bw = scratch_back_w_;
  bu.clear();
  bw.clear();
  // One step of a fan's walk: forward from its front end, backward from its back end, until
  // the two meet.
  auto step = [&](bool& open, int& front, int& back, std::vector<int>& ahead,
                  std::vector<int>& behind) {
    front = forward(front);
    if (front == back) {
      open = false;
      return;
    }
    ahead.push_back(front);
    back = backward(back);
    if (back == front)
      open = false;
    else
      behind.push_back(back);
  };
  int au = su, zu = su, aw = sw, zw = sw;
  bool open_u = true, open_w = true;
  while (open_u || open_w) {
    if (open_u) step(open_u, au, zu, fu, bu);
    if (open_w) step(open_w, aw, zw, fw, bw);
  }
  for (std::size_t i = bu.size(); i-- > 0;) fu.push_back(bu[i]);
  for (std::size_t i = bw.size(); i-- > 0;) fw.push_back(bw[i]);
}

Candidate Simplifier::evaluate(int edge) {
  const int c = edge_corner_[edge];
  const int u = vertex(next_corner(c)), w = vertex(prev_corner(c));

  // The objective's data is needed after the fans: fetch it while they are walked.
  __builtin_prefetch(&vertex_quadric_[u]);
  __builtin_prefetch(&vertex_quadric_[w]);
  __builtin_prefetch(&edge_quadric_[edge]);

  // One constraint per triangle around u or w: x on the chosen side of its plane, with clearance.
  constraints_.clear();
  constraint_triangles_.clear();
  auto add_plane = [&](int corner) {
    const int t = corner / 3;
    const HalfSpace h = plane(t);
    if (h.c.x() == 0 && h.c.y() == 0 && h.c.z() == 0) return;  // zero area: no constraint
    constraints_.push_back(h);
    constraint_triangles_.push_back(t);
  };
  walk_two_fans(next_corner(c), prev_corner(c), fan_u_, fan_w_);
  // In the order of for_corners_around (from vertex_corner_), as before the fans were walked in
  // parallel: the same constraints in the same order give the same optimum.
  auto emit = [&](const std::vector<int>& fan, int start, auto&& f) {
    const std::size_t first = std::find(fan.begin(), fan.end(), start) - fan.begin();
    for (std::size_t i = first; i < fan.size(); ++i) f(fan[i]);
    for (std::size_t i = 0; i < first; ++i) f(fan[i]);
  };
  emit(fan_u_, vertex_corner_[u], add_plane);
  // The only triangles around both ends are the edge's own two (the mesh stays manifold).
  const int t0 = c / 3, t1 = opposite_[c] / 3;
  emit(fan_w_, vertex_corner_[w], [&](int corner) {
    if (corner / 3 != t0 && corner / 3 != t1) add_plane(corner);
  });

  Eigen::Matrix3d G;
  Vec3 g, mid;
  Quadric q;
  double mu;
  objective(edge, G, g, q, mu, mid);
  const detail::MinimizerResult m = detail::minimize_constrained(G, g, constraints_);
  Candidate cand;
  cand.feasible = m.feasible && m.x.allFinite();
  cand.x = m.x + origin_;
  if (options_.float_vertices) {
    for (int i = 0; i < 3; ++i) {
      volatile float f = static_cast<float>(cand.x[i]);  // volatile: see float_rounding.cpp
      cand.x[i] = static_cast<double>(f);
    }
  }
  cand.cost = std::max(0.0, q(m.x));
  for (int j = 0; j < 3; ++j)
    cand.active[j] = m.active[j] >= 0 ? constraint_triangles_[m.active[j]] : -1;
  return cand;
}

void Simplifier::solve(int edge) {
  const Candidate cand = evaluate(edge);
  ++result_.evaluations;
  if (!cand.feasible) {
    edge_flags_[edge] = 0;
    heap_.remove(edge);
    ++result_.rejected_infeasible;
    return;
  }
  edge_flags_[edge] = kHasPoint | kExact;
  edge_point_[edge] = cand.x;
  edge_active_[edge] = {cand.active[0], cand.active[1], cand.active[2]};
  heap_.set(edge, detail::key_above(cand.cost));
}

// Does the edge's last point satisfy the planes of the triangles changed by the contraction?
bool Simplifier::satisfies_changed(int edge) const {
  // The changed planes around the edge's ends are those of the changed triangles holding an end.
  const int c = edge_corner_[edge];
  const int u = vertex(next_corner(c)), w = vertex(prev_corner(c));
  const Vec3 x = edge_point_[edge] - origin_;
  for (std::size_t i = 0; i < changed_triangles_.size(); ++i) {
    const int* tv = &corner_vertex_[3 * changed_triangles_[i]];
    if (tv[0] != u && tv[1] != u && tv[2] != u && tv[0] != w && tv[1] != w && tv[2] != w) continue;
    const HalfSpace& h = changed_planes_[i];
    if (!(h.c.dot(x) >= h.e)) return false;
  }
  return true;
}

// An edge whose objective is unchanged and whose constraint set changed only in the triangles
// marked `changed_stamp` (planes moved, appeared or vanished). If its last optimum is exact, none
// of the planes active there changed and it satisfies the changed planes, it is still the optimum
// (the KKT conditions involve active constraints only) and keeps its entry. Otherwise it waits in
// the heap with its lower bound and is solved only when that reaches the top, so contractions
// still happen in the order of exact costs. (The old cost bounds f, not q, when the active planes
// survive, and that is rare: the planes next to a contraction are the ones active.)
void Simplifier::dirty(int edge, std::uint32_t changed_stamp) {
  std::uint8_t& flags = edge_flags_[edge];
  if (flags & kHasPoint) {
    for (int t : edge_active_[edge])
      if (t >= 0 && (!triangle_alive_[t] || triangle_mark_[t] == changed_stamp)) {
        flags = 0;
        break;
      }
  }
  if (!(flags & kHasPoint)) {
    heap_.set(edge, edge_floor_[edge]);
    return;
  }
  if ((flags & kExact) && satisfies_changed(edge)) {
    ++result_.kept_optimal;
    return;
  }
  flags = 0;
  heap_.set(edge, edge_floor_[edge]);
}

bool Simplifier::link_condition(int k, int r, int a, int b) {
  // The only common neighbours of k and r may be the two apices: anything else would pinch the
  // surface into a non-manifold edge.
  ++mark_stamp_;
  for_corners_around(k, [&](int c) { mark_[vertex(next_corner(c))] = mark_stamp_; });
  bool ok = true;
  for_corners_around(r, [&](int c) {
    const int n = vertex(next_corner(c));
    if (mark_[n] == mark_stamp_ && n != a && n != b) ok = false;
  });
  return ok;
}

bool Simplifier::geometry_valid(int k, int r, int t0, int t1, const Vec3& x) {
  // The fan triangles as they would be after the contraction.
  scratch_triangles_.clear();
  auto collect = [&](int c) {
    const int t = c / 3;
    if (t != t0 && t != t1) scratch_triangles_.push_back(c);
  };
  for_corners_around(k, collect);
  for_corners_around(r, collect);

  ++triangle_stamp_;
  triangle_mark_[t0] = triangle_mark_[t1] = triangle_stamp_;
  Vec3 lo = x, hi = x;
  for (int c : scratch_triangles_) {
    const int t = c / 3;
    triangle_mark_[t] = triangle_stamp_;
    const Vec3& m = position_[vertex(c)];
    const Vec3& p = position_[vertex(next_corner(c))];
    const Vec3& q = position_[vertex(prev_corner(c))];
    const Vec3 n_old = (p - m).cross(q - m);
    const Vec3 n_new = (p - x).cross(q - x);
    const double old_len = n_old.norm(), new_len = n_new.norm();
    // Containment: the tetrahedron (x, old triangle) has the required orientation, with a margin
    // above the rounding error of this very test.
    const double height = sign_ * n_old.dot(x - m);
    const double rounding =
        1e-14 * (p - m).norm() * (q - m).norm() * ((x - m).norm() + (m - origin_).norm());
    if (old_len > 0 && !(height >= 0.5 * margin_ * old_len + rounding)) return false;
    // No flipped or degenerate triangle.
    if (!(new_len > 1e-10 * (p - x).norm() * (q - x).norm())) return false;
    if (!(n_new.dot(n_old) > 1e-4 * new_len * old_len)) return false;
    lo = lo.cwiseMin(p).cwiseMin(q);
    hi = hi.cwiseMax(p).cwiseMax(q);
  }

  // No new triangle may cross the rest of the mesh (or another new triangle folded onto it).
  const Vec3 pad = Vec3::Constant(tolerance_);
  const Vec3 fan_lo = lo - pad, fan_hi = hi + pad;
  scratch_boxes_.clear();  // candidate triangles whose box meets the new fan's box
  grid_.query(fan_lo - origin_, fan_hi - origin_, [&](int t) {
    if (triangle_mark_[t] == triangle_stamp_) return;
    triangle_mark_[t] = triangle_stamp_;
    // Most candidates miss the fan's box: test it before copying anything.
    const int* tv = &corner_vertex_[3 * t];
    const Vec3 &p0 = position_[tv[0]], &p1 = position_[tv[1]], &p2 = position_[tv[2]];
    const Vec3 tlo = p0.cwiseMin(p1).cwiseMin(p2), thi = p0.cwiseMax(p1).cwiseMax(p2);
    if ((tlo.array() > fan_hi.array()).any() || (thi.array() < fan_lo.array()).any()) return;
    CandidateBox& box = scratch_boxes_.emplace_back();
    box.lo = tlo;
    box.hi = thi;
    box.ready = false;
    box.ref.p[0] = p0, box.ref.p[1] = p1, box.ref.p[2] = p2;
    for (int i = 0; i < 3; ++i) box.ref.id[i] = tv[i];
  });
  scratch_refs_.clear();  // the new triangles
  for (int c : scratch_triangles_) {
    detail::TriangleRef ref;
    ref.p[0] = x;
    ref.id[0] = k;
    ref.p[1] = position_[vertex(next_corner(c))];
    ref.id[1] = vertex(next_corner(c));
    ref.p[2] = position_[vertex(prev_corner(c))];
    ref.id[2] = vertex(prev_corner(c));
    detail::set_plane(ref);
    scratch_refs_.push_back(ref);
  }
  for (const detail::TriangleRef& a : scratch_refs_) {
    const Vec3 alo = a.p[0].cwiseMin(a.p[1]).cwiseMin(a.p[2]) - pad;
    const Vec3 ahi = a.p[0].cwiseMax(a.p[1]).cwiseMax(a.p[2]) + pad;
    for (CandidateBox& box : scratch_boxes_) {
      if ((box.lo.array() > ahi.array()).any() || (box.hi.array() < alo.array()).any()) continue;
      if (!box.ready) {
        detail::set_plane(box.ref);
        box.ready = true;
      }
      if (detail::triangles_intersect(a, box.ref, tolerance_)) return false;
    }
  }
  // New triangles against each other: they share x, so only folds between neighbours matter.
  for (std::size_t i = 0; i < scratch_refs_.size(); ++i)
    for (std::size_t j = i + 1; j < scratch_refs_.size(); ++j)
      if (detail::triangles_intersect(scratch_refs_[i], scratch_refs_[j], tolerance_)) return false;
  return true;
}

void Simplifier::update_grid_for_fan(int k, bool insert) {
  for_corners_around(k, [&](int c) {
    Vec3 lo, hi;
    tri_box(c / 3, lo, hi);
    if (insert)
      grid_.insert(c / 3, lo, hi);
    else
      grid_.remove(c / 3, lo, hi);
  });
}

void Simplifier::contract(int edge, const Vec3& x) {
  const int c = edge_corner_[edge];
  const int co = opposite_[c];
  const int u = vertex(next_corner(c)), w = vertex(prev_corner(c));
  const int k = std::min(u, w), r = std::max(u, w);  // keep the lower index: deterministic
  const int t0 = c / 3, t1 = co / 3;

  // Old fan triangles leave the grid with their old boxes.
  update_grid_for_fan(k, false);
  for_corners_around(r, [&](int cr) {
    if (cr / 3 != t0 && cr / 3 != t1) {
      Vec3 lo, hi;
      tri_box(cr / 3, lo, hi);
      grid_.remove(cr / 3, lo, hi);
    }
  });

  std::vector<int>& r_corners = scratch_triangles_;
  r_corners.clear();
  for_corners_around(r, [&](int cr) { r_corners.push_back(cr); });

  vertex_quadric_[k] = PackedQuadric::pack(contraction_quadric(edge, k, r), x - origin_, diagonal_);
  // Every edge around k or r gets a new end point, so a new anchor: unpack them while the old
  // anchors are known, repack them once the fan is relinked.
  fan_quadrics_.clear();
  for (int v : {k, r})
    for_corners_around(v, [&](int cc) {
      const int e = corner_edge_[prev_corner(cc)];
      fan_quadrics_.emplace_back(e, edge_quadric(e));
    });
  // Close the gap each removed triangle leaves: its two other edges become one.
  auto close_triangle = [&](int t, int apex_corner) {
    int ck = -1, cr = -1;
    for (int i = 0; i < 3; ++i) {
      const int cc = 3 * t + i;
      if (vertex(cc) == k) ck = cc;
      if (vertex(cc) == r) cr = cc;
    }
    const int across_ra = opposite_[ck];  // across edge (r, apex)
    const int across_ka = opposite_[cr];  // across edge (k, apex)
    const int e_ka = corner_edge_[cr], e_ra = corner_edge_[ck];
    opposite_[across_ra] = across_ka;
    opposite_[across_ka] = across_ra;
    corner_edge_[across_ra] = e_ka;
    *find_fan_quadric(e_ka) += *find_fan_quadric(e_ra) - triangle_quadric(t);
    edge_corner_[e_ka] = across_ka;
    edge_corner_[e_ra] = -1;
    heap_.remove(e_ra);
    --live_edges_;
    // The apex and k must point at corners of a surviving triangle.
    const int apex = vertex(apex_corner);
    const int tk = across_ka / 3;
    for (int i = 0; i < 3; ++i) {
      if (vertex(3 * tk + i) == apex) vertex_corner_[apex] = 3 * tk + i;
      if (vertex(3 * tk + i) == k) vertex_corner_[k] = 3 * tk + i;
    }
    triangle_alive_[t] = 0;
    --live_triangles_;
  };
  close_triangle(t0, c);
  close_triangle(t1, co);
  for (int cr : r_corners)
    if (cr / 3 != t0 && cr / 3 != t1) corner_vertex_[cr] = k;
  edge_corner_[edge] = -1;
  heap_.remove(edge);
  --live_edges_;
  vertex_corner_[r] = -1;
  --live_vertices_;
  position_[k] = x;
  for_corners_around(k, [&](int cc) {
    const int e = corner_edge_[prev_corner(cc)];
    edge_quadric_[e] = PackedQuadric::pack(*find_fan_quadric(e), edge_anchor(e), diagonal_);
  });

  update_grid_for_fan(k, true);

  // Every edge whose quadric or constraint set changed: those at k (new quadric) wait with their
  // new unconstrained bound; those at its ring vertices (the 2-ring) saw the planes of k's fan
  // move, and wait with their bound unless their old point provably stays optimal (see dirty).
  ++triangle_stamp_;
  const std::uint32_t changed_stamp = triangle_stamp_;
  changed_triangles_.clear();
  changed_planes_.clear();
  for_corners_around(k, [&](int cc) {
    triangle_mark_[cc / 3] = changed_stamp;
    changed_triangles_.push_back(cc / 3);
    changed_planes_.push_back(plane(cc / 3));
  });
  scratch_edges_.clear();
  for_corners_around(k, [&](int cc) { scratch_edges_.push_back(corner_edge_[prev_corner(cc)]); });
  for (int e : scratch_edges_) {
    edge_flags_[e] = 0;
    edge_floor_[e] = unconstrained_bound(e);
    heap_.set(e, edge_floor_[e]);
  }
  const std::size_t at_k = scratch_edges_.size();
  for_corners_around(k, [&](int cc) {
    const int v = vertex(next_corner(cc));
    for_corners_around(v, [&](int cv) { scratch_edges_.push_back(corner_edge_[prev_corner(cv)]); });
  });
  std::sort(scratch_edges_.begin(), scratch_edges_.begin() + at_k);
  std::sort(scratch_edges_.begin() + at_k, scratch_edges_.end());
  for (std::size_t i = at_k; i < scratch_edges_.size(); ++i) {
    const int e = scratch_edges_[i];
    if (i > at_k && scratch_edges_[i - 1] == e) continue;
    if (std::binary_search(scratch_edges_.begin(), scratch_edges_.begin() + at_k, e)) continue;
    dirty(e, changed_stamp);
  }
}

Mesh Simplifier::extract() const {
  Mesh out;
  std::vector<int> remap(position_.size(), -1);
  for (std::size_t v = 0; v < position_.size(); ++v)
    if (vertex_corner_[v] >= 0) {
      remap[v] = int(out.vertices.size());
      out.vertices.push_back(position_[v]);
    }
  for (std::size_t t = 0; t < triangle_alive_.size(); ++t)
    if (triangle_alive_[t])
      out.triangles.push_back({remap[corner_vertex_[3 * t]], remap[corner_vertex_[3 * t + 1]],
                               remap[corner_vertex_[3 * t + 2]]});
  return out;
}

BoundingMeshResult Simplifier::run() {
  const auto start = std::chrono::steady_clock::now();
  sign_ = options_.side == Side::outer ? 1.0 : -1.0;
  build();
  result_.input_vertices = live_vertices_;

  std::size_t target = 4;  // a tetrahedron is the smallest closed manifold
  if (options_.target_vertices > 0) target = std::max(target, options_.target_vertices);
  if (options_.target_ratio > 0)
    target =
        std::max(target, std::size_t(std::ceil(options_.target_ratio * double(live_vertices_))));
  const double epsilon2 = options_.epsilon * options_.epsilon;

  // Every edge starts waiting with its bound: many change before they come near the top.
  for (std::size_t e = 0; e < edge_corner_.size(); ++e) {
    edge_floor_[e] = unconstrained_bound(int(e));
    heap_.set(int(e), edge_floor_[e]);
  }
  result_.stop_reason = "no valid contraction";
  double max_cost = 0.0;
  while (live_vertices_ > target) {
    if (heap_.empty()) break;
    const int edge = heap_.top();
    const double cost = heap_.top_key();  // exact costs are rounded up: epsilon is kept
    if (cost > epsilon2) {
      result_.stop_reason = "epsilon";
      break;
    }
    if (!(edge_flags_[edge] & kExact)) {
      // A lower bound: first the tighter subset bound, which often sends the edge back down the
      // heap; then the exact cost.
      if (!(edge_flags_[edge] & kRefined)) {
        edge_flags_[edge] |= kRefined;
        const float bound = subset_bound(edge);
        if (bound > cost) {
          heap_.set(edge, bound);
          continue;
        }
      }
      solve(edge);
      continue;
    }
    const int c = edge_corner_[edge];
    const int co = opposite_[c];
    const int u = vertex(next_corner(c)), w = vertex(prev_corner(c));
    const int k = std::min(u, w), r = std::max(u, w);
    // A refused edge leaves the heap; its next change brings it back.
    if (!link_condition(k, r, vertex(c), vertex(co))) {
      ++result_.rejected_topology;
      edge_flags_[edge] &= std::uint8_t(~kExact);
      heap_.remove(edge);
      continue;
    }
    const Vec3 x = edge_point_[edge];
    if (!geometry_valid(k, r, c / 3, co / 3, x)) {
      ++result_.rejected_geometry;
      edge_flags_[edge] &= std::uint8_t(~kExact);
      heap_.remove(edge);
      continue;
    }
    const Quadric q = contraction_quadric(edge, u, w);
    max_cost = std::max(max_cost, q(x - origin_));
    contract(edge, x);
    ++result_.contractions;
    if (live_triangles_ * 2 < grid_built_at_) rebuild_grid();
  }
  if (live_vertices_ <= target) result_.stop_reason = "target";
  result_.max_cost_distance = std::sqrt(max_cost);
  result_.mesh = extract();
  result_.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (options_.certify_distance)
    result_.distance_bound =
        one_sided_distance(result_.mesh, input_, 0.05, {}, options_.certify_tolerance).upper;
  return result_;
}

}  // namespace

BoundingMeshResult bounding_mesh(const Mesh& input, const BoundingMeshOptions& options) {
  return Simplifier(input, options).run();
}

BoundingMeshOptions options_for_part(BoundingMeshOptions options, std::size_t part_vertices,
                                     std::size_t input_vertices) {
  const std::size_t cap = std::max<std::size_t>(2000, 2 * input_vertices);
  if (part_vertices > cap) {
    options.target_vertices = cap;
    options.target_ratio = 0.0;
    options.epsilon = std::numeric_limits<double>::infinity();
  }
  return options;
}

}  // namespace safehull
