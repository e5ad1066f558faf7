// The bounding mesh's edge heap against a reference ordered set, under random updates.
#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <random>
#include <set>

#include "edge_heap.hpp"

TEST_CASE("edge heap: same order as an ordered set under random set/remove", "[core]") {
  const int n = 500;
  safehull::detail::EdgeHeap heap;
  heap.reset(n);
  std::set<std::pair<float, int>> reference;
  std::vector<float> key(n, -1.0f);
  std::mt19937 rng(7);
  for (int step = 0; step < 20000; ++step) {
    const int e = static_cast<int>(rng() % n);
    const int op = static_cast<int>(rng() % 4);
    if (op == 0) {  // remove
      heap.remove(e);
      if (key[e] >= 0) reference.erase({key[e], e});
      key[e] = -1.0f;
    } else if (op == 3 && !reference.empty()) {  // pop the top
      REQUIRE(!heap.empty());
      CHECK(heap.top() == reference.begin()->second);
      CHECK(heap.top_key() == reference.begin()->first);
      const int t = heap.top();
      heap.remove(t);
      reference.erase(reference.begin());
      key[t] = -1.0f;
    } else {  // set, ties are frequent (keys on a coarse grid)
      const float k = static_cast<float>(rng() % 50);
      if (key[e] >= 0) reference.erase({key[e], e});
      heap.set(e, k);
      reference.insert({k, e});
      key[e] = k;
    }
    CHECK(heap.empty() == reference.empty());
    for (int i = 0; i < 3; ++i) {
      const int x = static_cast<int>(rng() % n);
      CHECK(heap.contains(x) == (key[x] >= 0));
    }
  }
}

TEST_CASE("edge heap: keys round to the safe side", "[core]") {
  using safehull::detail::key_above;
  using safehull::detail::key_below;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-30, 30);
  for (int i = 0; i < 10000; ++i) {
    const double x = std::exp(u(rng));
    CHECK(double(key_above(x)) >= x);
    CHECK(double(key_below(x)) <= x);
    CHECK(double(key_above(x)) <= x * (1 + 2.5e-7));
    CHECK(double(key_below(x)) >= x * (1 - 2.5e-7));
  }
  CHECK(key_above(0.0) == 0.0f);
  CHECK(key_below(0.0) == 0.0f);
}

TEST_CASE("edge heap: float steps as std::nextafter", "[core]") {
  using safehull::detail::float_step;
  const float inf = std::numeric_limits<float>::infinity();
  std::vector<float> values = {0.0f,
                               -0.0f,
                               std::numeric_limits<float>::denorm_min(),
                               -std::numeric_limits<float>::denorm_min(),
                               std::numeric_limits<float>::min(),
                               std::numeric_limits<float>::max(),
                               -std::numeric_limits<float>::max(),
                               1.0f,
                               -1.0f,
                               inf,
                               -inf};
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-40, 40);
  for (int i = 0; i < 2000; ++i) {
    const float x = static_cast<float>(std::exp(u(rng)));
    values.push_back(x);
    values.push_back(-x);
  }
  for (float x : values) {
    if (x != inf) CHECK(float_step(x, true) == std::nextafter(x, inf));
    if (x != -inf) CHECK(float_step(x, false) == std::nextafter(x, -inf));
  }
}

TEST_CASE("edge heap: negative, signed-zero and infinite keys order as floats", "[core]") {
  // Entries are integers mapped from the keys' bits: check every sign and the ties at zero
  // against a float-ordered set.
  const float inf = std::numeric_limits<float>::infinity();
  const std::vector<float> keys = {3.5f,    -0.0f, 0.0f,  -2.0f, inf,   -inf, 1e-40f,
                                   -1e-40f, 0.0f,  -0.0f, 7.0f,  -7.0f, inf,  2.0f};
  safehull::detail::EdgeHeap heap;
  heap.reset(keys.size());
  std::set<std::pair<float, int>> reference;
  for (std::size_t e = 0; e < keys.size(); ++e) {
    heap.set(int(e), keys[e]);
    reference.insert({keys[e], int(e)});
  }
  // A key changed to an equal float (-0 for +0) keeps the entry where it is.
  heap.set(1, 0.0f);
  while (!reference.empty()) {
    REQUIRE(!heap.empty());
    CHECK(heap.top() == reference.begin()->second);
    CHECK(heap.top_key() == reference.begin()->first);
    heap.remove(heap.top());
    reference.erase(reference.begin());
  }
  CHECK(heap.empty());
}
