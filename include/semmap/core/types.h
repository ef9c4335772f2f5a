#pragma once
// Small value types shared by every semmap module.

#include <cstdint>
#include <functional>
#include <limits>

#include <Eigen/Core>

namespace semmap {

/// An 8-bit-per-channel colour.
struct Rgb {
  std::uint8_t r = 0;
  std::uint8_t g = 0;
  std::uint8_t b = 0;
  friend bool operator==(const Rgb& a, const Rgb& b) {
    return a.r == b.r && a.g == b.g && a.b == b.b;
  }
  friend bool operator!=(const Rgb& a, const Rgb& b) { return !(a == b); }
};

/// Integer index of a cubic voxel on a grid of edge `voxel_m` whose cell (0,0,0) spans
/// [0, voxel_m)^3 in the grid's frame.
struct VoxelKey {
  std::int32_t x = 0;
  std::int32_t y = 0;
  std::int32_t z = 0;
  friend bool operator==(const VoxelKey& a, const VoxelKey& b) {
    return a.x == b.x && a.y == b.y && a.z == b.z;
  }
  friend bool operator!=(const VoxelKey& a, const VoxelKey& b) { return !(a == b); }
  friend bool operator<(const VoxelKey& a, const VoxelKey& b) {
    if (a.x != b.x) return a.x < b.x;
    if (a.y != b.y) return a.y < b.y;
    return a.z < b.z;
  }
};

/// The voxel of edge `voxel_m` that contains point `p` (same frame as p).
VoxelKey voxelKeyOf(const Eigen::Vector3f& p, float voxel_m);

/// Centre of voxel `key` on a grid of edge `voxel_m`.
Eigen::Vector3f voxelCentre(const VoxelKey& key, float voxel_m);

/// Packs a key whose coordinates lie in [-2^20, 2^20) into 63 bits, for hashing and sorting.
inline std::uint64_t packVoxelKey(const VoxelKey& key) {
  constexpr std::int64_t kOffset = std::int64_t{1} << 20;
  constexpr std::uint64_t kMask = (std::uint64_t{1} << 21) - 1;
  auto part = [](std::int32_t v) {
    return static_cast<std::uint64_t>(static_cast<std::int64_t>(v) + kOffset) & kMask;
  };
  return (part(key.x) << 42) | (part(key.y) << 21) | part(key.z);
}

/// Inverse of packVoxelKey.
inline VoxelKey unpackVoxelKey(std::uint64_t packed) {
  constexpr std::int64_t kOffset = std::int64_t{1} << 20;
  constexpr std::uint64_t kMask = (std::uint64_t{1} << 21) - 1;
  auto part = [](std::uint64_t v) {
    return static_cast<std::int32_t>(static_cast<std::int64_t>(v & kMask) - kOffset);
  };
  return VoxelKey{part(packed >> 42), part(packed >> 21), part(packed)};
}

/// Axis-aligned box; empty while min > max.
struct Aabb {
  Eigen::Vector3f min = Eigen::Vector3f::Constant(std::numeric_limits<float>::max());
  Eigen::Vector3f max = Eigen::Vector3f::Constant(std::numeric_limits<float>::lowest());

  bool empty() const { return (min.array() > max.array()).any(); }
  void extend(const Eigen::Vector3f& p) {
    min = min.cwiseMin(p);
    max = max.cwiseMax(p);
  }
  bool contains(const Eigen::Vector3f& p) const {
    return (p.array() >= min.array()).all() && (p.array() <= max.array()).all();
  }
};

}  // namespace semmap

template <>
struct std::hash<semmap::VoxelKey> {
  std::size_t operator()(const semmap::VoxelKey& k) const noexcept {
    return std::hash<std::uint64_t>{}(semmap::packVoxelKey(k));
  }
};
