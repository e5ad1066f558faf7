// A flat hash table from ordered vertex triples to a value, for the segmentation's per-face
// sample cache: most lookups miss (a face met for the first time), and a node-based map paid
// an allocation for each of them.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

namespace safehull::detail {

template <typename Value>
class FaceTable {
 public:
  using Key = std::array<int, 3>;  // vertex ids >= 0

  /// The value of `key`, default-constructed when new. The reference stays valid until the
  /// next call.
  Value& operator[](const Key& key) {
    if (2 * (count_ + 1) > slots_.size()) grow();
    Slot& s = find(key);
    if (s.key[0] < 0) {
      s.key = key;
      ++count_;
    }
    return s.value;
  }

 private:
  struct Slot {
    Key key = {-1, -1, -1};
    Value value{};
  };

  static std::uint64_t hash(const Key& k) {
    const std::uint64_t h = static_cast<std::uint32_t>(k[0]) * 0x9e3779b97f4a7c15ull ^
                            static_cast<std::uint32_t>(k[1]) * 0xc2b2ae3d27d4eb4full ^
                            static_cast<std::uint32_t>(k[2]) * 0x165667b19e3779f9ull;
    return h ^ (h >> 29);
  }
  // Linear probing in a power-of-two table kept at most half full.
  Slot& find(const Key& key) {
    const std::size_t mask = slots_.size() - 1;
    for (std::size_t i = hash(key) & mask;; i = (i + 1) & mask)
      if (slots_[i].key[0] < 0 || slots_[i].key == key) return slots_[i];
  }
  void grow() {
    std::vector<Slot> old(slots_.empty() ? 1024 : 2 * slots_.size());
    old.swap(slots_);
    for (const Slot& s : old)
      if (s.key[0] >= 0) find(s.key) = s;
  }

  std::vector<Slot> slots_;
  std::size_t count_ = 0;
};

}  // namespace safehull::detail
