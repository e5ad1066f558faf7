// Whether a contraction may be made: the link condition, the containment margin, no flipped or
// degenerate triangle, no self-intersection.
#include "bounding_mesh_simplifier.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace safehull::bounding_detail {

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

// A cheap exact answer for most pairs, as triangles_intersect would give it: the vertices of one
// triangle that the other does not share lie strictly on one side of the other's plane, so the two
// meet in shared vertices (or the shared edge) only. Nearly every pair tested shares a vertex (a
// neighbour at a ring vertex, or two new triangles at the contraction point), which sits on both
// planes and kept the plain side test from deciding; the full test took 70 calls a contraction.
// a_shared, b_shared: bit i set when vertex i of a (of b) is also the other's. Once apart is false,
// triangles_intersect's own quick rejection (the same side tests, reached only for valid
// triangles sharing at most one vertex) is false too: callers tell it to skip them.
// Always inlined: GCC made it a call once geometry_valid grew, and it runs ~50 times a check.
__attribute__((always_inline)) static inline bool apart_sharing(const detail::TriangleRef& a,
                                                                const detail::TriangleRef& b,
                                                                unsigned a_shared,
                                                                unsigned b_shared, double tol) {
  if (!a.valid || !b.valid) return false;
  // Every unshared vertex strictly on the same side. All three sides are computed and masked
  // rather than tested one by one: which vertex decides is unpredictable, and the branches of
  // the one-by-one test mispredicted more than the three dot products cost.
  auto one_side = [tol](const detail::TriangleRef& pl, const detail::TriangleRef& t,
                        unsigned shared) {
    const unsigned rest = 7u & ~shared;
    const double d0 = pl.n.dot(t.p[0]) - pl.d, d1 = pl.n.dot(t.p[1]) - pl.d,
                 d2 = pl.n.dot(t.p[2]) - pl.d;
#ifdef __SSE2__
    // The first two compared as a pair: two packed compares and mask moves for four scalar ones.
    const __m128d d01 = _mm_set_pd(d1, d0);
    const unsigned above =
        unsigned(_mm_movemask_pd(_mm_cmpgt_pd(d01, _mm_set1_pd(tol)))) | unsigned(d2 > tol) << 2;
    const unsigned below =
        unsigned(_mm_movemask_pd(_mm_cmplt_pd(d01, _mm_set1_pd(-tol)))) | unsigned(d2 < -tol) << 2;
#else
    const unsigned above = unsigned(d0 > tol) | unsigned(d1 > tol) << 1 | unsigned(d2 > tol) << 2;
    const unsigned below =
        unsigned(d0 < -tol) | unsigned(d1 < -tol) << 1 | unsigned(d2 < -tol) << 2;
#endif
    return (rest != 0) & (((above & rest) == rest) | ((below & rest) == rest));
  };
  return one_side(a, b, b_shared) || one_side(b, a, a_shared);
}

// Two new triangles (x, p, q) share x (vertex k, id 0) and otherwise only ring vertices, which
// are never k: the masks apart finds, from four comparisons instead of nine.
static bool fan_pair_apart(const detail::TriangleRef& a, const detail::TriangleRef& b, double tol) {
  const unsigned a1 = (a.id[1] == b.id[1]) | (a.id[1] == b.id[2]);
  const unsigned a2 = (a.id[2] == b.id[1]) | (a.id[2] == b.id[2]);
  const unsigned b1 = (b.id[1] == a.id[1]) | (b.id[1] == a.id[2]);
  const unsigned b2 = (b.id[2] == a.id[1]) | (b.id[2] == a.id[2]);
  return apart_sharing(a, b, 1u | a1 << 1 | a2 << 2, 1u | b1 << 1 | b2 << 2, tol);
}

