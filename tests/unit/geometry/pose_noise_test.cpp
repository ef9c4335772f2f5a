#include "semmap/geometry/pose_noise.h"

#include <cmath>
#include <cstddef>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "unit/geometry/geometry_test_util.h"

using namespace semmap;

namespace {

Eigen::Isometry3d pose(double x, double y, double z, double yaw) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(x, y, z);
  return T;
}

using test::contains;
using test::expectNear;

/// A full covariance with strong correlations: x-y, x-yaw, z-pitch, roll-pitch.
Covariance6d correlatedCovariance() {
  Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();
  A << 0.20, 0.00, 0.00, 0.00, 0.00, 0.00,  //
      0.12, 0.10, 0.00, 0.00, 0.00, 0.00,   //
      0.00, 0.00, 0.05, 0.00, 0.00, 0.00,   //
      0.00, 0.00, 0.00, 0.02, 0.00, 0.00,   //
      0.00, 0.00, 0.03, 0.02, 0.03, 0.00,   //
      0.06, -0.04, 0.00, 0.00, 0.00, 0.08;
  return A * A.transpose();
}

/// A planar robot: only x, y and yaw vary, x-y and y-yaw correlated.
Covariance6d planarCovariance() {
  Covariance6d C = Covariance6d::Zero();
  C(0, 0) = 0.04;
  C(1, 1) = 0.09;
  C(5, 5) = 0.01;
  C(0, 1) = C(1, 0) = 0.03;
  C(1, 5) = C(5, 1) = -0.015;
  return C;
}

Covariance6d sampleCovariance(const std::vector<Vector6d>& xs, Vector6d* mean_out = nullptr) {
  Vector6d mean = Vector6d::Zero();
  for (const Vector6d& x : xs) mean += x;
  mean /= static_cast<double>(xs.size());
  Covariance6d S = Covariance6d::Zero();
  for (const Vector6d& x : xs) S += (x - mean) * (x - mean).transpose();
  if (mean_out != nullptr) *mean_out = mean;
  return S / static_cast<double>(xs.size() - 1);
}

/// Every entry of S within `fraction` of sqrt(C_ii C_jj) of C, the scale of the entry.
void expectCovarianceNear(const Covariance6d& S, const Covariance6d& C, double fraction) {
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j < 6; ++j) {
      const double scale = std::sqrt(C(i, i) * C(j, j));
      EXPECT_NEAR(S(i, j), C(i, j), fraction * scale + 1e-15) << "entry (" << i << ", " << j << ")";
    }
  }
}

std::vector<Vector6d> draws(const PoseNoiseSampler& sampler, int n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<Vector6d> out;
  for (int i = 0; i < n; ++i) out.push_back(sampler.draw(rng));
  return out;
}

}  // namespace

TEST(ValidateCovariance, AcceptsPositiveSemiDefiniteMatrices) {
  EXPECT_TRUE(validateCovariance(Covariance6d::Zero()).ok());
  EXPECT_TRUE(validateCovariance(Covariance6d::Identity()).ok());
  EXPECT_TRUE(validateCovariance(correlatedCovariance()).ok());
  // Singular: a planar robot with zero z, roll and pitch variance.
  EXPECT_TRUE(validateCovariance(planarCovariance()).ok());
  // Rank one, and asymmetry from rounding.
  const Vector6d v = (Vector6d() << 1, 2, 0, 0, 0.5, -1).finished();
  Covariance6d rank_one = v * v.transpose();
  rank_one(0, 1) += 1e-12;
  EXPECT_TRUE(validateCovariance(rank_one).ok());
}

TEST(ValidateCovariance, RejectsNonFiniteEntries) {
  Covariance6d C = Covariance6d::Identity();
  C(2, 4) = C(4, 2) = std::numeric_limits<double>::quiet_NaN();
  const Status s = validateCovariance(C);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, ErrorCode::kInvalidArgument);
  EXPECT_TRUE(contains(s.error().message, "(z, pitch)")) << s.error().message;
  EXPECT_TRUE(contains(s.error().message, "finite")) << s.error().message;
  C = Covariance6d::Identity();
  C(5, 5) = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(validateCovariance(C).ok());
}

