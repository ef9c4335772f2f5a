// The refinement step: PCL's ICP from known offsets, and its covariance against the spread of
// repeated noisy runs.
#include "semmap/localization/refine.h"

#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "semmap/localization/hypotheses.h"

using namespace semmap;

namespace {

// Points on the visible faces (front, left side, top) of an axis-aligned box standing on the
// floor, every `step_m`.
void addBoxSurfaces(std::vector<Eigen::Vector3f>& out, const Eigen::Vector3f& min,
                    const Eigen::Vector3f& max, float step_m) {
  for (float a = min.x(); a <= max.x(); a += step_m) {
    for (float z = min.z(); z <= max.z(); z += step_m) out.emplace_back(a, min.y(), z);  // front
  }
  for (float b = min.y(); b <= max.y(); b += step_m) {
    for (float z = min.z(); z <= max.z(); z += step_m) out.emplace_back(min.x(), b, z);  // side
  }
  for (float a = min.x(); a <= max.x(); a += step_m) {
    for (float b = min.y(); b <= max.y(); b += step_m) out.emplace_back(a, b, max.z());  // top
  }
}

// Three boxes of a room, as their seen surfaces, in the map.
std::vector<Eigen::Vector3f> scene(float step_m) {
  std::vector<Eigen::Vector3f> out;
  addBoxSurfaces(out, {0.5f, 1.5f, 0.0f}, {1.1f, 2.0f, 0.9f}, step_m);
  addBoxSurfaces(out, {-1.2f, 2.0f, 0.0f}, {-0.8f, 2.4f, 0.5f}, step_m);
  addBoxSurfaces(out, {1.8f, 2.6f, 0.0f}, {2.3f, 3.0f, 1.4f}, step_m);
  return out;
}

Eigen::Isometry3d planarPose(double x, double y, double yaw) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(x, y, 0.0);
  return T;
}

// The map's points as seen from pose T_map_P, in P, with Gaussian noise of sigma_m.
std::vector<Eigen::Vector3f> observe(const std::vector<Eigen::Vector3f>& points_map,
                                     const Eigen::Isometry3d& T_map_P, double sigma_m,
                                     std::mt19937_64& rng) {
  std::normal_distribution<float> noise(0.0f, static_cast<float>(sigma_m));
  const Eigen::Isometry3f T_P_map = T_map_P.inverse().cast<float>();
  std::vector<Eigen::Vector3f> out;
  for (const Eigen::Vector3f& p : points_map) {
    out.push_back(T_P_map * p + Eigen::Vector3f(noise(rng), noise(rng), noise(rng)));
  }
  return out;
}

}  // namespace

TEST(RefinePose, PlanarIcpRecoversKnownOffsets) {
  const std::vector<Eigen::Vector3f> cells = scene(0.02f);
  const Eigen::Isometry3d truth = planarPose(0.3, -0.2, 0.4);
  std::mt19937_64 rng(3);
  const std::vector<Eigen::Vector3f> points = observe(scene(0.04f), truth, 0.0, rng);
  for (const auto& [dx, dy, dyaw] : std::vector<std::tuple<double, double, double>>{
           {0.15, 0.0, 0.0}, {-0.1, 0.12, 0.05}, {0.0, -0.15, -0.09}, {0.2, 0.1, 0.12}}) {
    const Eigen::Isometry3d start = planarPose(dx, dy, dyaw) * truth;
    auto r = refinePose(points, cells, start, PoseDof::kPlanar);
    ASSERT_TRUE(r.ok()) << r.error().message;
    const Vector6d e = poseDifference(truth, r->T_map_P);
    EXPECT_LT(e.head<3>().norm(), 0.01) << dx << " " << dy << " " << dyaw;
    EXPECT_LT(e.tail<3>().norm(), 0.5 * M_PI / 180.0) << dx << " " << dy << " " << dyaw;
    EXPECT_NEAR(r->T_map_P.translation().z(), 0.0, 1e-9);  // planar stays planar
    EXPECT_TRUE(r->converged);
    EXPECT_LT(r->fitness_m, 0.02);
    // Axes it does not estimate carry no variance.
    EXPECT_EQ(r->covariance(2, 2), 0.0);
    EXPECT_EQ(r->covariance(3, 3), 0.0);
    EXPECT_GT(r->covariance(0, 0), 0.0);
    EXPECT_GT(r->covariance(5, 5), 0.0);
  }
}

