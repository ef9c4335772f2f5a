#include "semmap/localization/refine.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <tuple>
#include <unordered_map>
#include <vector>

#include <pcl/features/normal_3d.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/gicp.h>
#include <pcl/registration/icp.h>
#include <pcl/registration/transformation_estimation_2D.h>
#include <Eigen/Eigenvalues>

#include "direct_kdtree.h"
#include "semmap/core/types.h"

namespace semmap {
namespace {

using Point = pcl::PointXYZ;
using Cloud = pcl::PointCloud<Point>;

Cloud::Ptr toCloud(const std::vector<Eigen::Vector3f>& points, const Eigen::Isometry3f& T) {
  Cloud::Ptr cloud(new Cloud);
  cloud->reserve(points.size());
  for (const Eigen::Vector3f& p : points) {
    const Eigen::Vector3f q = T * p;
    cloud->push_back(Point(q.x(), q.y(), q.z()));
  }
  return cloud;
}

// One ICP pass from T_map_P; returns the pose after it and whether ICP converged.
std::pair<Eigen::Isometry3d, bool> icpPass(const std::vector<Eigen::Vector3f>& points_P,
                                           const std::vector<Eigen::Vector3f>& cells_map,
                                           const Eigen::Isometry3d& T_map_P, PoseDof dof,
                                           double max_distance_m, int iterations,
                                           double convergence_m, bool gicp) {
  // Both clouds about P's origin, so that ICP's rotations turn about it: dropping a planar
  // pass's roll and pitch then leaves its translation meaningful.
  const Eigen::Isometry3d T_O_map(Eigen::Translation3d(-T_map_P.translation()));
  Cloud::Ptr source = toCloud(points_P, (T_O_map * T_map_P).cast<float>());
  Cloud::Ptr target = toCloud(cells_map, T_O_map.cast<float>());
  constexpr double kConvergenceRad = 0.01 * M_PI / 180.0;
  std::unique_ptr<pcl::IterativeClosestPoint<Point, Point>> icp;
  if (dof == PoseDof::kPlanar && !gicp) {
    icp = std::make_unique<pcl::IterativeClosestPoint<Point, Point>>();
    // x, y and yaw only: the map's z = 0 is the floor, as the estimator expects.
    icp->setTransformationEstimation(
        std::make_shared<pcl::registration::TransformationEstimation2D<Point, Point>>());
    // ICP compares an iteration's squared translation, and the cosine of its rotation.
    icp->setTransformationEpsilon(convergence_m * convergence_m);
    icp->setTransformationRotationEpsilon(std::cos(kConvergenceRad));
  } else {
    auto g = std::make_unique<pcl::GeneralizedIterativeClosestPoint<Point, Point>>();
    // GICP compares each translation element with the epsilon and the rotation with its own.
    g->setTransformationEpsilon(convergence_m);
    g->setRotationEpsilon(kConvergenceRad);
    // Its covariances need this many neighbours in each cloud (PCL's default is 20).
    const std::size_t fewest = std::min(source->size(), target->size());
    g->setCorrespondenceRandomness(static_cast<int>(std::min<std::size_t>(20, fewest)));
    icp = std::move(g);
  }
  icp->setMaxCorrespondenceDistance(max_distance_m);
  icp->setMaximumIterations(iterations);
  icp->setEuclideanFitnessEpsilon(1e-12);
  icp->setInputSource(source);
  icp->setInputTarget(target);
  icp->setSearchMethodSource(std::make_shared<DirectKdTree>());
  icp->setSearchMethodTarget(std::make_shared<DirectKdTree>());
  Cloud aligned;
  icp->align(aligned);
  const Eigen::Matrix4d delta = icp->getFinalTransformation().cast<double>();
  Eigen::Isometry3d D = Eigen::Isometry3d::Identity();
  D.linear() = Eigen::Quaterniond(Eigen::Matrix3d(delta.topLeftCorner<3, 3>()))
                   .normalized()
                   .toRotationMatrix();
  D.translation() = delta.topRightCorner<3, 1>();
  Eigen::Isometry3d T = T_O_map.inverse() * D * T_O_map * T_map_P;
  if (dof == PoseDof::kPlanar) {
    // Keep the result exactly planar: P's heading on the floor, its position on z = 0, with
    // z, roll and pitch as they were.
    const Eigen::Vector3d x_axis = T.linear().col(0);
    const double yaw = std::atan2(x_axis.y(), x_axis.x());
    const double yaw0 = std::atan2(T_map_P.linear()(1, 0), T_map_P.linear()(0, 0));
    Eigen::Isometry3d P = T_map_P;
    P.prerotate(Eigen::AngleAxisd(yaw - yaw0, Eigen::Vector3d::UnitZ()));
    P.translation() =
        Eigen::Vector3d(T.translation().x(), T.translation().y(), T_map_P.translation().z());
    T = P;
  }
  return {T, icp->hasConverged()};
}

// One point per cube of edge `edge_m`, the mean of the points in it, in first-seen order.
std::vector<Eigen::Vector3f> thinned(const std::vector<Eigen::Vector3f>& points, double edge_m) {
  std::unordered_map<VoxelKey, std::size_t> slot;
  std::vector<Eigen::Vector3f> sum;
  std::vector<int> count;
  const auto edge = static_cast<float>(edge_m);
  for (const Eigen::Vector3f& p : points) {
    const auto [it, fresh] = slot.try_emplace(voxelKeyOf(p, edge), sum.size());
    if (fresh) {
      sum.push_back(Eigen::Vector3f::Zero());
      count.push_back(0);
    }
    sum[it->second] += p;
    ++count[it->second];
  }
  for (std::size_t i = 0; i < sum.size(); ++i) sum[i] /= static_cast<float>(count[i]);
  return sum;
}

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d S;
  S << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return S;
}

}  // namespace

