#pragma once
// Reader of recorded sequences in the TUM RGB-D layout that the cabinet data uses: rgb.txt and
// depth.txt index the images, TUM3.yaml holds the intrinsics and depth factor,
// truth_cam_poses.txt the camera poses, masks/ the instance masks (NNNN_mask.png + masks.json),
// and optionally truth_objects.txt (ground-truth boxes) and gt_ids/ (per-pixel instance ids).

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "semmap/core/result.h"
#include "semmap/geometry/camera.h"
#include "semmap/segmentation/frame.h"

namespace semmap::dataset {

/// A ground-truth box: centre (m, world), yaw about world z (rad), half-extents (m) along its
/// own axes; one line `cx cy cz yaw hx hy hz` of truth_objects.txt.
struct GtBox {
  Eigen::Vector3d centre_W = Eigen::Vector3d::Zero();
  double yaw_rad = 0.0;
  Eigen::Vector3d half_extents_m = Eigen::Vector3d::Zero();

  /// Whether world point p_W lies in the box grown by margin_m on every side.
  bool contains(const Eigen::Vector3d& p_W, double margin_m) const;
};

/// One frame of a sequence: file paths and the metadata found for it.
struct SequenceFrame {
  int index = 0;  ///< position in rgb.txt from 0; names NNNN_mask.png
  std::string colour_path;
  std::string depth_path;
  std::string mask_path;    ///< empty when the mask folder has none for this frame
  std::string gt_ids_path;  ///< empty when there is no gt_ids/ image
  std::optional<Eigen::Isometry3d> T_world_camera;  ///< ground-truth pose of the optical frame
  std::optional<double> gt_pose_agreement;          ///< from masks.json, when given
};

/// A sequence's index, without the images.
struct Sequence {
  std::string dir;
  std::string masks_dir;
  PinholeIntrinsics intrinsics;  ///< width and height 0 until known (set from the first frame)
  double depth_scale = 5000.0;   ///< depth PNG units per metre
  std::vector<InstanceInfo> instances;
  std::vector<SequenceFrame> frames;
  std::vector<GtBox> gt_boxes;
};

/// Opens the sequence in `dir`, with masks from `masks_dir` (default dir/masks).
Result<Sequence> openSequence(const std::string& dir, const std::string& masks_dir = "");

/// The images of one frame, decoded.
struct LoadedFrame {
  OrganizedCloud cloud;
  InstanceMask mask;
  std::vector<std::uint32_t> gt_ids;  ///< empty without gt_ids/
};

/// Reads and decodes frame `i` of `sequence`.
Result<LoadedFrame> loadFrame(const Sequence& sequence, std::size_t i);

/// Reads the whole of a file.
Result<std::string> readFile(const std::string& path);

}  // namespace semmap::dataset