TEST(RefinePose, FullIcpRecoversKnownOffsetsInSixDof) {
  const std::vector<Eigen::Vector3f> cells = scene(0.02f);
  Eigen::Isometry3d truth = planarPose(0.3, -0.2, 0.4);
  truth.translation().z() = 1.1;
  truth.rotate(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()));
  std::mt19937_64 rng(4);
  const std::vector<Eigen::Vector3f> points = observe(scene(0.04f), truth, 0.0, rng);
  Eigen::Isometry3d offset = planarPose(0.08, -0.06, 0.05);
  offset.translation().z() = 0.05;
  offset.rotate(Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitY()));
  auto r = refinePose(points, cells, offset * truth, PoseDof::kFull);
  ASSERT_TRUE(r.ok()) << r.error().message;
  const Vector6d e = poseDifference(truth, r->T_map_P);
  EXPECT_LT(e.head<3>().norm(), 0.01);
  EXPECT_LT(e.tail<3>().norm(), 0.5 * M_PI / 180.0);
  for (int i = 0; i < 6; ++i) EXPECT_GT(r->covariance(i, i), 0.0) << i;
}

TEST(RefinePose, CovarianceMatchesTheSpreadOfRepeatedNoisyRuns) {
  // Dense exact surfaces as the target, noisy sparse views as the source: the point-to-plane
  // residual is then the noise alone, and sigma^2 H^-1 should predict the spread of the runs.
  const std::vector<Eigen::Vector3f> cells = scene(0.015f);
  const std::vector<Eigen::Vector3f> view = scene(0.06f);
  const Eigen::Isometry3d truth = planarPose(0.3, -0.2, 0.4);
  const double sigma_m = 0.01;
  RefineOptions options;
  options.min_sigma_m = 0.0;
  std::mt19937_64 rng(11);
  constexpr int kRuns = 30;
  std::vector<Eigen::Vector3d> errors;  // x, y, yaw
  Eigen::Matrix3d predicted = Eigen::Matrix3d::Zero();
  for (int run = 0; run < kRuns; ++run) {
    const std::vector<Eigen::Vector3f> points = observe(view, truth, sigma_m, rng);
    auto r =
        refinePose(points, cells, planarPose(0.03, -0.02, 0.01) * truth, PoseDof::kPlanar, options);
    ASSERT_TRUE(r.ok()) << r.error().message;
    const Vector6d e = poseDifference(truth, r->T_map_P);
    errors.emplace_back(e(0), e(1), e(5));
    const std::vector<int> axes{0, 1, 5};
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) predicted(a, b) += r->covariance(axes[a], axes[b]) / kRuns;
    }
  }
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& e : errors) mean += e / kRuns;
  Eigen::Matrix3d spread = Eigen::Matrix3d::Zero();
  for (const auto& e : errors) spread += (e - mean) * (e - mean).transpose() / (kRuns - 1);
  for (int a = 0; a < 3; ++a) {
    // 30 runs estimate a variance within about +-50 % (2 sigma); allow a factor of 2.
    const double ratio = spread(a, a) / predicted(a, a);
    EXPECT_GT(ratio, 0.5) << "axis " << a << " spread " << spread(a, a) << " predicted "
                          << predicted(a, a);
    EXPECT_LT(ratio, 2.0) << "axis " << a << " spread " << spread(a, a) << " predicted "
                          << predicted(a, a);
  }
  // The noise is unbiased, so the runs centre on the truth.
  EXPECT_LT(mean.head<2>().norm(), 3.0 * std::sqrt(predicted(0, 0) / kRuns) + 1e-3);
}

TEST(RefinePose, RefusesTooFewPointsAndPointsFarFromEveryCell) {
  const std::vector<Eigen::Vector3f> cells = scene(0.02f);
  const std::vector<Eigen::Vector3f> three(3, Eigen::Vector3f::Zero());
  auto few = refinePose(three, cells, Eigen::Isometry3d::Identity(), PoseDof::kPlanar);
  ASSERT_FALSE(few.ok());
  EXPECT_EQ(few.error().code, ErrorCode::kInvalidArgument);
  std::vector<Eigen::Vector3f> far;
  for (int i = 0; i < 50; ++i) far.emplace_back(20.0f + 0.01f * i, 20.0f, 1.0f);
  auto none = refinePose(far, cells, Eigen::Isometry3d::Identity(), PoseDof::kPlanar);
  ASSERT_FALSE(none.ok());
  EXPECT_EQ(none.error().code, ErrorCode::kUnprocessable);
}
