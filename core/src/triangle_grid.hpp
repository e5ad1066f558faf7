// A uniform hash grid over the bounding boxes of a changing set of triangles, for the
// self-intersection check of a contraction. Internal to core.
//
// Triangles whose box spans more than kMaxCells cells live in one list that every query
// visits: a contraction point far out (a small part simplified towards a tetrahedron, with
// float32 vertices) made triangles spanning millions of cells, and one insert ran for minutes.
//
// The cells are a flat open-addressing table (linear probing, at most 3/4 full) rather than an
// unordered_map: a lookup is a multiply and a compare or two instead of a division and a node
// chase, and a cell whose list empties keeps its slot (no erase, no free) until the next reset,
// which the simplifier calls whenever the triangle count halves. Queries report the same
// triangles as before; only the order of a query over every occupied cell (a huge box) differs,
// and no caller depends on the order (the self-intersection check is a yes or no, wrap_shell's
// pairs are gathered per triangle and used as a set).
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <vector>
#ifdef __SSE2__
#include <emmintrin.h>
#endif

namespace safehull::detail {

class TriangleGrid {
 public:
  void reset(double cell_size, std::size_t expected_triangles) {
    cell_ = cell_size;
    inv_ = 1.0 / cell_size;
    large_.clear();
    // A cell holds several triangles (about 20 on the bumpy spheres): room for a cell per 6
    // triangles, at most three quarters full, before the table first grows.
    std::size_t size = 16;
    while (size < expected_triangles / 8) size *= 2;
    slots_.assign(size, Slot());
    shift_ = 64 - bits(size);
    lists_.clear();
    lists_.reserve(expected_triangles / 8);
  }
  double cell_size() const { return cell_; }

  void insert(int t, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
    if (cell_count(lo, hi) > kMaxCells) {
      large_.push_back(t);
      return;
    }
    for_cells(lo, hi, [&](std::uint64_t key) { cell(key).push_back(t); });
  }
  /// `lo`, `hi`: the box `t` was inserted with.
  void remove(int t, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
    if (cell_count(lo, hi) > kMaxCells) {
      for (std::size_t i = 0; i < large_.size(); ++i)
        if (large_[i] == t) {
          large_[i] = large_.back();
          large_.pop_back();
          break;
        }
      return;
    }
    for_cells(lo, hi, [&](std::uint64_t key) {
      std::vector<int>* v = find(key);
      if (!v) return;
      for (std::size_t i = 0; i < v->size(); ++i)
        if ((*v)[i] == t) {
          (*v)[i] = v->back();
          v->pop_back();
          break;
        }
    });
  }
  /// Whether two boxes overlap the same cells (a triangle moving from one to the other stays).
  bool same_cells(const Eigen::Vector3d& lo0, const Eigen::Vector3d& hi0,
                  const Eigen::Vector3d& lo1, const Eigen::Vector3d& hi1) const {
#ifdef __SSE2__
    // Twelve clamp_cell on packed pairs: asked for every triangle of each contraction's new fan,
    // the scalar form took a third of the grid's instructions.
    const __m128d inv = _mm_set1_pd(inv_);
    auto cells = [&](const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, __m128i* c) {
      c[0] = clamp_cells(_mm_mul_pd(_mm_loadu_pd(lo.data()), inv));
      c[1] = clamp_cells(_mm_mul_pd(_mm_set_pd(hi.x(), lo.z()), inv));
      c[2] = clamp_cells(_mm_mul_pd(_mm_loadu_pd(hi.data() + 1), inv));
    };
    __m128i c0[3], c1[3];
    cells(lo0, hi0, c0);
    cells(lo1, hi1, c1);
    const __m128i same =
        _mm_and_si128(_mm_and_si128(_mm_cmpeq_epi32(c0[0], c1[0]), _mm_cmpeq_epi32(c0[1], c1[1])),
                      _mm_cmpeq_epi32(c0[2], c1[2]));
    return _mm_movemask_epi8(same) == 0xffff;
#else
    for (int i = 0; i < 3; ++i)
      if (clamp_cell(lo0[i] * inv_) != clamp_cell(lo1[i] * inv_) ||
          clamp_cell(hi0[i] * inv_) != clamp_cell(hi1[i] * inv_))
        return false;
    return true;
#endif
  }
  /// Calls f(t) for every triangle registered in a cell the box overlaps (possibly repeatedly).
  template <class F>
  void query(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, F&& f) const {
    if (cell_count(lo, hi) > double(lists_.size())) {
      // A box over more cells than are occupied: every occupied cell instead.
      for (const std::vector<int>& list : lists_)
        for (int t : list) f(t);
    } else {
      for_cells(lo, hi, [&](std::uint64_t key) {
        if (const std::vector<int>* v = find(key))
          for (int t : *v) f(t);
      });
    }
    for (int t : large_) f(t);
  }