TEST(ValidateCovariance, RejectsAsymmetricMatrices) {
  Covariance6d C = Covariance6d::Identity();
  C(0, 5) = 0.1;
  const Status s = validateCovariance(C);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, ErrorCode::kInvalidArgument);
  EXPECT_TRUE(contains(s.error().message, "not symmetric")) << s.error().message;
  EXPECT_TRUE(contains(s.error().message, "(x, yaw)")) << s.error().message;
  // The tolerance is relative to the largest entry.
  Covariance6d big = 1e6 * Covariance6d::Identity();
  big(1, 2) = 1e-4;
  EXPECT_TRUE(validateCovariance(big).ok());
  big(1, 2) = 1e-2;
  EXPECT_FALSE(validateCovariance(big).ok());
}

TEST(ValidateCovariance, RejectsNegativeEigenvalues) {
  // Eigenvalues 1, 0.5, 0.3, 0.2, 0.1 and -0.1, in rotated axes so no diagonal entry is negative.
  const Vector6d eigenvalues = (Vector6d() << 1.0, 0.5, 0.3, 0.2, 0.1, -0.1).finished();
  // The Householder reflection of (1, ..., 1) spreads every eigenvector over all six axes.
  const Vector6d u = Vector6d::Ones();
  const Covariance6d Q = Covariance6d::Identity() - 2.0 * u * u.transpose() / u.squaredNorm();
  const Covariance6d C = Q * eigenvalues.asDiagonal() * Q.transpose();
  const Covariance6d symmetric = 0.5 * (C + C.transpose());
  ASSERT_GT(symmetric.diagonal().minCoeff(), 0.0);
  const Status s = validateCovariance(symmetric);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, ErrorCode::kInvalidArgument);
  EXPECT_TRUE(contains(s.error().message, "not positive semi-definite")) << s.error().message;
  EXPECT_TRUE(contains(s.error().message, "-0.1")) << s.error().message;
  EXPECT_FALSE(validateCovariance(-Covariance6d::Identity()).ok());
  // Rounding below the tolerance is accepted.
  Covariance6d almost = planarCovariance();
  almost(2, 2) = -1e-12;
  EXPECT_TRUE(validateCovariance(almost).ok());
  EXPECT_FALSE(PoseNoiseSampler::create(symmetric, NoiseModel::kFull).ok());
  EXPECT_FALSE(PoseNoiseSampler::create(symmetric, NoiseModel::kDiagonal).ok());
}

TEST(PerturbationTransform, IsYawPitchRollAboutFixedAxes) {
  const double roll = 0.3;
  const double pitch = -0.4;
  const double yaw = 1.1;
  Eigen::Matrix3d Rx;
  Rx << 1, 0, 0, 0, std::cos(roll), -std::sin(roll), 0, std::sin(roll), std::cos(roll);
  Eigen::Matrix3d Ry;
  Ry << std::cos(pitch), 0, std::sin(pitch), 0, 1, 0, -std::sin(pitch), 0, std::cos(pitch);
  Eigen::Matrix3d Rz;
  Rz << std::cos(yaw), -std::sin(yaw), 0, std::sin(yaw), std::cos(yaw), 0, 0, 0, 1;
  const Eigen::Isometry3d P =
      perturbationTransform((Vector6d() << 0.5, -0.25, 2.0, roll, pitch, yaw).finished());
  EXPECT_LE((P.linear() - Rz * Ry * Rx).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LE((P.translation() - Eigen::Vector3d(0.5, -0.25, 2.0)).norm(), 0.0);
  // A quarter turn of yaw takes x to y.
  const Eigen::Isometry3d quarter =
      perturbationTransform((Vector6d() << 0, 0, 0, 0, 0, M_PI / 2).finished());
  EXPECT_LE((quarter * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(), 1e-12);
  expectNear(perturbationTransform(Vector6d::Zero()), Eigen::Isometry3d::Identity(), 0.0);
}

TEST(PoseNoiseSampler, SeededDrawsRepeatExactly) {
  const auto sampler = PoseNoiseSampler::create(correlatedCovariance(), NoiseModel::kFull);
  ASSERT_TRUE(sampler.ok());
  EXPECT_FALSE(sampler->exact());
  EXPECT_EQ(sampler->model(), NoiseModel::kFull);
  const std::vector<Vector6d> a = draws(*sampler, 100, 42);
  const std::vector<Vector6d> b = draws(*sampler, 100, 42);
  const std::vector<Vector6d> c = draws(*sampler, 100, 43);
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i], b[i]) << i;
    EXPECT_NE(a[i], c[i]) << i;
  }
  // A copy draws the same.
  const PoseNoiseSampler copy = *sampler;
  EXPECT_EQ(draws(copy, 1, 42)[0], a[0]);
}

