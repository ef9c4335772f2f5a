// RANSAC fit of the support plane with PCL, constrained to planes roughly perpendicular to "up".
#include <cmath>

#include <pcl/ModelCoefficients.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/segmentation/sac_segmentation.h>

#include "semmap/segmentation/segmenter.h"

namespace semmap {

namespace {
// The fit runs on every 4th pixel of every 4th row: 19 200 points of a 640x480 frame.
constexpr int kStridePx = 4;
// A floor must hold at least this share of the sampled points.
constexpr double kMinInlierShare = 0.05;
}  // namespace

Result<Plane> fitSupportPlane(const OrganizedCloud& cloud, const SupportPlaneOptions& options) {
  auto sampled = pcl::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  for (int v = 0; v < cloud.height; v += kStridePx) {
    for (int u = 0; u < cloud.width; u += kStridePx) {
      const Eigen::Vector3f& p = cloud.points_C[static_cast<std::size_t>(v) * cloud.width + u];
      if (std::isfinite(p.z())) sampled->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
    }
  }
  if (sampled->size() < 100) {
    return makeError(ErrorCode::kNotFound, "too few points to fit a support plane");
  }
  const Eigen::Vector3f up = options.up_C.normalized().cast<float>();
  pcl::SACSegmentation<pcl::PointXYZ> sac;
  sac.setOptimizeCoefficients(true);
  sac.setModelType(pcl::SACMODEL_PERPENDICULAR_PLANE);
  sac.setMethodType(pcl::SAC_RANSAC);
  sac.setAxis(up);
  sac.setEpsAngle(options.max_tilt_deg * M_PI / 180.0);
  sac.setDistanceThreshold(options.ransac_inlier_m);
  sac.setMaxIterations(options.ransac_iterations);
  sac.setInputCloud(sampled);
  pcl::PointIndices inliers;
  pcl::ModelCoefficients coefficients;
  try {
    sac.segment(inliers, coefficients);
  } catch (const std::exception& e) {
    return makeError(ErrorCode::kInternal, std::string("support plane fit failed: ") + e.what());
  }
  if (coefficients.values.size() != 4 ||
      static_cast<double>(inliers.indices.size()) < kMinInlierShare * sampled->size()) {
    return makeError(ErrorCode::kNotFound, "no support plane found in the frame");
  }
  Eigen::Vector3d n(coefficients.values[0], coefficients.values[1], coefficients.values[2]);
  double d = coefficients.values[3];
  const double norm = n.norm();
  if (!(norm > 1e-9)) return makeError(ErrorCode::kNotFound, "degenerate support plane");
  n /= norm;
  d /= norm;
  if (n.dot(up.cast<double>()) < 0.0) {
    n = -n;
    d = -d;
  }
  return Plane{n, d};
}

}  // namespace semmap