// A new triangle (x, p, q), x at vertex k, against a triangle off the fans of k and r: every
// triangle holding k or r is on those fans (a closed manifold), so the other never holds k and
// only p and q can be shared: the masks apart would find, from six comparisons instead of nine.
#ifndef __SSE2__  // (with SSE2, geometry_valid finds the same masks from packed compares)
static bool apart_from_fan(const detail::TriangleRef& a, const detail::TriangleRef& b, double tol) {
  // The ids of b are distinct: each of p, q matches one of them at most.
  unsigned a_shared = 0, b_shared = 0;
  for (int i = 1; i < 3; ++i) {
    // Without branches: which vertex matches, if any, is unpredictable.
    const int v = a.id[i];
    const unsigned j =
        unsigned(v == b.id[0]) | unsigned(v == b.id[1]) << 1 | unsigned(v == b.id[2]) << 2;
    a_shared |= unsigned(j != 0) << i;
    b_shared |= j;
  }
  return apart_sharing(a, b, a_shared, b_shared, tol);
}
#endif

// The new fan's ring vertices numbered 0..n-1 in mark_ (as base + slot: link_condition's stamps
// lie below base), each once however many new triangles hold it. False when the ring has more
// than 63 vertices (the masks' width): the ids are compared then.
bool Simplifier::assign_slots(std::uint32_t& base) {
  if (mark_stamp_ > 0xffffff00u) {  // far from wrapping round, restart the stamps
    std::fill(mark_.begin(), mark_.end(), 0u);
    mark_stamp_ = 0;
  }
  base = mark_stamp_ + 1;
  unsigned n = 0;
  bool fits = true;
  auto slot = [&](int v) {
    const unsigned s = mark_[v] - base;
    if (s < n) return std::uint8_t(s);
    if (n == kNoSlot) {
      fits = false;
      return std::uint8_t(0);
    }
    mark_[v] = base + n;
    return std::uint8_t(n++);
  };
  scratch_new_.clear();
  for (int c : scratch_triangles_) {
    NewTriangle& t = scratch_new_.emplace_back();
    t.p = slot(vertex(next_corner(c)));
    t.q = slot(vertex(prev_corner(c)));
    t.ring = std::uint64_t(1) << t.p | std::uint64_t(1) << t.q;
  }
  mark_stamp_ = base + n;  // above every slot given
  return fits;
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
    // A sliver's computed normal says nothing about which way it faces (the fork's top face held
    // one whose normal was nearly horizontal, and a contraction in the relaxed order swelled it
    // into a flap facing down, 0.56% of the diagonal off the input). Judge the new triangle
    // against the one across its ring edge instead: it may not fold back onto it. Only in the
    // relaxed order for now: no strict result is known to need it, and in the strict order it
    // changed the Robotiq 2F-85 visual base at 0.5% slightly for the worse (0.202 -> 0.212 on
    // one part) and, through it, that base's decomposition at 64/64 (1.25% -> 1.76%).
    if (slack_ != 1.0 && old_len < 1e-4 * (p - m).norm() * (q - m).norm()) {
      const int o = opposite_[c];
      const Vec3& a = position_[vertex(o)];
      const Vec3 n_across =
          (position_[vertex(next_corner(o))] - a).cross(position_[vertex(prev_corner(o))] - a);
      if (!(n_new.dot(n_across) > 0)) return false;
    }
    lo = lo.cwiseMin(p).cwiseMin(q);
    hi = hi.cwiseMax(p).cwiseMax(q);
  }
  std::uint32_t base;
  const bool slots = assign_slots(base);

  // No new triangle may cross the rest of the mesh (or another new triangle folded onto it).
  const Vec3 pad = Vec3::Constant(tolerance_);
  const Vec3 fan_lo = lo - pad, fan_hi = hi + pad;
  scratch_boxes_.clear();  // candidate triangles whose box meets the new fan's box
#ifdef __SSE2__
  const __m128d fan_lo_xy = _mm_loadu_pd(fan_lo.data()), fan_lo_z = _mm_load_sd(fan_lo.data() + 2);
  const __m128d fan_hi_xy = _mm_loadu_pd(fan_hi.data()), fan_hi_z = _mm_load_sd(fan_hi.data() + 2);
#else
  const detail::BoxQuery fan(fan_lo, fan_hi);
