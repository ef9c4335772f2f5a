#include "semmap/core/types.h"

#include <cmath>

namespace semmap {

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

}  // namespace semmap
