// A uniform hash grid over the bounding boxes of a changing set of triangles, for the
// self-intersection check of a contraction. Internal to core.
//
// Triangles whose box spans more than kMaxCells cells live in one list that every query
// visits: a contraction point far out (a small part simplified towards a tetrahedron, with
// float32 vertices) made triangles spanning millions of cells, and one insert ran for minutes.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <unordered_map>
#include <vector>

namespace safehull::detail {

class TriangleGrid {
 public:
  void reset(double cell_size, std::size_t expected_triangles) {
    cell_ = cell_size;
    inv_ = 1.0 / cell_size;
    cells_.clear();
    large_.clear();
    cells_.reserve(expected_triangles / 8);  // a cell holds several triangles
  }
  double cell_size() const { return cell_; }

  void insert(int t, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
    if (cell_count(lo, hi) > kMaxCells) {
      large_.push_back(t);
      return;
    }
    for_cells(lo, hi, [&](std::uint64_t key) { cells_[key].push_back(t); });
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
      auto it = cells_.find(key);
      if (it == cells_.end()) return;
      auto& v = it->second;
      for (std::size_t i = 0; i < v.size(); ++i)
        if (v[i] == t) {
          v[i] = v.back();
          v.pop_back();
          break;
        }
      if (v.empty()) cells_.erase(it);
    });
  }
  /// Whether two boxes overlap the same cells (a triangle moving from one to the other stays).
  bool same_cells(const Eigen::Vector3d& lo0, const Eigen::Vector3d& hi0,
                  const Eigen::Vector3d& lo1, const Eigen::Vector3d& hi1) const {
    for (int i = 0; i < 3; ++i)
      if (clamp_cell(lo0[i] * inv_) != clamp_cell(lo1[i] * inv_) ||
          clamp_cell(hi0[i] * inv_) != clamp_cell(hi1[i] * inv_))
        return false;
    return true;
  }
  /// Calls f(t) for every triangle registered in a cell the box overlaps (possibly repeatedly).
  template <class F>
  void query(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, F&& f) const {
    if (cell_count(lo, hi) > double(cells_.size())) {
      // A box over more cells than are occupied: every occupied cell instead.
      for (const auto& cell : cells_)
        for (int t : cell.second) f(t);
    } else {
      for_cells(lo, hi, [&](std::uint64_t key) {
        auto it = cells_.find(key);
        if (it == cells_.end()) return;
        for (int t : it->second) f(t);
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

  double cell_ = 1.0, inv_ = 1.0;
  std::unordered_map<std::uint64_t, std::vector<int>> cells_;
  std::vector<int> large_;  // triangles over more than kMaxCells cells
};

}  // namespace safehull::detail