TEST(PoseNoiseSampler, FullModelReproducesTheCovariance) {
  const Covariance6d C = correlatedCovariance();
  const auto sampler = PoseNoiseSampler::create(C, NoiseModel::kFull);
  ASSERT_TRUE(sampler.ok());
  Vector6d mean;
  const Covariance6d S = sampleCovariance(draws(*sampler, 20000, 7), &mean);
  expectCovarianceNear(S, C, 0.05);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(mean(i), 0.0, 0.04 * std::sqrt(C(i, i)));
  // The test matrix really is correlated: x-y correlation 0.77.
  EXPECT_GT(C(0, 1) / std::sqrt(C(0, 0) * C(1, 1)), 0.7);
}

TEST(PoseNoiseSampler, DiagonalModelDropsTheCorrelations) {
  const Covariance6d C = correlatedCovariance();
  const auto sampler = PoseNoiseSampler::create(C, NoiseModel::kDiagonal);
  ASSERT_TRUE(sampler.ok());
  EXPECT_EQ(sampler->model(), NoiseModel::kDiagonal);
  const Covariance6d S = sampleCovariance(draws(*sampler, 20000, 7));
  const Covariance6d diagonal = Covariance6d(C.diagonal().asDiagonal());
  expectCovarianceNear(S, diagonal, 0.05);
  EXPECT_GT(std::fabs(C(0, 1) - S(0, 1)), 0.5 * std::sqrt(C(0, 0) * C(1, 1)));
}

TEST(PoseNoiseSampler, SingularPlanarCovarianceLeavesTheOtherAxesAlone) {
  const Covariance6d C = planarCovariance();
  for (const NoiseModel model : {NoiseModel::kFull, NoiseModel::kDiagonal}) {
    const auto sampler = PoseNoiseSampler::create(C, model);
    ASSERT_TRUE(sampler.ok()) << sampler.error().message;
    EXPECT_FALSE(sampler->exact());
    const std::vector<Vector6d> xs = draws(*sampler, 20000, 11);
    for (const Vector6d& x : xs) {
      ASSERT_NEAR(x(2), 0.0, 1e-12);
      ASSERT_NEAR(x(3), 0.0, 1e-12);
      ASSERT_NEAR(x(4), 0.0, 1e-12);
    }
    const Covariance6d S = sampleCovariance(xs);
    if (model == NoiseModel::kFull) {
      expectCovarianceNear(S, C, 0.05);
    } else {
      expectCovarianceNear(S, Covariance6d(C.diagonal().asDiagonal()), 0.05);
    }
  }
}

TEST(PoseNoiseSampler, ZeroCovarianceIsExact) {
  for (const NoiseModel model : {NoiseModel::kFull, NoiseModel::kDiagonal}) {
    const auto sampler = PoseNoiseSampler::create(Covariance6d::Zero(), model);
    ASSERT_TRUE(sampler.ok());
    EXPECT_TRUE(sampler->exact());
    std::mt19937_64 rng(1);
    EXPECT_EQ(sampler->draw(rng), Vector6d::Zero());
    const Eigen::Isometry3d T_map_odom = pose(1, 2, 0, 0.5);
    const Eigen::Isometry3d T_odom_base = pose(3, -1, 0, -0.2);
    const Eigen::Isometry3d T_base_sensor = pose(0.1, 0, 1.2, 0.0);
    for (const NoiseAt at : {NoiseAt::kRobotPose, NoiseAt::kOdomFrame}) {
      const std::vector<Eigen::Isometry3d> poses =
          sampleSensorPoses(T_map_odom, T_odom_base, T_base_sensor, *sampler, 50, at, rng);
      ASSERT_EQ(poses.size(), 1u);
      expectNear(poses[0], T_map_odom * T_odom_base * T_base_sensor);
    }
    const std::vector<Eigen::Isometry3d> identity =
        sampleSensorPoses(Eigen::Isometry3d::Identity(), Eigen::Isometry3d::Identity(),
                          Eigen::Isometry3d::Identity(), *sampler, 10, NoiseAt::kOdomFrame, rng);
    ASSERT_EQ(identity.size(), 1u);
    expectNear(identity[0], Eigen::Isometry3d::Identity(), 0.0);
  }
  // A diagonal sampler ignores off-diagonal entries; with a zero diagonal those must be ~0 anyway.
  Covariance6d tiny = Covariance6d::Zero();
  tiny(0, 1) = tiny(1, 0) = 1e-12;
  const auto diagonal = PoseNoiseSampler::create(tiny, NoiseModel::kDiagonal);
  ASSERT_TRUE(diagonal.ok());
  EXPECT_TRUE(diagonal->exact());
}

