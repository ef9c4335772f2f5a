#pragma once
// An open-addressing hash map from packed voxel keys to dense indices (linear probing, load
// factor at most 1/2, grows by doubling), for the short-lived tables of one frame: the growth of
// `expansion` and the accumulation of a frame's observations. It has no erase.

#include <cstdint>
#include <vector>

#include "semmap/core/types.h"

namespace semmap {

class VoxelIndexMap {
 public:
  static constexpr std::int32_t kMissing = -1;

  /// A map expecting about `expected_keys` distinct keys; it grows past that as needed.
  explicit VoxelIndexMap(std::size_t expected_keys) { rehash(capacityFor(expected_keys)); }

  /// The index of `key`, inserting `next` for it when absent; sets `inserted` accordingly.
  std::int32_t findOrInsert(std::uint64_t key, std::int32_t next, bool& inserted) {
    if (2 * (size_ + 1) > slots_.size()) rehash(2 * slots_.size());
    std::size_t i = slot(key);
    while (true) {
      Slot& s = slots_[i];
      if (s.key == key) {
        inserted = false;
        return s.value;
      }
      if (s.key == kEmpty) {
        s = Slot{key, next};
        ++size_;
        inserted = true;
        return next;
      }
      i = (i + 1) & mask_;
    }
  }

  std::size_t size() const { return size_; }

  /// The index of `key`, or kMissing.
  std::int32_t find(std::uint64_t key) const {
    std::size_t i = slot(key);
    while (true) {
      const Slot& s = slots_[i];
      if (s.key == key) return s.value;
      if (s.key == kEmpty) return kMissing;
      i = (i + 1) & mask_;
    }
  }

 private:
  // Packed keys use 63 bits, so all ones never occurs as a key.
  static constexpr std::uint64_t kEmpty = ~std::uint64_t{0};
  struct Slot {
    std::uint64_t key = kEmpty;
    std::int32_t value = kMissing;
  };

  static std::size_t capacityFor(std::size_t keys) {
    std::size_t cap = 16;
    while (cap < 2 * keys) cap <<= 1;
    return cap;
  }

  // Fibonacci hashing: the top bits of the product depend on every bit of the key.
  std::size_t slot(std::uint64_t key) const {
    return static_cast<std::size_t>((key * 0x9E3779B97F4A7C15ull) >> shift_);
  }

  void rehash(std::size_t capacity) {
    std::vector<Slot> old;
    old.swap(slots_);
    slots_.assign(capacity, Slot{});
    mask_ = capacity - 1;
    shift_ = 64;
    for (std::size_t c = capacity; c > 1; c >>= 1) --shift_;
    for (const Slot& s : old) {
      if (s.key == kEmpty) continue;
      std::size_t i = slot(s.key);
      while (slots_[i].key != kEmpty) i = (i + 1) & mask_;
      slots_[i] = s;
    }
  }

  std::vector<Slot> slots_;
  std::size_t mask_ = 0;
  int shift_ = 60;
  std::size_t size_ = 0;
};

/// Difference of packed keys between a voxel and its neighbour at (dx, dy, dz): adding it to a
/// packed key gives the neighbour's packed key, as long as no coordinate leaves the packable
/// range (+-2^20 voxels, 20 km at 2 cm).
inline std::uint64_t packedOffset(int dx, int dy, int dz) {
  // Multiplications, not shifts: shifting a negative value left is undefined before C++20.
  constexpr std::int64_t kY = std::int64_t{1} << 21;
  constexpr std::int64_t kX = std::int64_t{1} << 42;
  return static_cast<std::uint64_t>(dx * kX + dy * kY + dz);
}

}  // namespace semmap
