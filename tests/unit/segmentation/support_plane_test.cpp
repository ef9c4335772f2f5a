#include <cmath>

#include <gtest/gtest.h>

#include "semmap/segmentation/segmenter.h"
#include "test_util.h"

using namespace semmap;

namespace {

// A camera 1 m above a floor, pitched down by `pitch_rad`, in front of a wall 4 m away.
OrganizedCloud floorScene(double pitch_rad, bool with_floor) {
  const int w = 160, h = 120;
  const double f = 500.0, cx = (w - 1) / 2.0, cy = (h - 1) / 2.0;
  return test::makeCloud(w, h, [=](int u, int v) {
    // Ray in the optical frame, then in a level frame (y down, z forward) by the pitch.
    const Eigen::Vector3d ray((u - cx) / f, (v - cy) / f, 1.0);
    const double c = std::cos(pitch_rad), s = std::sin(pitch_rad);
    const Eigen::Vector3d level(ray.x(), c * ray.y() + s * ray.z(), -s * ray.y() + c * ray.z());
    double t = 4.0 / level.z();  // the wall, 4 m ahead
    if (with_floor && level.y() > 1e-9) t = std::min(t, 1.0 / level.y());
    return static_cast<float>(t);  // t is the optical-axis depth because ray.z() == 1
  });
}

}  // namespace

TEST(FitSupportPlane, FindsAPitchedFloor) {
  const double pitch = 0.4;
  const OrganizedCloud cloud = floorScene(pitch, true);
  SupportPlaneOptions o;
  auto plane = fitSupportPlane(cloud, o);
  ASSERT_TRUE(plane.ok()) << plane.error().message;
  // The floor's normal (level frame: -y) seen in the optical frame, and its distance 1 m.
  EXPECT_NEAR(plane->normal.y(), -std::cos(pitch), 0.02);
  EXPECT_NEAR(plane->normal.z(), -std::sin(pitch), 0.02);
  EXPECT_NEAR(plane->d, 1.0, 0.02);
}

TEST(FitSupportPlane, IgnoresAWallAndFailsWithoutAFloor) {
  const OrganizedCloud cloud = floorScene(0.0, false);
  auto plane = fitSupportPlane(cloud, SupportPlaneOptions{});
  ASSERT_FALSE(plane.ok());
  EXPECT_EQ(plane.error().code, ErrorCode::kNotFound);
}

TEST(FitSupportPlane, FailsOnAnEmptyCloud) {
  const OrganizedCloud cloud = test::makeCloud(40, 30, [](int, int) { return std::nanf(""); });
  EXPECT_FALSE(fitSupportPlane(cloud, SupportPlaneOptions{}).ok());
}
