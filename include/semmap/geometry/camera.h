#pragma once
// Pinhole camera model in the optical frame (x right, y down, z forward, metres).

#include <Eigen/Core>

#include "semmap/core/result.h"

namespace semmap {

/// Pinhole intrinsics of an undistorted image, in pixels.
struct PinholeIntrinsics {
  int width = 0;
  int height = 0;
  double fx = 0.0;
  double fy = 0.0;
  double cx = 0.0;
  double cy = 0.0;

  /// Ok when the sizes are positive and the focal lengths positive and finite.
  Status validate() const;

  /// The optical-frame point at pixel (u, v) with depth z_m along the optical axis.
  Eigen::Vector3f backProject(double u, double v, float z_m) const {
    return Eigen::Vector3f(static_cast<float>((u - cx) / fx) * z_m,
                           static_cast<float>((v - cy) / fy) * z_m, z_m);
  }

  /// Pixel coordinates of optical-frame point p_C (z > 0 assumed).
  Eigen::Vector2d project(const Eigen::Vector3d& p_C) const {
    return Eigen::Vector2d(fx * p_C.x() / p_C.z() + cx, fy * p_C.y() / p_C.z() + cy);
  }
};

}  // namespace semmap
