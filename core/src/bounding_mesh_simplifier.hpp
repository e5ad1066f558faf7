// The bounding mesh's simplifier (private to core): the corner-table mesh, the quadrics, the edge
// heap and the steps of one contraction, split over bounding_mesh*.cpp: building
// (bounding_mesh_build.cpp), evaluating edges (bounding_mesh_evaluate.cpp), checking a
// contraction (bounding_mesh_validity.cpp), contracting and the main loop (bounding_mesh.cpp).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <cstdint>
#include <utility>
#include <vector>

#include "constrained_minimizer.hpp"
#include "edge_heap.hpp"
#include "quadric.hpp"
#include "safehull/bounding_mesh.hpp"
#include "triangle_grid.hpp"
#include "triangle_tests.hpp"

namespace safehull::bounding_detail {

using detail::EdgeHeap;
using detail::HalfSpace;
using detail::PackedQuadric;
using detail::Quadric;

// These run in every fan walk. Corners are never negative (nor near 2^31); n is a multiple of 3
// exactly when n * (1/3 mod 2^32) <= (2^32 - 1) / 3, a multiply and a compare instead of a
// remainder, and c % 3 == 2 is (c + 1) % 3 == 0.
inline bool multiple_of_3(unsigned n) {
  return n * 0xaaaaaaabu <= 0x55555555u;
}
inline int next_corner(int c) {
  return multiple_of_3(unsigned(c) + 1u) ? c - 2 : c + 1;
}
inline int prev_corner(int c) {
  return multiple_of_3(unsigned(c)) ? c + 2 : c - 1;
}

struct Candidate {
  bool feasible = false;
  Vec3 x;                        // absolute position
  double cost;                   // the minimised objective (quadric plus midpoint pull) at x
  int active[3] = {-1, -1, -1};  // triangles whose planes hold x
};

// Per-edge flags of the last exact evaluation.
enum : std::uint8_t {
  kHasPoint = 1,  // edge_point_ and edge_[].active hold the last feasible optimum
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
  void objective(int edge, Eigen::Matrix3d& G, Vec3& g, Quadric& q) const;
  float unconstrained_bound(int edge) const;
  float subset_bound(int edge);
  void solve(int edge);
  void dirty(int edge, std::uint32_t changed_stamp);
  bool satisfies_changed(int edge) const;  // against the planes of changed_triangles_
  bool link_condition(int k, int r, int a, int b);
  bool geometry_valid(int k, int r, int t0, int t1, const Vec3& x);
  void contract(int edge, const Vec3& x, const Quadric& q);
  void rebuild_grid();
  void tri_box(int t, Vec3& lo, Vec3& hi) const;
  HalfSpace plane(int t) const;
  HalfSpace compute_plane(int t) const;
  // A triangle's plane changes only when a contraction moves its corner to k: then it is on k's
  // fan. (t0 and t1 are gone and never asked for again.)
  void forget_planes_around(int k) {
    for_corners_around(k, [&](int c) {
      PlaneEntry& entry = plane_cache_[unsigned(c / 3) & plane_mask_];
      if (entry.t == c / 3) entry.t = -1;
    });
  }
  Mesh extract() const;
  int vertex(int c) const { return corner_vertex_[c]; }
  // Packed quadrics are anchored at their vertex, or their edge's midpoint (see PackedQuadric),
  // and re-anchored whenever a contraction moves that point.
  Vec3 vertex_anchor(int v) const { return position_[v] - origin_; }
  Vec3 edge_anchor(int e) const {
    const int c = edge_corner_[e];
    return 0.5 * (position_[vertex(next_corner(c))] + position_[vertex(prev_corner(c))]) - origin_;
  }
  // Unpacked through a small cache: the edges a contraction re-evaluates share their ends (k's
  // fan, the 2-ring around each ring vertex), and an unpack is a third of an objective. The
  // values are those unpack gives; an entry goes when its vertex's quadric or position changes
  // (forget_vertex, at k and r of each contraction).
  Quadric vertex_quadric(int v) const {
    VertexQuadricEntry& e = vertex_quadric_cache_[unsigned(v) & vertex_quadric_mask_];
    if (e.v != v) {
      e.v = v;
      e.q = vertex_quadric_[v].unpack(vertex_anchor(v), diagonal_);
    }
    return e.q;
  }
  // The heap key of an edge known only by its floor (unconstrained_bound): the floor itself in
  // the strict order, else the floor times (1 + order_slack), rounded down (see
  // BoundingMeshOptions::order_slack). An exact cost at the top then costs at most that factor
  // more than any such edge's floor. A subset bound is its own key in either order: it is close
  // to the cost, so scaling it let through contractions up to (1 + order_slack) times dearer
  // than the cheapest one (bunny inner at 400 vertices, slack 4: 1.66% of the diagonal against
  // 1.29% strict; with subset bounds unscaled 1.11%).
  float waiting_key(float bound) const {
    return slack_ == 1.0 ? bound : detail::key_below(double(bound) * slack_);
  }
  void forget_vertex(int v) { vertex_quadric_cache_[unsigned(v) & vertex_quadric_mask_].v = -1; }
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
  double slack_ = 1.0;      // 1 + order_slack
  double margin_ = 0.0;     // required clearance of x above every plane
  double tolerance_ = 0.0;  // lengths below this count as zero in the intersection test

