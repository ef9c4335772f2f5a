#include "semmap/geometry/transform.h"

#include <cmath>

namespace semmap {

Result<Eigen::Isometry3d> makeTransform(const Eigen::Vector3d& translation_m, double qx, double qy,
                                        double qz, double qw) {
  if (!translation_m.allFinite() || !std::isfinite(qx) || !std::isfinite(qy) ||
      !std::isfinite(qz) || !std::isfinite(qw)) {
    return makeError(ErrorCode::kInvalidArgument, "transform has a NaN or infinite component");
  }
  Eigen::Quaterniond q(qw, qx, qy, qz);
  const double norm = q.norm();
  // Recorded poses are written with 4 decimals, so allow that much slack before normalizing.
  if (std::fabs(norm - 1.0) > 1e-2) {
    return makeError(ErrorCode::kInvalidArgument, "quaternion is not of unit norm");
  }
  q.normalize();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = q.toRotationMatrix();
  T.translation() = translation_m;
  return T;
}

Plane Plane::transformed(const Eigen::Isometry3d& T_target_source) const {
  Plane out;
  out.normal = T_target_source.linear() * normal;
  // A point on the plane: -d * n (source); it maps to T * (-d n) in target.
  const Eigen::Vector3d on_plane = T_target_source * (-d * normal);
  out.d = -out.normal.dot(on_plane);
  return out;
}

Plane floorPlaneInCamera(const Eigen::Isometry3d& T_world_camera) {
  return Plane{Eigen::Vector3d::UnitZ(), 0.0}.transformed(T_world_camera.inverse());
}

std::pair<Eigen::Isometry3d, Eigen::Isometry3d> splitCameraPose(
    const Eigen::Isometry3d& T_world_camera) {
  // Heading: the optical axis on the floor; looking straight down, the image's up direction.
  const Eigen::Matrix3d R = T_world_camera.linear();
  Eigen::Vector2d forward(R(0, 2), R(1, 2));
  if (forward.norm() < 1e-6) forward = Eigen::Vector2d(-R(0, 1), -R(1, 1));
  const double yaw = std::atan2(forward.y(), forward.x());
  Eigen::Isometry3d T_world_base = Eigen::Isometry3d::Identity();
  T_world_base.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T_world_base.translation() =
      Eigen::Vector3d(T_world_camera.translation().x(), T_world_camera.translation().y(), 0.0);
  return {T_world_base, T_world_base.inverse() * T_world_camera};
}

Aabb transformedBox(const Aabb& box, const Eigen::Isometry3f& T_target_source) {
  Aabb out;
  if (box.empty()) return out;
  for (int corner = 0; corner < 8; ++corner) {
    const Eigen::Vector3f p((corner & 1) ? box.max.x() : box.min.x(),
                            (corner & 2) ? box.max.y() : box.min.y(),
                            (corner & 4) ? box.max.z() : box.min.z());
    out.extend(T_target_source * p);
  }
  return out;
}

}  // namespace semmap
