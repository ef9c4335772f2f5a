#include "semmap/geometry/pose_noise.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <sstream>
#include <string>
#include <utility>

#include <Eigen/Eigenvalues>

namespace semmap {
namespace {

constexpr const char* kComponentNames[6] = {"x", "y", "z", "roll", "pitch", "yaw"};

std::string formatNumber(double value) {
  std::ostringstream out;
  out.precision(4);
  out << value;
  return out.str();
}

std::string entryName(int row, int col) {
  return std::string("(") + kComponentNames[row] + ", " + kComponentNames[col] + ")";
}

}  // namespace

Status validateCovariance(const Covariance6d& covariance, double tolerance) {
  for (int r = 0; r < 6; ++r) {
    for (int c = 0; c < 6; ++c) {
      if (!std::isfinite(covariance(r, c))) {
        return makeError(ErrorCode::kInvalidArgument, "pose covariance entry " + entryName(r, c) +
                                                          " is " + formatNumber(covariance(r, c)) +
                                                          "; every entry must be finite");
      }
    }
  }
  const double scale = std::max(1.0, covariance.cwiseAbs().maxCoeff());
  int worst_r = 0;
  int worst_c = 0;
  const double asymmetry =
      (covariance - covariance.transpose()).cwiseAbs().maxCoeff(&worst_r, &worst_c);
  if (!(asymmetry <= tolerance * scale)) {
    if (worst_r > worst_c) std::swap(worst_r, worst_c);
    return makeError(ErrorCode::kInvalidArgument,
                     "pose covariance is not symmetric: entry " + entryName(worst_r, worst_c) +
                         " is " + formatNumber(covariance(worst_r, worst_c)) + " but " +
                         entryName(worst_c, worst_r) + " is " +
                         formatNumber(covariance(worst_c, worst_r)));
  }
  const Covariance6d symmetric = 0.5 * (covariance + covariance.transpose());
  const Eigen::SelfAdjointEigenSolver<Covariance6d> solver(symmetric, Eigen::EigenvaluesOnly);
  if (solver.info() != Eigen::Success) {
    return makeError(ErrorCode::kInvalidArgument,
                     "the eigenvalues of the pose covariance could not be computed");
  }
  const Vector6d& eigenvalues = solver.eigenvalues();  // ascending
  const double largest = std::max(1.0, eigenvalues.cwiseAbs().maxCoeff());
  if (!(eigenvalues(0) >= -tolerance * largest)) {
    return makeError(ErrorCode::kInvalidArgument,
                     "pose covariance is not positive semi-definite: its smallest eigenvalue is " +
                         formatNumber(eigenvalues(0)));
  }
  return {};
}

Eigen::Isometry3d perturbationTransform(const Vector6d& delta) {
  Eigen::Isometry3d P = Eigen::Isometry3d::Identity();
  P.linear() = (Eigen::AngleAxisd(delta(5), Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(delta(4), Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(delta(3), Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  P.translation() = delta.head<3>();
  return P;
}

Result<PoseNoiseSampler> PoseNoiseSampler::create(const Covariance6d& covariance, NoiseModel model,
                                                  double tolerance) {
  if (Status status = validateCovariance(covariance, tolerance); !status.ok()) {
    return status.error();
  }
  PoseNoiseSampler sampler;
  sampler.model_ = model;
  if (model == NoiseModel::kFull) {
    // L = V sqrt(max(Lambda, 0)) rather than Cholesky: a singular covariance (a planar robot
    // with zero z, roll and pitch variance) is valid, and tiny negative eigenvalues from
    // rounding count as zero.
    const Covariance6d symmetric = 0.5 * (covariance + covariance.transpose());
    const Eigen::SelfAdjointEigenSolver<Covariance6d> solver(symmetric);
    const Vector6d sqrt_eigenvalues = solver.eigenvalues().cwiseMax(0.0).cwiseSqrt();
    sampler.factor_ = solver.eigenvectors() * sqrt_eigenvalues.asDiagonal();
  } else {
    sampler.factor_ = covariance.diagonal().cwiseMax(0.0).cwiseSqrt().asDiagonal();
  }
  // Exact when every draw is the identity: a zero covariance (kDiagonal: a zero diagonal).
  sampler.exact_ = (sampler.factor_.array() == 0.0).all();
  return sampler;
}

Vector6d PoseNoiseSampler::draw(std::mt19937_64& rng) const {
  std::normal_distribution<double> normal(0.0, 1.0);
  Vector6d z;
  for (int i = 0; i < 6; ++i) z(i) = normal(rng);
  return factor_ * z;
}

std::vector<Eigen::Isometry3d> sampleSensorPoses(const Eigen::Isometry3d& T_map_odom,
                                                 const Eigen::Isometry3d& T_odom_base,
                                                 const Eigen::Isometry3d& T_base_sensor,
                                                 const PoseNoiseSampler& sampler, int n, NoiseAt at,
                                                 std::mt19937_64& rng) {
  const Eigen::Isometry3d T_map_base = T_map_odom * T_odom_base;
  if (sampler.exact()) return {T_map_base * T_base_sensor};
  const int count = std::max(n, 1);
  std::vector<Eigen::Isometry3d> poses;
  poses.reserve(static_cast<std::size_t>(count));
  for (int i = 0; i < count; ++i) {
    const Vector6d delta = sampler.draw(rng);
    const Eigen::Isometry3d P = perturbationTransform(delta);
    if (at == NoiseAt::kOdomFrame) {
      poses.push_back(T_map_odom * P * T_odom_base * T_base_sensor);
    } else {
      Eigen::Isometry3d noisy_base = Eigen::Isometry3d::Identity();
      noisy_base.linear() = P.linear() * T_map_base.linear();
      noisy_base.translation() = T_map_base.translation() + P.translation();
      poses.push_back(noisy_base * T_base_sensor);
    }
  }
  return poses;
}

}  // namespace semmap
