#pragma once
// Pose uncertainty (paper section 3.2, equations 2-4): a 6x6 covariance of the robot's pose in
// the map, in the ROS order x, y, z, roll, pitch, yaw (metres, radians; rotations about the map's
// fixed axes), and the noisy sensor poses drawn from it.

#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "semmap/core/result.h"

namespace semmap {

using Covariance6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

/// Ok when every entry is finite, the matrix is symmetric and its smallest eigenvalue is at
/// least -tolerance * max(1, largest |eigenvalue|). The message says which test failed.
Status validateCovariance(const Covariance6d& covariance, double tolerance = 1e-9);

/// How a perturbation is drawn from the covariance.
enum class NoiseModel {
  kFull,      ///< x = L z with covariance = L L^T: correlations are kept
  kDiagonal,  ///< each component alone from its variance: the paper's equation 3
};

/// Where the perturbation RT' enters the chain map -> odom -> base_footprint -> ... -> sensor.
enum class NoiseAt {
  /// At the robot's pose in the map (what a localizer's covariance describes): the translation
  /// is added in map axes and the rotation turns about the robot's position.
  kRobotPose,
  /// Between map -> odom and odom -> base_footprint, as equation 4 is printed. A rotation then
  /// turns about odom's origin, so its effect grows with the robot's distance from it.
  kOdomFrame,
};

/// The rigid transform of a perturbation (dx, dy, dz, roll, pitch, yaw):
/// R = Rz(yaw) Ry(pitch) Rx(roll), t = (dx, dy, dz).
Eigen::Isometry3d perturbationTransform(const Vector6d& delta);

/// Draws perturbations from one covariance. Copyable; holds no random state of its own.
class PoseNoiseSampler {
 public:
  /// Fails when the covariance does not pass validateCovariance(covariance, tolerance).
  static Result<PoseNoiseSampler> create(const Covariance6d& covariance, NoiseModel model,
                                         double tolerance = 1e-9);

  /// True when the draws are all zero: a zero covariance (kFull) or a zero diagonal
  /// (kDiagonal). One sample is then enough.
  bool exact() const { return exact_; }

  /// One perturbation (dx, dy, dz, roll, pitch, yaw) with mean zero and the covariance (kFull)
  /// or its diagonal (kDiagonal).
  Vector6d draw(std::mt19937_64& rng) const;

  NoiseModel model() const { return model_; }

 private:
  PoseNoiseSampler() = default;
  Eigen::Matrix<double, 6, 6> factor_ = Eigen::Matrix<double, 6, 6>::Zero();
  NoiseModel model_ = NoiseModel::kFull;
  bool exact_ = true;
};

/// The N noisy sensor poses T'_map_sensor of equation 4, one draw per pose, in order. With an
/// exact sampler the result is the single noise-free pose, whatever n is; n < 1 counts as 1.
/// The transforms are not checked: the caller passes rigid ones (e.g. from a FrameTree).
std::vector<Eigen::Isometry3d> sampleSensorPoses(const Eigen::Isometry3d& T_map_odom,
                                                 const Eigen::Isometry3d& T_odom_base,
                                                 const Eigen::Isometry3d& T_base_sensor,
                                                 const PoseNoiseSampler& sampler, int n, NoiseAt at,
                                                 std::mt19937_64& rng);

}  // namespace semmap