TEST(SampleSensorPoses, FollowsEquationFour) {
  const auto sampler = PoseNoiseSampler::create(correlatedCovariance(), NoiseModel::kFull);
  ASSERT_TRUE(sampler.ok());
  const Eigen::Isometry3d T_map_odom = pose(1.0, -2.0, 0.0, 0.4);
  const Eigen::Isometry3d T_odom_base = pose(6.0, 3.0, 0.0, -0.9);
  Eigen::Isometry3d T_base_sensor = pose(0.15, 0.02, 1.1, 0.0);
  T_base_sensor.linear() = Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitX()).matrix();
  const Eigen::Isometry3d T_map_base = T_map_odom * T_odom_base;

  for (const NoiseAt at : {NoiseAt::kOdomFrame, NoiseAt::kRobotPose}) {
    std::mt19937_64 rng(5);
    std::mt19937_64 replay(5);
    const std::vector<Eigen::Isometry3d> poses =
        sampleSensorPoses(T_map_odom, T_odom_base, T_base_sensor, *sampler, 8, at, rng);
    ASSERT_EQ(poses.size(), 8u);
    for (const Eigen::Isometry3d& T : poses) {
      const Vector6d delta = sampler->draw(replay);
      const Eigen::Isometry3d P = perturbationTransform(delta);
      Eigen::Isometry3d expected;
      if (at == NoiseAt::kOdomFrame) {
        expected = T_map_odom * P * T_odom_base * T_base_sensor;
      } else {
        Eigen::Isometry3d noisy_base = Eigen::Isometry3d::Identity();
        noisy_base.linear() = P.linear() * T_map_base.linear();
        noisy_base.translation() = T_map_base.translation() + delta.head<3>();
        expected = noisy_base * T_base_sensor;
      }
      expectNear(T, expected, 1e-12);
    }
  }
}

TEST(SampleSensorPoses, AtLeastOnePose) {
  const auto sampler = PoseNoiseSampler::create(planarCovariance(), NoiseModel::kFull);
  ASSERT_TRUE(sampler.ok());
  std::mt19937_64 rng(3);
  for (const int n : {0, -5}) {
    EXPECT_EQ(sampleSensorPoses(pose(0, 0, 0, 0), pose(1, 0, 0, 0), pose(0, 0, 1, 0), *sampler, n,
                                NoiseAt::kRobotPose, rng)
                  .size(),
              1u);
  }
  EXPECT_EQ(sampleSensorPoses(pose(0, 0, 0, 0), pose(1, 0, 0, 0), pose(0, 0, 1, 0), *sampler, 30,
                              NoiseAt::kOdomFrame, rng)
                .size(),
            30u);
}

