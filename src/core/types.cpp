#include "semmap/core/types.h"

#include <cmath>

namespace semmap {

namespace {
constexpr std::int64_t kKeyOffset = std::int64_t{1} << 20;
constexpr std::uint64_t kKeyMask = (std::uint64_t{1} << 21) - 1;
}  // namespace

VoxelKey voxelKeyOf(const Eigen::Vector3f& p, float voxel_m) {
  return VoxelKey{static_cast<std::int32_t>(std::floor(p.x() / voxel_m)),
                  static_cast<std::int32_t>(std::floor(p.y() / voxel_m)),
                  static_cast<std::int32_t>(std::floor(p.z() / voxel_m))};
}

Eigen::Vector3f voxelCentre(const VoxelKey& key, float voxel_m) {
  return Eigen::Vector3f((static_cast<float>(key.x) + 0.5f) * voxel_m,
                         (static_cast<float>(key.y) + 0.5f) * voxel_m,
                         (static_cast<float>(key.z) + 0.5f) * voxel_m);
}

std::uint64_t packVoxelKey(const VoxelKey& key) {
  auto part = [](std::int32_t v) {
    return static_cast<std::uint64_t>(static_cast<std::int64_t>(v) + kKeyOffset) & kKeyMask;
  };
  return (part(key.x) << 42) | (part(key.y) << 21) | part(key.z);
}

VoxelKey unpackVoxelKey(std::uint64_t packed) {
  auto part = [](std::uint64_t v) {
    return static_cast<std::int32_t>(static_cast<std::int64_t>(v & kKeyMask) - kKeyOffset);
  };
  return VoxelKey{part(packed >> 42), part(packed >> 21), part(packed)};
}

}  // namespace semmap
