#pragma once
// The refinement step of localize(): PCL's ICP aligns a frame's detection points with the map
// cells of their objects, and the covariance of the result comes from the point-to-plane
// Hessian at the optimum.

#include <vector>

#include <Eigen/Geometry>

#include "semmap/core/result.h"
#include "semmap/geometry/pose_noise.h"

namespace semmap {

/// Degrees of freedom of a pose estimate.
enum class PoseDof {
  kPlanar,  ///< x, y, yaw; z, roll and pitch fixed
  kFull,    ///< all six
};

/// ICP's settings: passes from a coarse to a fine correspondence distance.
struct RefineOptions {
  double coarse_distance_m = 0.4;  ///< correspondences farther apart are ignored, first pass
  double fine_distance_m = 0.1;    ///< the same, last pass and covariance
  int passes = 3;       ///< distances shrink geometrically from coarse to fine, in [1, 10]
  int iterations = 40;  ///< at most, per pass
  /// A pass ends early when an iteration moves the points less than this (m) and turns them
  /// less than 0.01 degree.
  double convergence_m = 1e-4;
  /// When positive, the start and every pass but the last align one point per cube of this
  /// edge (m), the mean of its points; the last pass and the covariance use every point. 0
  /// (the default): every pass uses every point. 0.05 halves a call on the demo scene but
  /// turned two to four of the recorded cabinet's answers wrong (README, Relocalization).
  double coarse_voxel_m = 0.0;
  /// Planar: start with a generalized ICP pass in 6 DoF, projected back to x, y, yaw, which
  /// slides less along flat faces than point-to-point ICP from far away.
  bool planar_gicp_start = true;
  /// Floor of the point-to-plane residual's sigma (m) in the covariance: the map's cells are
  /// quantized, so residuals smaller than this say nothing about the pose.
  double min_sigma_m = 0.005;
  int normal_neighbours = 12;  ///< cells used for each cell's normal
};

/// What refinePose() found.
struct Refinement {
  Eigen::Isometry3d T_map_P = Eigen::Isometry3d::Identity();  ///< refined pose
  /// ROS order x, y, z, roll, pitch, yaw (m^2, rad^2), translation in map axes and rotation
  /// about P's origin; zero rows and columns for axes a planar refinement does not estimate.
  Covariance6d covariance = Covariance6d::Zero();
  double fitness_m = 0.0;   ///< RMS point-to-cell distance within fine_distance_m
  std::size_t inliers = 0;  ///< points within fine_distance_m of a cell
  bool converged = false;   ///< ICP's own verdict, fine pass
  /// Per point of points_P: its distance (m) to the nearest cell, NaN beyond fine_distance_m.
  std::vector<float> distances_m;
};

/// Aligns `points_P` (in the pose frame P) placed by `T_map_P_initial` with `cells_map` (in
/// the map) by PCL's ICP (planar: a generalized ICP pass projected to x, y, yaw, then ICP with
/// TransformationEstimation2D; full: generalized ICP). Fails
/// with kInvalidArgument on fewer than 6 points or cells, and kUnprocessable when fewer than 6
/// points end within fine_distance_m of a cell or the Hessian is singular.
Result<Refinement> refinePose(const std::vector<Eigen::Vector3f>& points_P,
                              const std::vector<Eigen::Vector3f>& cells_map,
                              const Eigen::Isometry3d& T_map_P_initial, PoseDof dof,
                              const RefineOptions& options = {});

}  // namespace semmap