 private:
  static std::int64_t clamp_cell(double v) {
    // 21 bits a coordinate; far-away coordinates share border cells, which stays correct. Clamped
    // first, then floored by truncation (std::floor is a library call without SSE4.1).
    const double c = std::max(-1048575.0, std::min(1048575.0, v));
    const std::int64_t i = std::int64_t(c);
    return i - (double(i) > c);
  }
#ifdef __SSE2__
  // clamp_cell of both lanes, as 32-bit integers in lanes 0 and 1 (2 and 3 zero): the same
  // minimum, maximum (a NaN clamps to the top, as std::min gives it), truncation and correction.
  static __m128i clamp_cells(__m128d v) {
    const __m128d c = _mm_max_pd(_mm_min_pd(v, _mm_set1_pd(1048575.0)), _mm_set1_pd(-1048575.0));
    const __m128i i = _mm_cvttpd_epi32(c);
    const __m128i above = _mm_castpd_si128(_mm_cmpgt_pd(_mm_cvtepi32_pd(i), c));  // -1: above
    return _mm_add_epi32(i, _mm_move_epi64(_mm_shuffle_epi32(above, _MM_SHUFFLE(3, 2, 2, 0))));
  }
#endif
  static constexpr double kMaxCells = 64;
  // In double: 2^21 cells a side overflow a 64-bit product.
  double cell_count(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) const {
    double n = 1.0;
    for (int i = 0; i < 3; ++i)
      n *= double(clamp_cell(hi[i] * inv_) - clamp_cell(lo[i] * inv_) + 1);
    return n;
  }
  template <class F>
  void for_cells(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, F&& f) const {
    std::int64_t l[3], h[3];
    for (int i = 0; i < 3; ++i) l[i] = clamp_cell(lo[i] * inv_), h[i] = clamp_cell(hi[i] * inv_);
    for (std::int64_t x = l[0]; x <= h[0]; ++x)
      for (std::int64_t y = l[1]; y <= h[1]; ++y)
        for (std::int64_t z = l[2]; z <= h[2]; ++z)
          f((std::uint64_t(x + 1048576) << 42) | (std::uint64_t(y + 1048576) << 21) |
            std::uint64_t(z + 1048576));
  }

  // A cell's slot: its key (never 0: every coordinate is offset to at least 1) and its list's
  // index in lists_. 16 bytes: the table is mostly empty slots.
  struct Slot {
    std::uint64_t key = 0;
    std::uint32_t list = 0;
  };
  std::size_t home(std::uint64_t key) const {
    // Fibonacci hashing: the top bits of the product depend on every bit of the key.
    return std::size_t((key * 0x9e3779b97f4a7c15ull) >> shift_);
  }
  const std::vector<int>* find(std::uint64_t key) const {
    for (std::size_t i = home(key);; i = (i + 1) & (slots_.size() - 1)) {
      if (slots_[i].key == key) return &lists_[slots_[i].list];
      if (slots_[i].key == 0) return nullptr;
    }
  }
  std::vector<int>* find(std::uint64_t key) {
    return const_cast<std::vector<int>*>(static_cast<const TriangleGrid*>(this)->find(key));
  }
  // The cell's list, made (and the table grown) if absent.
  std::vector<int>& cell(std::uint64_t key) {
    std::size_t i = home(key);
    for (; slots_[i].key != 0; i = (i + 1) & (slots_.size() - 1))
      if (slots_[i].key == key) return lists_[slots_[i].list];
    if (4 * (lists_.size() + 1) > 3 * slots_.size()) {
      grow();
      return cell(key);
    }
    slots_[i] = {key, std::uint32_t(lists_.size())};
    return lists_.emplace_back();
  }
  void grow() {
    std::vector<Slot> old(2 * slots_.size());
    old.swap(slots_);
    shift_ = 64 - bits(slots_.size());
    for (const Slot& s : old) {
      if (s.key == 0) continue;
      std::size_t i = home(s.key);
      while (slots_[i].key != 0) i = (i + 1) & (slots_.size() - 1);
      slots_[i] = s;
    }
  }

  static int bits(std::size_t power_of_two) {
    int b = 0;
    while ((std::size_t(1) << b) < power_of_two) ++b;
    return b;
  }

  double cell_ = 1.0, inv_ = 1.0;
  int shift_ = 60;                                   // 64 - log2(slots_.size())
  std::vector<Slot> slots_ = std::vector<Slot>(16);  // a power of two, at most 3/4 occupied
  std::vector<std::vector<int>> lists_;              // a cell's triangles (possibly none left)
  std::vector<int> large_;                           // triangles over more than kMaxCells cells
};

}  // namespace safehull::detail
