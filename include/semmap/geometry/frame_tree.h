#pragma once
// The frame tree of a session (paper section 3.2, equation 1): named frames joined by rigid
// transforms, each frame with at most one parent and no loops. Static transforms last for the
// session; dynamic ones are those of the current frame and are replaced by the next frame's.

#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Geometry>

#include "semmap/core/result.h"

namespace semmap {

/// The frames fusion composes, map -> odom -> base_footprint -> base_link -> sensor (REP 105
/// names by default). The floor is z = 0 in base_footprint.
struct FrameNames {
  std::string map = "map";
  std::string odom = "odom";
  std::string base_footprint = "base_footprint";
  std::string base_link = "base_link";
  std::string sensor = "camera_optical_frame";
};

/// Ok when every name is a valid frame name (see validFrameName) and the five are distinct.
Status validate(const FrameNames& names);

/// A frame name: 1 to 128 characters from [A-Za-z0-9_/.-], not starting or ending with '/'.
bool validFrameName(std::string_view name);

/// Ok when T is finite, its rotation orthonormal with determinant +1 within `tolerance`, and its
/// last row (0, 0, 0, 1). The message says which test failed.
Status validateRigid(const Eigen::Isometry3d& T, double tolerance = 1e-6);

/// One edge of the tree: T_parent_child maps points of `child` into `parent`.
struct FrameEdge {
  std::string parent;
  std::string child;
  Eigen::Isometry3d T_parent_child = Eigen::Isometry3d::Identity();
  bool is_static = true;
};

class FrameTree {
 public:
  /// Sets a transform that holds for the whole session. Setting the same parent -> child edge
  /// again replaces it. Fails on invalid names, a non-rigid or non-finite transform, a child that
  /// already has another parent, an edge that would close a loop (including parent == child),
  /// and an edge that exists as a dynamic one.
  Status setStatic(const std::string& parent, const std::string& child,
                   const Eigen::Isometry3d& T_parent_child);

  /// Sets a transform of the current frame, with the same checks as setStatic; fails when the
  /// edge exists as a static one.
  Status setDynamic(const std::string& parent, const std::string& child,
                    const Eigen::Isometry3d& T_parent_child);

  /// Removes every dynamic edge (before the next frame's are set).
  void clearDynamic();

  /// Whether `name` appears in any edge.
  bool hasFrame(std::string_view name) const;

  /// T_target_source, composed along the tree path between the two frames (up from source to
  /// the common ancestor, down to target). Identity when target == source and the frame exists.
  /// kNotFound for an unknown frame or frames in different trees.
  Result<Eigen::Isometry3d> lookup(const std::string& target, const std::string& source) const;

  /// Every edge, static ones first, each group in insertion order.
  std::vector<FrameEdge> edges() const;

 private:
  std::vector<FrameEdge> edges_;
};

}  // namespace semmap
