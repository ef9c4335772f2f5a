#include "semmap/geometry/transform.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "semmap/geometry/camera.h"

using namespace semmap;

TEST(MakeTransform, RejectsNaNAndNonUnitQuaternions) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(makeTransform(Eigen::Vector3d(nan, 0, 0), 0, 0, 0, 1).ok());
  EXPECT_FALSE(makeTransform(Eigen::Vector3d::Zero(), 0, 0, nan, 1).ok());
  EXPECT_FALSE(makeTransform(Eigen::Vector3d::Zero(), 0, 0, 0, 2).ok());
  EXPECT_FALSE(makeTransform(Eigen::Vector3d::Zero(), 0, 0, 0, 0).ok());
  auto T = makeTransform(Eigen::Vector3d(1, 2, 3), 0, 0, std::sin(M_PI / 4), std::cos(M_PI / 4));
  ASSERT_TRUE(T.ok());
  // 90 degrees about z: x goes to y.
  const Eigen::Vector3d p = *T * Eigen::Vector3d(1, 0, 0);
  EXPECT_NEAR(p.x(), 1.0, 1e-12);
  EXPECT_NEAR(p.y(), 3.0, 1e-12);
  EXPECT_NEAR(p.z(), 3.0, 1e-12);
}

TEST(Plane, FloorSeenFromACameraLookingDown) {
  // Camera 1 m above the floor, optical axis straight down (z_C = -z_W), x_C = x_W.
  Eigen::Isometry3d T_W_C = Eigen::Isometry3d::Identity();
  T_W_C.linear() << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  T_W_C.translation() = Eigen::Vector3d(0.5, 0.2, 1.0);
  const Plane floor_C = floorPlaneInCamera(T_W_C);
  // A point 1 m in front of the camera lies on the floor; 0.5 m in front lies 0.5 m above it.
  EXPECT_NEAR(floor_C.signedDistance(Eigen::Vector3d(0, 0, 1.0)), 0.0, 1e-12);
  EXPECT_NEAR(floor_C.signedDistance(Eigen::Vector3d(0.3, -0.2, 0.5)), 0.5, 1e-12);
  EXPECT_NEAR(floor_C.normal.norm(), 1.0, 1e-12);
}

TEST(Plane, TransformedKeepsSignedDistances) {
  const Plane p{Eigen::Vector3d(0, 0.6, 0.8), -0.3};
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(-1, 0.5, 2);
  const Plane q = p.transformed(T);
  for (const Eigen::Vector3d& x : {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, -2, 0.5)}) {
    EXPECT_NEAR(q.signedDistance(T * x), p.signedDistance(x), 1e-12);
  }
}

TEST(PinholeIntrinsics, ValidatesAndProjects) {
  EXPECT_FALSE((PinholeIntrinsics{0, 480, 500, 500, 320, 240}).validate().ok());
  EXPECT_FALSE((PinholeIntrinsics{640, 480, -1, 500, 320, 240}).validate().ok());
  EXPECT_FALSE((PinholeIntrinsics{640, 480, 500, 500, std::nan(""), 240}).validate().ok());
  const PinholeIntrinsics K{640, 480, 535.4, 539.2, 320.1, 247.6};
  ASSERT_TRUE(K.validate().ok());
  const Eigen::Vector3f p = K.backProject(100.0, 50.0, 2.0f);
  const Eigen::Vector2d uv = K.project(p.cast<double>());
  EXPECT_NEAR(uv.x(), 100.0, 1e-3);
  EXPECT_NEAR(uv.y(), 50.0, 1e-3);
}
