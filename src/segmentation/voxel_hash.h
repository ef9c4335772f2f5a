#pragma once
// An open-addressing hash map from packed voxel keys to dense indices, sized once for a known
// number of insertions. The growth of `expansion` does all its look-ups here.

#include <cstdint>
#include <vector>

namespace semmap {

class VoxelIndexMap {
 public:
  static constexpr std::int32_t kMissing = -1;

  /// A map for at most `max_keys` distinct keys (load factor <= 0.5).
  explicit VoxelIndexMap(std::size_t max_keys) {
    std::size_t cap = 16;
    while (cap < 2 * max_keys) cap <<= 1;
    mask_ = cap - 1;
    keys_.assign(cap, kEmpty);
    values_.assign(cap, kMissing);
  }

  /// The index of `key`, inserting `next` for it when absent; sets `inserted` accordingly.
  std::int32_t findOrInsert(std::uint64_t key, std::int32_t next, bool& inserted) {
    std::size_t slot = hash(key);
    while (true) {
      if (keys_[slot] == key) {
        inserted = false;
        return values_[slot];
      }
      if (keys_[slot] == kEmpty) {
        keys_[slot] = key;
        values_[slot] = next;
        inserted = true;
        return next;
      }
      slot = (slot + 1) & mask_;
    }
  }

  /// The index of `key`, or kMissing.
  std::int32_t find(std::uint64_t key) const {
    std::size_t slot = hash(key);
    while (true) {
      if (keys_[slot] == key) return values_[slot];
      if (keys_[slot] == kEmpty) return kMissing;
      slot = (slot + 1) & mask_;
    }
  }

 private:
  // Packed keys use 63 bits, so all ones never occurs as a key.
  static constexpr std::uint64_t kEmpty = ~std::uint64_t{0};

  std::size_t hash(std::uint64_t key) const {
    return static_cast<std::size_t>((key * 0x9E3779B97F4A7C15ull) >> 20) & mask_;
  }

  std::size_t mask_ = 0;
  std::vector<std::uint64_t> keys_;
  std::vector<std::int32_t> values_;
};

}  // namespace semmap
