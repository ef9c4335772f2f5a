#pragma once
// Rigid transforms and planes. A transform T_target_source maps points expressed in `source`
// into `target`: p_target = T_target_source * p_source.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <utility>

#include "semmap/core/result.h"
#include "semmap/core/types.h"

namespace semmap {

/// Rigid transform from a translation (m) and a unit quaternion (x, y, z, w); fails on NaN, Inf
/// or a quaternion whose norm is far from 1.
Result<Eigen::Isometry3d> makeTransform(const Eigen::Vector3d& translation_m, double qx, double qy,
                                        double qz, double qw);

/// A plane n . p + d = 0 with unit normal n; points with n . p + d > 0 lie on its positive side.
struct Plane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double d = 0.0;

  /// Signed distance of p to the plane (m), positive on the normal's side.
  double signedDistance(const Eigen::Vector3d& p) const { return normal.dot(p) + d; }

  /// The same plane expressed in another frame: given the plane in `source`, returns it in
  /// `target`, where T_target_source maps source points into target.
  Plane transformed(const Eigen::Isometry3d& T_target_source) const;
};

/// The floor z = 0 of a world frame (normal +z), seen from the camera: T_world_camera is the
/// camera pose in the world. Points above the floor have positive distance.
Plane floorPlaneInCamera(const Eigen::Isometry3d& T_world_camera);

/// Splits a camera pose in the world (a handheld or recorded sensor) into the robot chain:
/// base_footprint at the camera's position on the floor z = 0 with the camera's heading, and
/// the rest from base_footprint to the sensor. Returns {T_map_base, T_base_sensor}.
std::pair<Eigen::Isometry3d, Eigen::Isometry3d> splitCameraPose(
    const Eigen::Isometry3d& T_world_camera);

/// The axis-aligned box around `box` moved by T_target_source (its eight corners), in
/// `target`; an empty box stays empty.
Aabb transformedBox(const Aabb& box, const Eigen::Isometry3f& T_target_source);

}  // namespace semmap
