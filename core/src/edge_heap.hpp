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
  int top() const { return heap_[0].edge; }
  bool contains(int e) const { return pos_[e] >= 0; }
  float top_key() const { return heap_[0].key; }
  void set(int e, float key) {
    const int i = pos_[e];
    if (i < 0) {
      pos_[e] = int(heap_.size());
      heap_.push_back({key, e});
      up(pos_[e]);
      return;
    }
    const float old = heap_[i].key;
    if (old == key) return;
    heap_[i].key = key;
    // Only one way can be out of order: a lower key moves up, a higher one down.
    if (key < old)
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
    if (last.edge == e) return;
    place(i, last);
    up(i);
    down(pos_[last.edge]);
  }

 private:
  struct Entry {  // the key is kept inline: sifting reads neighbouring slots only
    float key;
    int edge;
  };
  static bool less(const Entry& a, const Entry& b) {
    return a.key < b.key || (a.key == b.key && a.edge < b.edge);
  }
  void place(int i, const Entry& x) {
    heap_[i] = x;
    pos_[x.edge] = i;
  }
  void up(int i) {
    const Entry x = heap_[i];
    while (i > 0 && less(x, heap_[(i - 1) / 4])) {
      place(i, heap_[(i - 1) / 4]);
      i = (i - 1) / 4;
    }
    place(i, x);
  }
  void down(int i) {
    const Entry x = heap_[i];
    const int n = int(heap_.size());
    for (;;) {
      const int first = 4 * i + 1;
      if (first >= n) break;
      int child = first;
      const int last = first + 4 < n ? first + 4 : n;
      for (int j = first + 1; j < last; ++j)
        if (less(heap_[j], heap_[child])) child = j;
      if (!less(heap_[child], x)) break;
      place(i, heap_[child]);
      i = child;
    }
    place(i, x);
  }

  std::vector<int> pos_;
  std::vector<Entry> heap_;
};

}  // namespace safehull::detail