Result<Refinement> refinePose(const std::vector<Eigen::Vector3f>& points_P,
                              const std::vector<Eigen::Vector3f>& cells_map,
                              const Eigen::Isometry3d& T_map_P_initial, PoseDof dof,
                              const RefineOptions& options) {
  constexpr std::size_t kMinPoints = 6;
  if (points_P.size() < kMinPoints || cells_map.size() < kMinPoints) {
    return makeError(ErrorCode::kInvalidArgument,
                     "the refinement needs at least 6 points and 6 cells, got " +
                         std::to_string(points_P.size()) + " and " +
                         std::to_string(cells_map.size()));
  }
  if (!(options.fine_distance_m > 0.0) || !(options.coarse_distance_m > 0.0) ||
      options.iterations < 1 || !(options.convergence_m > 0.0) ||
      !(options.coarse_voxel_m >= 0.0) || options.normal_neighbours < 3 || options.passes < 1 ||
      options.passes > 10) {
    return makeError(ErrorCode::kInvalidArgument, "refine options out of range");
  }
  Cloud::Ptr target = toCloud(cells_map, Eigen::Isometry3f::Identity());

  Refinement out;
  Eigen::Isometry3d T = T_map_P_initial;
  bool converged = false;
  const std::vector<Eigen::Vector3f> coarse =
      options.coarse_voxel_m > 0.0 ? thinned(points_P, options.coarse_voxel_m) : points_P;
  const std::vector<Eigen::Vector3f>& early = coarse.size() >= kMinPoints ? coarse : points_P;
  if (dof == PoseDof::kPlanar && options.planar_gicp_start) {
    T = icpPass(early, cells_map, T, dof, options.coarse_distance_m, options.iterations,
                options.convergence_m, true)
            .first;
  }
  for (int pass = 0; pass < options.passes; ++pass) {
    const double f = options.passes == 1 ? 1.0 : static_cast<double>(pass) / (options.passes - 1);
    const double distance_m = options.coarse_distance_m *
                              std::pow(options.fine_distance_m / options.coarse_distance_m, f);
    const bool last = pass + 1 == options.passes;
    std::tie(T, converged) = icpPass(last ? points_P : early, cells_map, T, dof, distance_m,
                                     options.iterations, options.convergence_m, false);
  }
  out.T_map_P = T;
  out.converged = converged;

  // The covariance: point-to-plane residuals r_i = n_i . (q_i - t_i) about the optimum, with
  // the perturbation of NoiseAt::kRobotPose (translation in map axes, rotation about P's origin).
  pcl::NormalEstimation<Point, pcl::Normal> ne;
  const auto tree = std::make_shared<DirectKdTree>();
  ne.setInputCloud(target);
  ne.setSearchMethod(tree);
  ne.setKSearch(options.normal_neighbours);
  pcl::PointCloud<pcl::Normal> normals;
  ne.compute(normals);

  DirectKdTree kd;
  kd.setInputCloud(target);
  const Eigen::Vector3d centre = out.T_map_P.translation();
  Covariance6d H = Covariance6d::Zero();
  double sum_r2 = 0.0, sum_d2 = 0.0;
  std::size_t planar_terms = 0;
  std::vector<int> index(1);
  std::vector<float> dist2(1);
  const double fine2 = options.fine_distance_m * options.fine_distance_m;
  out.distances_m.assign(points_P.size(), std::nanf(""));
  for (std::size_t i = 0; i < points_P.size(); ++i) {
    const Eigen::Vector3d q = out.T_map_P * points_P[i].cast<double>();
    const Point qp(static_cast<float>(q.x()), static_cast<float>(q.y()), static_cast<float>(q.z()));
    if (kd.nearestKSearch(qp, 1, index, dist2) < 1 || dist2[0] > fine2) continue;
    ++out.inliers;
    sum_d2 += dist2[0];
    out.distances_m[i] = std::sqrt(dist2[0]);
    const pcl::Normal& nn = normals[static_cast<std::size_t>(index[0])];
    const Eigen::Vector3d n(nn.normal_x, nn.normal_y, nn.normal_z);
    if (!n.allFinite() || n.norm() < 0.5) continue;
    const Eigen::Vector3d t = cells_map[static_cast<std::size_t>(index[0])].cast<double>();
    Eigen::Matrix<double, 1, 6> J;
    J.head<3>() = n.transpose();
    J.tail<3>() = -n.transpose() * skew(q - centre);
    H += J.transpose() * J;
    const double r = n.dot(q - t);
    sum_r2 += r * r;
    ++planar_terms;
  }
  if (out.inliers < kMinPoints) {
    return makeError(ErrorCode::kUnprocessable,
                     "only " + std::to_string(out.inliers) +
                         " detection points end near a map cell after the refinement");
  }
  out.fitness_m = std::sqrt(sum_d2 / static_cast<double>(out.inliers));
  const std::vector<int> axes =
      dof == PoseDof::kPlanar ? std::vector<int>{0, 1, 5} : std::vector<int>{0, 1, 2, 3, 4, 5};
  const int k = static_cast<int>(axes.size());
  if (planar_terms <= static_cast<std::size_t>(k)) {
    return makeError(ErrorCode::kUnprocessable, "too few point-to-plane terms for a covariance");
  }
  Eigen::MatrixXd Hs(k, k);
  for (int a = 0; a < k; ++a) {
    for (int b = 0; b < k; ++b) Hs(a, b) = H(axes[a], axes[b]);
  }
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(Hs);
  if (eig.info() != Eigen::Success ||
      eig.eigenvalues().minCoeff() <= 1e-9 * eig.eigenvalues().maxCoeff()) {
    return makeError(ErrorCode::kUnprocessable,
                     "the detections do not constrain every axis of the pose (singular Hessian)");
  }
  const double sigma2 = std::max(sum_r2 / static_cast<double>(planar_terms - k),
                                 options.min_sigma_m * options.min_sigma_m);
  const Eigen::MatrixXd C = sigma2 * eig.eigenvectors() *
                            eig.eigenvalues().cwiseInverse().asDiagonal() *
                            eig.eigenvectors().transpose();
  for (int a = 0; a < k; ++a) {
    for (int b = 0; b < k; ++b) out.covariance(axes[a], axes[b]) = C(a, b);
  }
  return out;
}

}  // namespace semmap
