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
#include <algorithm>
#include <chrono>
#include <cmath>

#include "bounding_mesh_simplifier.hpp"
#include "safehull/distance.hpp"
#include "safehull/error.hpp"

namespace safehull {
namespace bounding_detail {

// q: the edge's contraction_quadric, as run computed it for the cost (Q(k) + Q(r) and Q(u) + Q(w)
// are the same sum, bit for bit: no need to compute it again).
void Simplifier::contract(int edge, const Vec3& x, const Quadric& q) {
  const int c = edge_corner_[edge];
  const int co = opposite_[c];
  const int u = vertex(next_corner(c)), w = vertex(prev_corner(c));
  const int k = std::min(u, w), r = std::max(u, w);  // keep the lower index: deterministic
  const int t0 = c / 3, t1 = co / 3;
  relaxation_.edge = -1;  // its planes and objective are about to change

  // The removed triangles leave the grid; the others remember their old boxes, and move in the
  // grid only if the new box covers other cells (mostly it does not: cells are twice the mean
  // triangle's size).
  old_boxes_.clear();
  for (int v : {k, r})
    for_corners_around(v, [&](int cv) {
      const int t = cv / 3;
      Vec3 lo, hi;
      tri_box(t, lo, hi);
      if (t == t0 || t == t1) {
        if (v == k) grid_.remove(t, lo, hi);
      } else {
        old_boxes_.push_back({t, lo, hi});
      }
    });

  std::vector<int>& r_corners = scratch_triangles_;
  r_corners.clear();
  for_corners_around(r, [&](int cr) { r_corners.push_back(cr); });

  vertex_quadric_[k] = PackedQuadric::pack(q, x - origin_, diagonal_);
  // Every edge around k or r gets a new end point, so a new anchor: unpack them while the old
  // anchors are known, repack them once the fan is relinked. (Not the contracted edge, met from
  // both ends: it goes.)
  fan_quadrics_.clear();
  for (int v : {k, r})
    for_corners_around(v, [&](int cc) {
      const int e = corner_edge_[prev_corner(cc)];
      if (e != edge) fan_quadrics_.emplace_back(e, edge_quadric(e));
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
    triangle_mark_[t] = kDeadTriangle;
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
  forget_vertex(k);  // a new quadric and position (r is gone)
  forget_vertex(r);
  forget_planes_around(k);
  for_corners_around(k, [&](int cc) {
    const int e = corner_edge_[prev_corner(cc)];
    edge_quadric_[e] = PackedQuadric::pack(*find_fan_quadric(e), edge_anchor(e), diagonal_);
  });

  for_corners_around(k, [&](int cc) {
    const int t = cc / 3;
    Vec3 lo, hi;
    tri_box(t, lo, hi);
    for (const OldBox& b : old_boxes_)
      if (b.t == t) {
        if (!grid_.same_cells(b.lo, b.hi, lo, hi)) {
          grid_.remove(t, b.lo, b.hi);
          grid_.insert(t, lo, hi);
        }
        break;
      }
  });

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
    edge_[e].floor = unconstrained_bound(e);
    heap_.set(e, waiting_key(edge_[e].floor));
  }
  // Each 2-ring edge once: an edge between two ring vertices is met from the first walked.
  const std::uint32_t walked = ++mark_stamp_;
  for_corners_around(k, [&](int cc) {
    const int v = vertex(next_corner(cc));
    for_corners_around(v, [&](int cv) {
      const int w = vertex(next_corner(cv));  // the edge (v, w) is opposite prev_corner(cv)
      if (w != k && mark_[w] != walked) dirty(corner_edge_[prev_corner(cv)], changed_stamp);
    });
    mark_[v] = walked;
  });
}

Mesh Simplifier::extract() const {
  Mesh out;
  std::vector<int> remap(position_.size(), -1);
  for (std::size_t v = 0; v < position_.size(); ++v)
    if (vertex_corner_[v] >= 0) {
      remap[v] = int(out.vertices.size());
      out.vertices.push_back(position_[v]);
    }
  for (std::size_t t = 0; t < triangle_mark_.size(); ++t)
    if (alive(int(t)))
      out.triangles.push_back({remap[corner_vertex_[3 * t]], remap[corner_vertex_[3 * t + 1]],
                               remap[corner_vertex_[3 * t + 2]]});
  return out;
}

BoundingMeshResult Simplifier::run() {
  const auto start = std::chrono::steady_clock::now();
  sign_ = options_.side == Side::outer ? 1.0 : -1.0;
  if (!(options_.order_slack >= 0.0 && options_.order_slack < 1e6))
    throw Error("", "bounding mesh: order_slack must be finite and non-negative");
  slack_ = 1.0 + options_.order_slack;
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
    edge_[e].floor = unconstrained_bound(int(e));
    heap_.set(int(e), waiting_key(edge_[e].floor));
  }
  result_.stop_reason = "no valid contraction";
  double max_cost = 0.0;
  bool over_epsilon = false;  // an edge left the heap for costing more than epsilon^2
  while (live_vertices_ > target) {
    if (heap_.empty()) {
      if (over_epsilon) result_.stop_reason = "epsilon";
      break;
    }
    const int edge = heap_.top();
    const double cost = heap_.top_key();  // exact costs are rounded up: epsilon is kept
    // Every key above epsilon^2 (1 + order_slack): no edge costs epsilon^2 or less (an exact cost
    // or a subset bound is its key, an unconstrained bound at least its key / (1 + order_slack)).
    if (cost > epsilon2 * slack_) {
      result_.stop_reason = "epsilon";
      break;
    }
    if ((edge_flags_[edge] & kExact) && cost > epsilon2) {
      // Only in the relaxed order: edges waiting with lower keys may still cost less than
      // epsilon^2. This one leaves the heap like a refused edge; its next change brings it back.
      over_epsilon = true;
      edge_flags_[edge] &= std::uint8_t(~kExact);
      heap_.remove(edge);
      continue;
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
    contract(edge, x, q);
    ++result_.contractions;
    if (options_.record_costs) result_.cost_history.push_back(max_cost);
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

}  // namespace bounding_detail

BoundingMeshResult bounding_mesh(const Mesh& input, const BoundingMeshOptions& options) {
  return bounding_detail::Simplifier(input, options).run();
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
