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

/// One box of a 2D detector, in pixels: x, y of the top-left corner, width, height, score.
struct BoxDetection {
  double x = 0.0, y = 0.0, width = 0.0, height = 0.0;
  float score = 1.0f;
};

/// The boxes of frame `index` in `dir`: the file named NNNN_*.txt (the cabinet's
/// bbox_2d_yolov2/), one line `x y w h score` per box. No file gives no box; a malformed line
/// is an error.
Result<std::vector<BoxDetection>> readFrameBoxes(const std::string& dir, int index);

/// Box-only instances (ids first_id, first_id + 1, ...; class `class_name`) of `boxes` as the
/// frame's mask: the ids stay 0, each instance holds its box (clipped to the image).
InstanceMask boxInstances(const std::vector<BoxDetection>& boxes, const std::string& class_name,
                          std::uint32_t first_id, int width, int height);

}  // namespace semmap::dataset
