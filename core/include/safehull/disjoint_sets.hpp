// Disjoint sets (union-find) over 0..n-1, for the connected components that repair, wrapping and
// segmentation need. Callers label components by first use in index order, so which element
// becomes a set's root never shows in any output.
#pragma once

#include <cstddef>
#include <numeric>
#include <vector>

namespace safehull {

struct DisjointSets {
  std::vector<int> parent;

  explicit DisjointSets(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }

  /// The set's root (path halving keeps later finds short).
  int find(int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }

  /// Joins the sets of a and b; true when they were apart.
  bool unite(int a, int b) {
    a = find(a);
    b = find(b);
    if (a == b) return false;
    parent[b] = a;
    return true;
  }
};

}  // namespace safehull