#endif
  // Always inlined: a call for each of the ~125 grid entries visited cost more than the test.
  grid_.query(
      fan_lo - origin_, fan_hi - origin_, [&](int t) __attribute__((always_inline)) {
        if (triangle_mark_[t] == triangle_stamp_) return;
        triangle_mark_[t] = triangle_stamp_;
        // Most candidates miss the fan's box: test it before copying anything.
        const int* tv = &corner_vertex_[3 * t];
        const Vec3 &p0 = position_[tv[0]], &p1 = position_[tv[1]], &p2 = position_[tv[2]];
#ifdef __SSE2__
        // The box and its test on packed pairs (x, y) and z: about half the instructions of
        // Eigen's component-wise minima and BoxQuery's stored form, for ~90 triangles a check.
        // (Minima may differ from std::min's in the sign of a zero, which no compare sees.)
        const __m128d xy0 = _mm_loadu_pd(p0.data()), xy1 = _mm_loadu_pd(p1.data()),
                      xy2 = _mm_loadu_pd(p2.data());
        const __m128d z0 = _mm_load_sd(p0.data() + 2), z1 = _mm_load_sd(p1.data() + 2),
                      z2 = _mm_load_sd(p2.data() + 2);
        const __m128d lo_xy = _mm_min_pd(_mm_min_pd(xy0, xy1), xy2);
        const __m128d hi_xy = _mm_max_pd(_mm_max_pd(xy0, xy1), xy2);
        const __m128d lo_z = _mm_min_sd(_mm_min_sd(z0, z1), z2);
        const __m128d hi_z = _mm_max_sd(_mm_max_sd(z0, z1), z2);
        const __m128d apart_xy =
            _mm_or_pd(_mm_cmpgt_pd(lo_xy, fan_hi_xy), _mm_cmplt_pd(hi_xy, fan_lo_xy));
        const __m128d apart_z =
            _mm_or_pd(_mm_cmpgt_sd(lo_z, fan_hi_z), _mm_cmplt_sd(hi_z, fan_lo_z));
        if (_mm_movemask_pd(apart_xy) | (_mm_movemask_pd(apart_z) & 1)) return;
        // Stored as BoxQuery::store writes it: lo, then -hi.
        CandidateBox& box = scratch_boxes_.emplace_back();
        const __m128d minus = _mm_set1_pd(-0.0);
        _mm_storeu_pd(box.box, lo_xy);
        _mm_store_sd(box.box + 2, lo_z);
        _mm_storeu_pd(box.box + 3, _mm_xor_pd(hi_xy, minus));
        _mm_store_sd(box.box + 5, _mm_xor_pd(hi_z, minus));
#else
        const Vec3 tlo = p0.cwiseMin(p1).cwiseMin(p2), thi = p0.cwiseMax(p1).cwiseMax(p2);
        double stored[6];
        detail::BoxQuery::store(tlo, thi, stored);
        if (!fan.meets(stored)) return;
        CandidateBox& box = scratch_boxes_.emplace_back();
        std::copy(stored, stored + 6, box.box);
#endif
        box.ref.p[0] = p0, box.ref.p[1] = p1, box.ref.p[2] = p2;
        for (int i = 0; i < 3; ++i) box.ref.id[i] = tv[i];
#ifdef __SSE2__
        box.ids = _mm_set_epi32(-1, tv[2], tv[1], tv[0]);  // no vertex is -1
#endif
        // Now rather than on its first overlap with a new triangle: nearly every candidate has one,
        // and the test whether the plane was made mispredicted often.
        detail::set_plane(box.ref);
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
  // Each new triangle against the candidates whose box meets its own, listed without a branch
  // a candidate (about one in three meets it, at no predictable place), then tested.
  std::vector<int>& near = scratch_near_;
  near.resize(scratch_boxes_.size());
  for (const detail::TriangleRef& a : scratch_refs_) {
    const Vec3 alo = a.p[0].cwiseMin(a.p[1]).cwiseMin(a.p[2]) - pad;
    const Vec3 ahi = a.p[0].cwiseMax(a.p[1]).cwiseMax(a.p[2]) + pad;
    const detail::BoxQuery query(alo, ahi);
    std::size_t count = 0;
    for (std::size_t i = 0; i < scratch_boxes_.size(); ++i) {
      near[count] = int(i);
      count += query.meets(scratch_boxes_[i].box);
    }
#ifdef __SSE2__
    const __m128i vp = _mm_set1_epi32(a.id[1]), vq = _mm_set1_epi32(a.id[2]);
#endif
    for (std::size_t i = 0; i < count; ++i) {
      const CandidateBox& box = scratch_boxes_[std::size_t(near[i])];
      const detail::TriangleRef& b = box.ref;
#ifdef __SSE2__
      // apart_from_fan's masks from two packed compares of p and q with b's ids.
      const unsigned at_p =
          unsigned(_mm_movemask_ps(_mm_castsi128_ps(_mm_cmpeq_epi32(box.ids, vp))));
      const unsigned at_q =
          unsigned(_mm_movemask_ps(_mm_castsi128_ps(_mm_cmpeq_epi32(box.ids, vq))));
      const unsigned a_shared = unsigned(at_p != 0) << 1 | unsigned(at_q != 0) << 2;
      if (apart_sharing(a, b, a_shared, at_p | at_q, tolerance_)) continue;
#else
      if (apart_from_fan(a, b, tolerance_)) continue;
#endif
      if (detail::triangles_intersect(a, b, tolerance_, true)) return false;
    }
  }
  const std::size_t nt = scratch_refs_.size();
  // New triangles against each other: they share x, so only folds between neighbours matter.
  // With the slots, the side of each ring vertex to each new triangle's plane is computed once
  // (the same expression as apart's), not once for every pair holding it, and each pair's
  // verdict is fan_pair_apart's from bit masks. That needs every plane (an invalid triangle is
  // never apart) and every ring vertex to be some new triangle's p (so it is, on a simple ring).
  bool table = slots;
  std::uint64_t ring = 0, as_p = 0;
  for (std::size_t i = 0; i < nt; ++i) {
    table &= scratch_refs_[i].valid;
    ring |= scratch_new_[i].ring;
    as_p |= std::uint64_t(1) << scratch_new_[i].p;
  }
  if (!table || as_p != ring) {
    for (std::size_t i = 0; i < nt; ++i)
      for (std::size_t j = i + 1; j < nt; ++j)
        if (!fan_pair_apart(scratch_refs_[i], scratch_refs_[j], tolerance_) &&
            detail::triangles_intersect(scratch_refs_[i], scratch_refs_[j], tolerance_, true))
          return false;
    return true;
  }
  for (std::size_t i = 0; i < nt; ++i) {
    const detail::TriangleRef& a = scratch_refs_[i];
    NewTriangle& na = scratch_new_[i];
    na.above = na.below = 0;
    for (std::size_t j = 0; j < nt; ++j) {
      const double d = a.n.dot(scratch_refs_[j].p[1]) - a.d;
      na.above |= std::uint64_t(d > tolerance_) << scratch_new_[j].p;
      na.below |= std::uint64_t(d < -tolerance_) << scratch_new_[j].p;
    }
  }
  // fan_pair_apart's one_side: the other's ring vertices off this one's, all strictly on one side.
  auto one_side = [](const NewTriangle& pl, std::uint64_t rest) {
    return (rest != 0) & (((pl.above & rest) == rest) | ((pl.below & rest) == rest));
  };
  for (std::size_t i = 0; i < nt; ++i)
    for (std::size_t j = i + 1; j < nt; ++j) {
      const NewTriangle &na = scratch_new_[i], &nb = scratch_new_[j];
      if (one_side(na, nb.ring & ~na.ring) || one_side(nb, na.ring & ~nb.ring)) continue;
      if (detail::triangles_intersect(scratch_refs_[i], scratch_refs_[j], tolerance_, true))
        return false;
    }
  return true;
}

}  // namespace safehull::bounding_detail
