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
#include <queue>

#include "constrained_minimizer.hpp"
#include "quadric.hpp"
#include "safehull/distance.hpp"
#include "safehull/error.hpp"
#include "triangle_grid.hpp"
#include "triangle_tests.hpp"

namespace safehull {
namespace {

using detail::HalfSpace;
using detail::Quadric;

inline int next_corner(int c) {
  return c % 3 == 2 ? c - 2 : c + 1;
}
inline int prev_corner(int c) {
  return c % 3 == 0 ? c + 2 : c - 1;
}

struct HeapEntry {
  double cost;
  int edge;
  std::uint32_t version;
};
struct CheaperLast {  // std::priority_queue pops the "largest": make that the cheapest
  bool operator()(const HeapEntry& a, const HeapEntry& b) const {
    return a.cost > b.cost || (a.cost == b.cost && a.edge > b.edge);
  }
};

struct Candidate {
  bool feasible = false;
  Vec3 x;                        // absolute position
  double cost;                   // quadric value at x
  int active[3] = {-1, -1, -1};  // triangles whose planes hold x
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
  void push(int edge);
  bool still_optimal(int edge, std::uint32_t changed_stamp) const;
  bool link_condition(int k, int r, int a, int b);
  bool geometry_valid(int k, int r, int t0, int t1, const Vec3& x);
  void contract(int edge, const Vec3& x);
  void update_grid_for_fan(int k, bool insert);
  void rebuild_grid();
  void tri_box(int t, Vec3& lo, Vec3& hi) const;
  Mesh extract() const;
  int vertex(int c) const { return corner_vertex_[c]; }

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
  std::vector<int> corner_vertex_, opposite_, corner_edge_;
  std::vector<int> vertex_corner_;
  std::vector<Quadric> vertex_quadric_, edge_quadric_;
  std::vector<int> edge_corner_;
  std::vector<std::uint32_t> edge_version_;
  // The last evaluation of each edge: its contraction point and the triangles active there, so
  // that an edge whose constraints changed only in inactive planes keeps its (still optimal) point.
  std::vector<Vec3> edge_point_;
  std::vector<std::array<int, 3>> edge_active_;
  std::vector<std::uint8_t> edge_feasible_;
  std::vector<std::uint8_t> triangle_alive_;
  std::vector<std::uint32_t> mark_;  // per vertex, for the link condition
  std::uint32_t mark_stamp_ = 0;
  std::vector<std::uint32_t> triangle_mark_;
  std::uint32_t triangle_stamp_ = 0;
  std::priority_queue<HeapEntry, std::vector<HeapEntry>, CheaperLast> heap_;
  std::size_t live_vertices_ = 0, live_triangles_ = 0, live_edges_ = 0;
  std::size_t grid_built_at_ = 0;
  detail::TriangleGrid grid_;
  std::vector<HalfSpace> constraints_;  // scratch
  std::vector<int> constraint_triangles_;
  std::vector<int> scratch_edges_, scratch_triangles_;
  BoundingMeshResult result_;
};

Vec3 Simplifier::unit_normal_of_input(int t) const {
  const Triangle& tr = input_.triangles[t];
  const Vec3& a = input_.vertices[tr[0]];
  Vec3 n = (input_.vertices[tr[1]] - a).cross(input_.vertices[tr[2]] - a);
  const double len = n.norm();
  return len > 0 ? Vec3(n / len) : Vec3::Zero();
}

Quadric Simplifier::triangle_quadric(int t) const {
  const Vec3 n = unit_normal_of_input(t);
  return Quadric::plane(n, n.dot(input_.vertices[input_.triangles[t][0]] - origin_));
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
  // coordinate, for every coordinate magnitude.
  const double magnitude = std::max(box.max.cwiseAbs().maxCoeff(), box.min.cwiseAbs().maxCoeff());
  margin_ = 1e-8 * diagonal_ + 1e-13 * magnitude;
  // Float32 placement: the clearance must also absorb rounding a coordinate (half an ulp each).
  if (options_.float_vertices)
    margin_ = std::max(margin_, 4.0 * std::ldexp(std::max(magnitude, 1e-30), -23));
  tolerance_ = 1e-9 * diagonal_;

  position_ = input_.vertices;
  corner_vertex_.resize(3 * nt);
  for (std::size_t t = 0; t < nt; ++t)
    for (int i = 0; i < 3; ++i) {
      const int v = input_.triangles[t][i];
      if (v < 0 || std::size_t(v) >= nv)
        throw Error("", "bounding mesh: triangle index out of range");
      corner_vertex_[3 * t + i] = v;
    }

  // Pair up the two corners of every edge: sort directed edges by their undirected key.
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
  std::sort(half.begin(), half.end(), [](const HalfEdge& a, const HalfEdge& b) {
    return a.lo != b.lo ? a.lo < b.lo : a.hi != b.hi ? a.hi < b.hi : a.corner < b.corner;
  });
  opposite_.assign(3 * nt, -1);
  corner_edge_.assign(3 * nt, -1);
  std::size_t open = 0, nonmanifold = 0, misoriented = 0;
  for (std::size_t i = 0; i < half.size();) {
    std::size_t j = i;
    while (j < half.size() && half[j].lo == half[i].lo && half[j].hi == half[i].hi) ++j;
    if (j - i == 1) {
      ++open;
    } else if (j - i > 2) {
      ++nonmanifold;
    } else if (half[i].forward == half[i + 1].forward) {
      ++misoriented;
    } else {
      const int e = int(edge_corner_.size());
      opposite_[half[i].corner] = half[i + 1].corner;
      opposite_[half[i + 1].corner] = half[i].corner;
      corner_edge_[half[i].corner] = corner_edge_[half[i + 1].corner] = e;
      edge_corner_.push_back(half[i].corner);
    }
    i = j;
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
      throw Error("", "bounding mesh needs a manifold mesh: vertex " + std::to_string(v) +
                          " joins several surface sheets (repair the mesh first)");
    ++live_vertices_;
  }
  live_triangles_ = nt;
  live_edges_ = edge_corner_.size();
  triangle_alive_.assign(nt, 1);
  edge_version_.assign(edge_corner_.size(), 0);
  edge_point_.assign(edge_corner_.size(), Vec3::Zero());
  edge_active_.assign(edge_corner_.size(), {-1, -1, -1});
  edge_feasible_.assign(edge_corner_.size(), 0);
  mark_.assign(nv, 0);
  triangle_mark_.assign(nt, 0);

  // Quadrics. Items (triangle planes, edge bevels) are owned by the vertices that span them; a
  // vertex quadric sums the items it owns, an edge quadric those owned by both ends, so that the
  // contraction update Q(k) + Q(r) - Q(k, r) counts each item once (inclusion-exclusion).
  vertex_quadric_.assign(nv, Quadric{});
  edge_quadric_.assign(edge_corner_.size(), Quadric{});
  for (std::size_t t = 0; t < nt; ++t) {
    const Quadric q = triangle_quadric(int(t));
    for (int i = 0; i < 3; ++i) {
      vertex_quadric_[corner_vertex_[3 * t + i]] += q;
      edge_quadric_[corner_edge_[3 * t + i]] += q;
    }
  }
  if (options_.metric == Metric::modified) {
    for (std::size_t e = 0; e < edge_corner_.size(); ++e) {
      const int c = edge_corner_[e];
      const int p = corner_vertex_[next_corner(c)], q = corner_vertex_[prev_corner(c)];
      const Quadric b =
          detail::bevel_quadric(unit_normal_of_input(c / 3), unit_normal_of_input(opposite_[c] / 3),
                                input_.vertices[p] - origin_, input_.vertices[q] - origin_);
      edge_quadric_[e] += b;
      vertex_quadric_[p] += b;
      vertex_quadric_[q] += b;
    }
  }
  rebuild_grid();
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

Candidate Simplifier::evaluate(int edge) {
  const int c = edge_corner_[edge];
  const int u = vertex(next_corner(c)), w = vertex(prev_corner(c));
  const Quadric q = vertex_quadric_[u] + vertex_quadric_[w] - edge_quadric_[edge];

  // One constraint per triangle around u or w: x on the chosen side of its plane, with clearance.
  constraints_.clear();
  constraint_triangles_.clear();
  auto add_plane = [&](int corner) {
    const int t = corner / 3;
    const Vec3& a = position_[corner_vertex_[3 * t]];
    Vec3 n =
        (position_[corner_vertex_[3 * t + 1]] - a).cross(position_[corner_vertex_[3 * t + 2]] - a);
    const double len = n.norm();
    if (!(len > 0)) return;  // a zero-area triangle bounds no volume: its tetrahedron is flat
    n *= sign_ / len;
    constraints_.push_back({n, n.dot(a - origin_) + margin_});
    constraint_triangles_.push_back(t);
  };
  for_corners_around(u, add_plane);
  for_corners_around(w, [&](int corner) {
    const int t = corner / 3;
    if (corner_vertex_[3 * t] != u && corner_vertex_[3 * t + 1] != u &&
        corner_vertex_[3 * t + 2] != u)
      add_plane(corner);
  });

  // Rank-deficient quadrics (flat regions, cylinders) have a line or plane of minimisers; a tiny
  // pull towards the edge midpoint picks the one nearest the edge and makes the problem strictly
  // convex, changing the cost by a negligible amount.
  Eigen::Matrix3d G = q.A();
  const double mu = detail::kMidpointPull * std::max(G.trace(), 1e-300);
  const Vec3 mid = 0.5 * (position_[u] + position_[w]) - origin_;
  G.diagonal().array() += mu;
  const Vec3 g = q.b() + mu * mid;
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

void Simplifier::push(int edge) {
  const std::uint32_t version = ++edge_version_[edge];
  const Candidate cand = evaluate(edge);
  ++result_.evaluations;
  edge_feasible_[edge] = cand.feasible;
  if (!cand.feasible) {
    ++result_.rejected_infeasible;
    return;
  }
  edge_point_[edge] = cand.x;
  edge_active_[edge] = {cand.active[0], cand.active[1], cand.active[2]};
  heap_.push({cand.cost, edge, version});
}

// For an edge whose quadric is unchanged and whose constraint set changed only in the triangles
// marked with `changed_stamp`: the old point stays the optimum when none of its active planes
// changed and it satisfies the changed ones (the KKT conditions involve active constraints only),
// so solving again would return the same point. Any doubt solves again.
bool Simplifier::still_optimal(int edge, std::uint32_t changed_stamp) const {
  if (!edge_feasible_[edge]) return false;
  for (int t : edge_active_[edge])
    if (t >= 0 && (!triangle_alive_[t] || triangle_mark_[t] == changed_stamp)) return false;
  const int c = edge_corner_[edge];
  const int u = vertex(next_corner(c)), w = vertex(prev_corner(c));
  const Vec3& x = edge_point_[edge];
  bool ok = true;
  auto check = [&](int corner) {
    const int t = corner / 3;
    if (triangle_mark_[t] != changed_stamp) return;
    const Vec3& a = position_[corner_vertex_[3 * t]];
    Vec3 n =
        (position_[corner_vertex_[3 * t + 1]] - a).cross(position_[corner_vertex_[3 * t + 2]] - a);
    const double len = n.norm();
    if (!(len > 0)) return;
    if (!(sign_ * n.dot(x - a) >= margin_ * len)) ok = false;
  };
  for_corners_around(u, check);
  if (ok) for_corners_around(w, check);
  return ok;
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
  scratch_edges_.clear();  // reused: candidate triangles
  grid_.query(lo - origin_ - pad, hi - origin_ + pad, [&](int t) {
    if (triangle_mark_[t] != triangle_stamp_) {
      triangle_mark_[t] = triangle_stamp_;
      scratch_edges_.push_back(t);
    }
  });
  auto new_triangle = [&](int c) {
    detail::TriangleRef ref;
    ref.p[0] = x;
    ref.id[0] = k;
    ref.p[1] = position_[vertex(next_corner(c))];
    ref.id[1] = vertex(next_corner(c));
    ref.p[2] = position_[vertex(prev_corner(c))];
    ref.id[2] = vertex(prev_corner(c));
    return ref;
  };
  for (int c : scratch_triangles_) {
    const detail::TriangleRef a = new_triangle(c);
    const Vec3 alo = a.p[0].cwiseMin(a.p[1]).cwiseMin(a.p[2]) - pad;
    const Vec3 ahi = a.p[0].cwiseMax(a.p[1]).cwiseMax(a.p[2]) + pad;
    for (int t : scratch_edges_) {
      detail::TriangleRef b;
      for (int i = 0; i < 3; ++i) {
        b.id[i] = vertex(3 * t + i);
        b.p[i] = position_[b.id[i]];
      }
      const Vec3 blo = b.p[0].cwiseMin(b.p[1]).cwiseMin(b.p[2]);
      const Vec3 bhi = b.p[0].cwiseMax(b.p[1]).cwiseMax(b.p[2]);
      if ((blo.array() > ahi.array()).any() || (bhi.array() < alo.array()).any()) continue;
      if (detail::triangles_intersect(a, b, tolerance_)) return false;
    }
  }
  // New triangles against each other: they share x, so only folds between neighbours matter.
  for (std::size_t i = 0; i < scratch_triangles_.size(); ++i)
    for (std::size_t j = i + 1; j < scratch_triangles_.size(); ++j)
      if (detail::triangles_intersect(new_triangle(scratch_triangles_[i]),
                                      new_triangle(scratch_triangles_[j]), tolerance_))
        return false;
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

  vertex_quadric_[k] = vertex_quadric_[k] + vertex_quadric_[r] - edge_quadric_[edge];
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
    edge_quadric_[e_ka] += edge_quadric_[e_ra];
    edge_quadric_[e_ka] -= triangle_quadric(t);
    edge_corner_[e_ka] = across_ka;
    edge_corner_[e_ra] = -1;
    ++edge_version_[e_ra];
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
  ++edge_version_[edge];
  --live_edges_;
  vertex_corner_[r] = -1;
  --live_vertices_;
  position_[k] = x;

  update_grid_for_fan(k, true);

  // Every edge whose quadric or constraint set changed: those at k (new quadric) are solved
  // again; those at its ring vertices (the 2-ring) saw the planes of k's fan move, and are solved
  // again unless their old point provably stays optimal.
  ++triangle_stamp_;
  const std::uint32_t changed_stamp = triangle_stamp_;
  for_corners_around(k, [&](int cc) { triangle_mark_[cc / 3] = changed_stamp; });
  scratch_edges_.clear();
  for_corners_around(k, [&](int cc) { scratch_edges_.push_back(corner_edge_[prev_corner(cc)]); });
  for (int e : scratch_edges_) push(e);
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
    if (still_optimal(e, changed_stamp)) {
      ++result_.kept_optimal;
      continue;
    }
    push(e);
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

  for (std::size_t e = 0; e < edge_corner_.size(); ++e) push(int(e));
  result_.stop_reason = "no valid contraction";
  double max_cost = 0.0;
  while (live_vertices_ > target) {
    if (heap_.empty()) break;
    const HeapEntry top = heap_.top();
    heap_.pop();
    if (edge_corner_[top.edge] < 0 || edge_version_[top.edge] != top.version) continue;
    if (top.cost > epsilon2) {
      result_.stop_reason = "epsilon";
      break;
    }
    const int c = edge_corner_[top.edge];
    const int co = opposite_[c];
    const int u = vertex(next_corner(c)), w = vertex(prev_corner(c));
    const int k = std::min(u, w), r = std::max(u, w);
    if (!link_condition(k, r, vertex(c), vertex(co))) {
      ++result_.rejected_topology;
      continue;
    }
    const Vec3 x = edge_point_[top.edge];
    if (!geometry_valid(k, r, c / 3, co / 3, x)) {
      ++result_.rejected_geometry;
      continue;
    }
    contract(top.edge, x);
    max_cost = std::max(max_cost, top.cost);
    ++result_.contractions;
    if (live_triangles_ * 2 < grid_built_at_) rebuild_grid();
    // Stale entries pile up; rebuild the heap from the live ones when they dominate.
    if (heap_.size() > 4 * live_edges_ + 1024) {
      std::vector<HeapEntry> live;
      live.reserve(live_edges_);
      while (!heap_.empty()) {
        const HeapEntry h = heap_.top();
        heap_.pop();
        if (edge_corner_[h.edge] >= 0 && edge_version_[h.edge] == h.version) live.push_back(h);
      }
      heap_ = decltype(heap_)(CheaperLast{}, std::move(live));
    }
  }
  if (live_vertices_ <= target) result_.stop_reason = "target";
  result_.max_cost_distance = std::sqrt(max_cost);
  result_.mesh = extract();
  result_.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (options_.certify_distance)
    result_.distance_bound = one_sided_distance(result_.mesh, input_, 0.05).upper;
  return result_;
}

}  // namespace

BoundingMeshResult bounding_mesh(const Mesh& input, const BoundingMeshOptions& options) {
  return Simplifier(input, options).run();
}

}  // namespace safehull
