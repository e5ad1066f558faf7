// Evaluating an edge: its exact contraction point and cost, and the lower bounds that let most
// edges wait in the heap unsolved.
#include "bounding_mesh_simplifier.hpp"

#include <Eigen/Dense>
#include <algorithm>

namespace safehull::bounding_detail {

// The objective minimised for an edge: f(x) = q(x) + mu |x - mid|^2 = x^T G x - 2 g^T x + const.
// Rank-deficient quadrics (flat regions, cylinders) have a line or plane of minimisers; the tiny
// pull towards the edge midpoint picks the one nearest the edge and makes the problem strictly
// convex, changing the cost by a negligible amount. The cost, and the heap order, is q at the
// minimiser (ordering by f measurably changes which contractions win on curved input).
void Simplifier::objective(int edge, Eigen::Matrix3d& G, Vec3& g, Quadric& q) const {
  const int c = edge_corner_[edge];
  const int u = vertex(next_corner(c)), w = vertex(prev_corner(c));
  q = contraction_quadric(edge, u, w);
  G = q.A();
  const double mu = detail::kMidpointPull * std::max(G.trace(), 1e-300);
  const Vec3 mid = 0.5 * (position_[u] + position_[w]) - origin_;
  G.diagonal().array() += mu;
  g = q.b() + mu * mid;
}

// q at the unconstrained minimiser x0 of f, as the nearest float below: a lower bound of the
// constrained cost q(x*) for any constraint set, up to the pull (f(x0) <= f(x*) gives
// q(x0) <= q(x*) + mu |x* - mid|^2, some 1e-5 of the quadric's scale). A bound that is slightly off
// only reorders near-ties; the promise never depends on the order.
float Simplifier::unconstrained_bound(int edge) const {
  Eigen::Matrix3d G;
  Vec3 g;
  Quadric q;
  objective(edge, G, g, q);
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
  relaxation_.edge = -1;
  subset_.clear();
  int ids[5], n = 0;
  auto add = [&](int t) {
    if (t < 0 || !alive(t)) return;
    for (int j = 0; j < n; ++j)
      if (ids[j] == t) return;
    const int* tv = &corner_vertex_[3 * t];
    if (tv[0] != u && tv[1] != u && tv[2] != u && tv[0] != w && tv[1] != w && tv[2] != w) return;
    const HalfSpace h = plane(t);
    if (h.c.x() == 0 && h.c.y() == 0 && h.c.z() == 0) return;
    ids[n++] = t;
    subset_.push_back(h);
  };
  for (int j = 0; j < 3; ++j) add(edge_[edge].active[j]);
  // Those planes were active together: the minimiser's first guess.
  int start[3] = {-1, -1, -1};
  for (int j = 0; j < n; ++j) start[j] = j;
  add(c / 3);
  add(opposite_[c] / 3);
  if (n == 0) return edge_[edge].floor;
  Relaxation& rx = relaxation_;
  objective(edge, rx.G, rx.g, rx.q);
  const detail::MinimizerResult m = detail::minimize_constrained(rx.G, rx.g, subset_, start);
  if (!m.feasible || !m.x.allFinite()) return edge_[edge].floor;
  rx.edge = edge;
  rx.x = m.x;
  for (int j = 0; j < 3; ++j) rx.active[j] = m.active[j] >= 0 ? ids[m.active[j]] : -1;
  const double bound = rx.q(m.x);
  if (!(bound > 0)) return edge_[edge].floor;
  return std::max(edge_[edge].floor, detail::key_below(bound));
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

  Candidate cand;
  Vec3 x;
  Quadric q;
  const Relaxation& rx = relaxation_;
  if (rx.edge == edge && detail::satisfies_all(constraints_, rx.x)) {
    // A relaxation's optimum that meets every constraint is the problem's (unique) optimum.
    x = rx.x;
    q = rx.q;
    cand.feasible = true;
    for (int j = 0; j < 3; ++j) cand.active[j] = rx.active[j];
  } else {
    Eigen::Matrix3d G;
    Vec3 g;
    if (rx.edge == edge)
      G = rx.G, g = rx.g, q = rx.q;
    else
      objective(edge, G, g, q);
    // First guess: the planes active in the relaxation, else at the last solve.
    const int* guess = rx.edge == edge ? rx.active : edge_[edge].active.data();
    int start[3] = {-1, -1, -1};
    for (int j = 0; j < 3; ++j)
      for (std::size_t i = 0; guess[j] >= 0 && i < constraint_triangles_.size(); ++i)
        if (constraint_triangles_[i] == guess[j]) start[j] = int(i);
    const detail::MinimizerResult m = detail::minimize_constrained(G, g, constraints_, start);
    x = m.x;
    cand.feasible = m.feasible && m.x.allFinite();
    for (int j = 0; j < 3; ++j)
      cand.active[j] = m.active[j] >= 0 ? constraint_triangles_[m.active[j]] : -1;
  }
  cand.x = x + origin_;
  if (options_.float_vertices) {
    for (int i = 0; i < 3; ++i) {
      volatile float f = static_cast<float>(cand.x[i]);  // volatile: see float_rounding.cpp
      cand.x[i] = static_cast<double>(f);
    }
  }
  cand.cost = std::max(0.0, q(x));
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
  edge_[edge].active = {cand.active[0], cand.active[1], cand.active[2]};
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
// (the KKT conditions involve active constraints only) and keeps its entry. If the heap holds its
// subset bound and none of the planes that bound used changed (the triangles active at its last
// solve, its own two), the bound still relaxes the new problem and stays too: resetting it to the
// unconstrained bound sent such edges back to the top for another subset solve, a third of them.
// Otherwise it waits in the heap with a fresh subset bound and is solved only when that reaches
// the top, so contractions still happen in the order of exact costs. (The old cost bounds f, not q,
// when the active planes survive, and that is rare: the planes next to a contraction are the
// ones active.)
void Simplifier::dirty(int edge, std::uint32_t changed_stamp) {
  std::uint8_t& flags = edge_flags_[edge];
  // Already waiting with its floor (flags 0 are set with it), or refused and out of the heap:
  // only the re-entry is left. Neither its active triangles nor its heap slot (anywhere in
  // memory) need be fetched.
  if (flags == 0) {
    if (!heap_.contains(edge)) heap_.set(edge, waiting_key(edge_[edge].floor));
    return;
  }
  auto changed = [&](int t) {
    return t >= 0 && (triangle_mark_[t] == kDeadTriangle || triangle_mark_[t] == changed_stamp);
  };
  const std::array<int, 3>& active = edge_[edge].active;
  const bool active_changed = changed(active[0]) || changed(active[1]) || changed(active[2]);
  if (!active_changed) {
    if ((flags & kExact) && satisfies_changed(edge)) {
      ++result_.kept_optimal;
      return;
    }
    const int c = edge_corner_[edge];
    if ((flags & kRefined) && !(flags & kExact) && !changed(c / 3) && !changed(opposite_[c] / 3))
      return;
  }
  // Its subset bound at once, with the new planes: nearly every edge reset here came back to the
  // top with its floor (2-20 times too low) for that bound, from memory gone cold by then, and
  // most went back down. (Not so for the edges at the contraction point, nor at the start: most
  // of those change again before their floor reaches the top.)
  flags = kRefined;
  heap_.set(edge, subset_bound(edge));  // unscaled: see waiting_key
}

}  // namespace safehull::bounding_detail
