// The bounding mesh's priority queue of edges (private to core).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

namespace safehull::detail {

// A 4-ary min-heap of edges by key (ties by edge index, for determinism) that knows where each
// edge sits, so that a key changes in place: no stale entries, one slot per live edge. A key is
// either the edge's exact cost or a lower bound of it (see Simplifier::dirty in bounding_mesh.cpp).
// The heap is walked at random places (the cheapest edges lie anywhere on the mesh), so its cost
// is cache misses: float keys (8-byte entries) and four children a node (half the depth, the
// children in one cache line) keep them few. The caller rounds keys (see key_above).
/// The next float from f towards +infinity (up) or -infinity, as std::nextafter gives it, without
/// the library call: keys are rounded for every bound and cost.
inline float float_step(float f, bool up) {
  if (f == 0.0f)
    return up ? std::numeric_limits<float>::denorm_min()
              : -std::numeric_limits<float>::denorm_min();
  std::uint32_t bits;
  std::memcpy(&bits, &f, sizeof bits);
  // Away from zero when the step goes the sign's way, else towards it (the magnitude's bits are
  // ordered like the magnitudes, infinity after the largest float).
  const bool positive = (bits >> 31) == 0;
  bits = positive == up ? bits + 1 : bits - 1;
  std::memcpy(&f, &bits, sizeof f);
  return f;
}
/// The nearest float at or above x (an exact cost as a key: never below the cost).
inline float key_above(double x) {
  const float f = static_cast<float>(x);
  return double(f) < x ? float_step(f, true) : f;
}
/// The nearest float at or below x (a lower bound as a key: still a lower bound).
inline float key_below(double x) {
  const float f = static_cast<float>(x);
  return double(f) > x ? float_step(f, false) : f;
}

class EdgeHeap {
 public:
  void reset(std::size_t edges) {
    pos_.assign(edges, -1);
    heap_.clear();
    heap_.reserve(edges);
  }
  bool empty() const { return heap_.empty(); }
  int top() const { return edge_of(heap_[0]); }
  bool contains(int e) const { return pos_[e] >= 0; }
  float top_key() const { return key_of(heap_[0]); }
  /// Keys must not be NaN.
  void set(int e, float key) {
    const int i = pos_[e];
    const Entry x = entry(key, e);
    if (i < 0) {
      pos_[e] = int(heap_.size());
      heap_.push_back(x);
      up(pos_[e]);
      return;
    }
    const Entry old = heap_[i];
    if (old == x) return;
    heap_[i] = x;
    // Only one way can be out of order: a lower key moves up, a higher one down.
    if (x < old)
      up(i);
    else
      down(i);
  }
  void remove(int e) {
    const int i = pos_[e];
    if (i < 0) return;
    pos_[e] = -1;
    const Entry last = heap_.back();
    heap_.pop_back();
    if (edge_of(last) == e) return;
    place(i, last);
    up(i);
    down(pos_[edge_of(last)]);
  }

 private:
  // An entry is the key and the edge in one integer whose order is the order by key, then edge:
  // the key's bits mapped so that unsigned order is float order (non-negative floats get the top
  // bit, negative ones are inverted), above the edge. Sifting then compares one integer instead
  // of a float, its equality and an index. -0 is made +0 first: the two compare equal as floats.
  using Entry = std::uint64_t;
  static Entry entry(float key, int e) {
    key += 0.0f;
    std::uint32_t bits;
    std::memcpy(&bits, &key, sizeof bits);
    bits = bits >> 31 ? ~bits : bits | 0x80000000u;
    return Entry(bits) << 32 | std::uint32_t(e);
  }
  static int edge_of(Entry x) { return int(std::uint32_t(x)); }
  static float key_of(Entry x) {
    std::uint32_t bits = std::uint32_t(x >> 32);
    bits = bits >> 31 ? bits & 0x7fffffffu : ~bits;
    float key;
    std::memcpy(&key, &bits, sizeof key);
    return key;
  }
  void place(int i, Entry x) {
    heap_[i] = x;
    pos_[edge_of(x)] = i;
  }
  void up(int i) {
    const Entry x = heap_[i];
    while (i > 0 && x < heap_[(i - 1) / 4]) {
      place(i, heap_[(i - 1) / 4]);
      i = (i - 1) / 4;
    }
    place(i, x);
  }
  // The smallest of the children from `first` (entries are distinct: the edge is in them). For
  // a full node by a tournament of selects rather than a branch a child: which child is smaller
  // is a coin toss, and the mispredicted branches here were a fifteenth of the simplifier's.
  int min_child(int first, int n) const {
    const Entry* h = &heap_[first];
    if (first + 4 <= n) {
      const int a = h[1] < h[0] ? 1 : 0;
      const int b = h[3] < h[2] ? 3 : 2;
      return first + (h[b] < h[a] ? b : a);
    }
    int child = 0;
    for (int j = 1; j < n - first; ++j) child = h[j] < h[child] ? j : child;
    return first + child;
  }
  void down(int i) {
    const Entry x = heap_[i];
    const int n = int(heap_.size());
    for (;;) {
      const int first = 4 * i + 1;
      if (first >= n) break;
      const int child = min_child(first, n);
      if (!(heap_[child] < x)) break;
      place(i, heap_[child]);
      i = child;
    }
    place(i, x);
  }

  std::vector<int> pos_;
  std::vector<Entry> heap_;
};

}  // namespace safehull::detail