  std::vector<Vec3> position_;
  std::vector<int> input_triangle_;  // input index of each triangle (internal order, see build)
  std::vector<int> corner_vertex_, opposite_, corner_edge_;
  std::vector<int> vertex_corner_;
  // In float (see PackedQuadric): the edge quadrics alone took a third of the working set.
  std::vector<PackedQuadric> vertex_quadric_, edge_quadric_;
  struct VertexQuadricEntry {
    int v = -1;
    Quadric q;
  };
  // mutable: a cache of values vertex_quadric computes anyway (see there). Sized by build
  // (size_caches): a power of two, mask = size - 1.
  mutable std::vector<VertexQuadricEntry> vertex_quadric_cache_ =
      std::vector<VertexQuadricEntry>(1);
  unsigned vertex_quadric_mask_ = 0;
  struct PlaneEntry {
    int t = -1;
    HalfSpace h;
  };
  mutable std::vector<PlaneEntry> plane_cache_ = std::vector<PlaneEntry>(1);  // see plane()
  unsigned plane_mask_ = 0;
  void size_caches(std::size_t vertices, std::size_t triangles);
  std::vector<int> edge_corner_;
  // The last evaluation of each edge: its contraction point and the triangles active there, so
  // that an edge whose constraints changed only in inactive planes keeps its (still optimal) point.
  std::vector<Vec3> edge_point_;
  // What dirty() reads of a 2-ring edge once its flags say it must look further, side by side:
  // one cache line an edge rather than one an array, and 16 bytes, so never two lines.
  struct EdgeState {
    // Unconstrained minimum of the edge's current objective, rounded down to a float: still a
    // lower bound, in half the memory.
    float floor = 0.0f;
    std::array<int, 3> active = {-1, -1, -1};
  };
  std::vector<EdgeState> edge_;
  std::vector<std::uint8_t> edge_flags_;  // apart: every 2-ring edge reads them, 64 a line
  std::vector<std::uint32_t> mark_;       // per vertex, for the link condition
  std::uint32_t mark_stamp_ = 0;
  // Per triangle: a stamp, or kDeadTriangle once contracted away (the stamps, two a contraction,
  // never reach it). Liveness and the stamp are tested together, so they share the load.
  std::vector<std::uint32_t> triangle_mark_;
  std::uint32_t triangle_stamp_ = 0;
  static constexpr std::uint32_t kDeadTriangle = 0xffffffffu;
  bool alive(int t) const { return triangle_mark_[t] != kDeadTriangle; }
  EdgeHeap heap_;
  std::size_t live_vertices_ = 0, live_triangles_ = 0, live_edges_ = 0;
  std::size_t grid_built_at_ = 0;
  detail::TriangleGrid grid_;
  std::vector<HalfSpace> constraints_, subset_;  // scratch
  // The relaxation subset_bound solved last (edge -1: none, or a contraction came since), for
  // the exact solve that often follows once the edge is back at the top: its objective, and its
  // optimum, which is the exact one when it satisfies every constraint.
  struct Relaxation {
    int edge = -1;
    Eigen::Matrix3d G;
    Vec3 g;
    Quadric q;
    Vec3 x;
    int active[3];  // triangles
  };
  Relaxation relaxation_;
  std::vector<int> constraint_triangles_;
  std::vector<int> scratch_edges_, scratch_triangles_;
  std::vector<int> fan_u_, fan_w_, scratch_back_u_, scratch_back_w_;
  struct CandidateBox {
    double box[6];            // as detail::BoxQuery::store writes it
    detail::TriangleRef ref;  // with its plane
#ifdef __SSE2__
    __m128i ids;  // ref.id and -1, for packed compares
#endif
  };
  // The new fan's ring vertices get slots 0..62 (assign_slots), so that the side of each to each
  // new triangle's plane is tabled once, and the new triangles' pairs tested on bit masks.
  static constexpr int kNoSlot = 63;
  struct NewTriangle {
    std::uint8_t p, q;           // the slots of its ring vertices (ref.id[1], ref.id[2])
    std::uint64_t ring;          // their bits
    std::uint64_t above, below;  // the ring vertices strictly above, below its plane
  };
  std::vector<NewTriangle> scratch_new_;
  bool assign_slots(std::uint32_t& base);
  std::vector<CandidateBox> scratch_boxes_;
  std::vector<int> scratch_near_;  // the candidates near one new triangle
  struct OldBox {
    int t;
    Vec3 lo, hi;
  };
  std::vector<OldBox> old_boxes_;                      // k's and r's fans before a contraction
  std::vector<int> changed_triangles_;                 // k's fan after a contraction
  std::vector<HalfSpace> changed_planes_;              // and their planes
  std::vector<std::pair<int, Quadric>> fan_quadrics_;  // unpacked around a contraction
  std::vector<detail::TriangleRef> scratch_refs_;
  BoundingMeshResult result_;
};

// The constraint of triangle t: x on the chosen side of its plane with the clearance margin_, in
// centred coordinates (a zero-area triangle gets c = 0: it bounds no volume, its tetrahedron is
// flat). Computed when needed rather than kept per triangle: the three corners are loaded by
// the fan walk anyway, and 32 bytes a triangle were a tenth of the working set.
inline HalfSpace Simplifier::plane(int t) const {
  // Through a small cache: the planes around a contraction are asked for again and again (the
  // 2-ring's subset bounds, the solves that follow). The values are those computed below; an
  // entry goes when its triangle changes (forget_planes_around, at each contraction).
  PlaneEntry& entry = plane_cache_[unsigned(t) & plane_mask_];
  if (entry.t != t) {
    entry.t = t;
    entry.h = compute_plane(t);
  }
  return entry.h;
}

inline HalfSpace Simplifier::compute_plane(int t) const {
  const Vec3& a = position_[corner_vertex_[3 * t]];
  Vec3 n =
      (position_[corner_vertex_[3 * t + 1]] - a).cross(position_[corner_vertex_[3 * t + 2]] - a);
  const double len = n.norm();
  if (!(len > 0)) return {Vec3::Zero(), 0.0};
  n *= sign_ / len;
  return {n, n.dot(a - origin_) + margin_};
}

inline void Simplifier::tri_box(int t, Vec3& lo, Vec3& hi) const {
  const Vec3& a = position_[corner_vertex_[3 * t]];
  const Vec3& b = position_[corner_vertex_[3 * t + 1]];
  const Vec3& c = position_[corner_vertex_[3 * t + 2]];
  lo = a.cwiseMin(b).cwiseMin(c) - origin_ - Vec3::Constant(tolerance_);
  hi = a.cwiseMax(b).cwiseMax(c) - origin_ + Vec3::Constant(tolerance_);
}

}  // namespace safehull::bounding_detail
