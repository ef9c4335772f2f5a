#include "semmap/core/types.h"

#include <gtest/gtest.h>

using namespace semmap;

TEST(VoxelKey, FloorsTowardsNegativeInfinity) {
  EXPECT_EQ(voxelKeyOf(Eigen::Vector3f(0.01f, -0.01f, 0.039f), 0.02f), (VoxelKey{0, -1, 1}));
  EXPECT_EQ(voxelKeyOf(Eigen::Vector3f(-0.02f, 0.0f, 0.0f), 0.02f).x, -1);
}

TEST(VoxelKey, CentreLiesInsideItsVoxel) {
  const VoxelKey k{-3, 7, 12};
  EXPECT_EQ(voxelKeyOf(voxelCentre(k, 0.05f), 0.05f), k);
  EXPECT_NEAR(voxelCentre(k, 0.05f).x(), -0.125f, 1e-6f);
}

TEST(VoxelKey, PackRoundTripsAndKeepsOrder) {
  const std::vector<VoxelKey> keys = {{-(1 << 20), 0, 5},
                                      {-1, -1, -1},
                                      {0, 0, 0},
                                      {1, -5, 3},
                                      {(1 << 20) - 1, (1 << 20) - 1, (1 << 20) - 1}};
  for (std::size_t i = 0; i < keys.size(); ++i) {
    EXPECT_EQ(unpackVoxelKey(packVoxelKey(keys[i])), keys[i]);
    if (i > 0) {
      EXPECT_LT(packVoxelKey(keys[i - 1]), packVoxelKey(keys[i]));
    }
  }
}

TEST(Aabb, StartsEmptyAndGrows) {
  Aabb b;
  EXPECT_TRUE(b.empty());
  b.extend(Eigen::Vector3f(1, 2, 3));
  b.extend(Eigen::Vector3f(-1, 0, 5));
  EXPECT_FALSE(b.empty());
  EXPECT_TRUE(b.contains(Eigen::Vector3f(0, 1, 4)));
  EXPECT_FALSE(b.contains(Eigen::Vector3f(0, 3, 4)));
}
