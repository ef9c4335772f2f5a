#pragma once
// The index of a recorded sequence in the TUM RGB-D layout that the cabinet data uses: rgb.txt
// and depth.txt index the images, TUM3.yaml holds the intrinsics and depth factor,
// truth_cam_poses.txt the camera poses, masks/ the instance masks (NNNN_mask.png with
// masks.json), and optionally truth_objects.txt (ground-truth boxes) and gt_ids/ (per-pixel
// instance ids). Reading it opens no image; dataset/tum_sequence.h decodes the frames.

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "semmap/core/result.h"
#include "semmap/geometry/camera.h"
#include "semmap/geometry/frame_tree.h"
#include "semmap/recording/recording.h"

namespace semmap::recording {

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
struct TumLayout {
  std::string dir;
  std::string masks_dir;
  PinholeIntrinsics intrinsics;  ///< width and height 0 when TUM3.yaml does not say
  double depth_scale = 5000.0;   ///< depth PNG units per metre
  /// masks.json's "instances", the list every mask's ids refer to, as the API takes it (JSON).
  std::string instances_json = "[]";
  std::vector<SequenceFrame> frames;
  std::vector<GtBox> gt_boxes;
};

/// Reads the index of the sequence in `dir`, with masks from `masks_dir` (default dir/masks).
Result<TumLayout> readTumLayout(const std::string& dir, const std::string& masks_dir = "");

/// Frame i of the layout as a recorded frame at `stamp_s`, its pose as the dynamic edges
/// names.map -> names.base_footprint -> names.sensor. Fails when the frame has no ground-truth
/// pose or a file cannot be read.
Result<RecordedFrame> recordedFrame(const TumLayout& layout, std::size_t i, double stamp_s,
                                    const FrameNames& names);

/// One box of a 2D detector, in pixels: x, y of the top-left corner, width, height, score.
struct BoxDetection {
  double x = 0.0, y = 0.0, width = 0.0, height = 0.0;
  float score = 1.0f;
};

/// The boxes of frame `index` in `dir`: the file named NNNN_*.txt (the cabinet's
/// bbox_2d_yolov2/), one line `x y w h score` per box. No file gives no box; a malformed line
/// is an error.
Result<std::vector<BoxDetection>> readFrameBoxes(const std::string& dir, int index);

}  // namespace semmap::recording