TEST(SampleSensorPoses, RobotPoseYawNoiseTurnsAboutTheRobot) {
  // Yaw noise only, 0.1 rad; the robot is 20 m from odom's origin.
  Covariance6d C = Covariance6d::Zero();
  C(5, 5) = 0.01;
  const auto sampler = PoseNoiseSampler::create(C, NoiseModel::kFull);
  ASSERT_TRUE(sampler.ok());
  const Eigen::Isometry3d T_map_odom = pose(-3.0, 1.0, 0.0, 0.25);
  const Eigen::Isometry3d T_odom_base = pose(16.0, 12.0, 0.0, 2.0);
  const Eigen::Isometry3d T_base_sensor = pose(0.3, 0.0, 1.0, 0.0);
  const Eigen::Isometry3d T_map_base = T_map_odom * T_odom_base;
  const Eigen::Isometry3d nominal = T_map_base * T_base_sensor;
  constexpr int kN = 500;

  std::mt19937_64 rng(9);
  const std::vector<Eigen::Isometry3d> robot = sampleSensorPoses(
      T_map_odom, T_odom_base, T_base_sensor, *sampler, kN, NoiseAt::kRobotPose, rng);
  ASSERT_EQ(robot.size(), static_cast<std::size_t>(kN));
  double robot_heading_change = 0.0;
  for (const Eigen::Isometry3d& T : robot) {
    const Eigen::Isometry3d base = T * T_base_sensor.inverse();
    // The robot stays where it is; only the sensor's lever arm of 0.3 m swings.
    EXPECT_LE((base.translation() - T_map_base.translation()).norm(), 1e-9);
    EXPECT_NEAR(T.translation().z(), nominal.translation().z(), 1e-9);
    EXPECT_LE((T.translation() - nominal.translation()).norm(), 0.3 * 0.6);
    robot_heading_change +=
        Eigen::AngleAxisd(base.linear() * T_map_base.linear().transpose()).angle();
  }
  EXPECT_GT(robot_heading_change / kN, 0.05);  // E|yaw| = 0.08 for sigma 0.1

  std::mt19937_64 rng2(9);
  const std::vector<Eigen::Isometry3d> odom = sampleSensorPoses(
      T_map_odom, T_odom_base, T_base_sensor, *sampler, kN, NoiseAt::kOdomFrame, rng2);
  ASSERT_EQ(odom.size(), static_cast<std::size_t>(kN));
  double moved = 0.0;
  for (std::size_t i = 0; i < odom.size(); ++i) {
    const Eigen::Isometry3d base = odom[i] * T_base_sensor.inverse();
    moved += (base.translation() - T_map_base.translation()).norm();
    // Same draws, same heading as with kRobotPose; only the position differs.
    EXPECT_LE((odom[i].linear() - robot[i].linear()).cwiseAbs().maxCoeff(), 1e-9);
  }
  // Turning about odom's origin 20 m away moves the robot by about 20 m * |yaw|, 1.6 m on average.
  EXPECT_GT(moved / kN, 1.0);
}

TEST(SampleSensorPoses, RobotPoseTranslationNoiseIsInMapAxes) {
  // x noise only: the robot moves along the map's x axis, whatever its heading.
  Covariance6d C = Covariance6d::Zero();
  C(0, 0) = 0.25;
  const auto sampler = PoseNoiseSampler::create(C, NoiseModel::kDiagonal);
  ASSERT_TRUE(sampler.ok());
  const Eigen::Isometry3d T_map_odom = pose(0.0, 0.0, 0.0, 0.0);
  const Eigen::Isometry3d T_odom_base = pose(2.0, 1.0, 0.0, M_PI / 2);
  const Eigen::Isometry3d T_base_sensor = pose(0.2, 0.0, 1.0, 0.3);
  std::mt19937_64 rng(21);
  std::vector<Vector6d> shifts;
  for (const Eigen::Isometry3d& T : sampleSensorPoses(T_map_odom, T_odom_base, T_base_sensor,
                                                      *sampler, 4000, NoiseAt::kRobotPose, rng)) {
    const Eigen::Isometry3d base = T * T_base_sensor.inverse();
    const Eigen::Vector3d d = base.translation() - T_odom_base.translation();
    EXPECT_NEAR(d.y(), 0.0, 1e-12);
    EXPECT_NEAR(d.z(), 0.0, 1e-12);
    EXPECT_LE((T.linear() - (T_odom_base * T_base_sensor).linear()).cwiseAbs().maxCoeff(), 1e-12);
    Vector6d shift = Vector6d::Zero();
    shift.head<3>() = d;
    shifts.push_back(shift);
  }
  EXPECT_NEAR(sampleCovariance(shifts)(0, 0), 0.25, 0.25 * 0.06);
}
