#pragma once
// The paper's experiment 4.1 on a recorded sequence: per 3D segmentation method, the voxels it
// keeps per frame, their precision against ground truth, their recall relative to the true voxels
// of `direct`, and the time per frame. The sequence is the TUM layout's (dataset::Sequence, with
// its truth_objects.txt boxes or gt_ids/ labels) or any recording (recording/recording.h),
// scored against ScanNet's aggregated instances where the scene has them, else against the
// recording's own instance masks; the report says which.

#include <optional>
#include <string>
#include <vector>

#include "semmap/core/result.h"
#include "semmap/dataset/tum_sequence.h"
#include "semmap/eval/scannet_truth.h"
#include "semmap/recording/recording.h"
#include "semmap/segmentation/segmenter.h"

namespace semmap::eval {

/// How the `expansion` method treats the floor in the evaluation.
enum class FloorSource {
  kOff,     ///< no support plane removal
  kPose,    ///< the floor z = 0 of the world, placed in the camera frame by the frame's pose
  kRansac,  ///< fitted in each frame by RANSAC
};

/// When a voxel counts as true.
enum class VoxelTruth {
  kMajority,   ///< at least half of its points are true
  kAllPoints,  ///< every one of its points is true
  kCentre,     ///< its centre is inside the ground truth box (box truth only)
};

struct Exp1Options {
  double voxel_m = 0.02;
  std::vector<std::string> methods{"direct", "erosion", "expansion-reference", "expansion"};
  double min_pose_agreement = 0.9;  ///< frames of masks.json below this are skipped
  double truth_margin_m = 0.03;     ///< box ground truth: tolerance for depth noise
  VoxelTruth voxel_truth = VoxelTruth::kMajority;
  FloorSource floor = FloorSource::kPose;
  SegmenterOptions segmenter;  ///< voxel_m is overridden by `voxel_m`
  std::size_t max_frames = 0;  ///< 0 = all frames
  /// When set, each frame's instances are the box-only detections of this folder
  /// (readFrameBoxes), with the class and id of the sequence's first instance, instead of the
  /// masks: a box detector's input. The same frames are scored.
  std::string boxes_dir;
};

/// One method on one frame.
struct FrameScore {
  int frame = 0;
  std::size_t voxels = 0;       ///< voxels kept (world grid)
  std::size_t true_voxels = 0;  ///< of which true
  std::size_t dropped = 0;      ///< detections that kept nothing
  double ms = 0.0;              ///< time of the 3D segmentation of the frame
};

/// One method over the sequence.
struct MethodScore {
  std::string method;
  double precision = 0.0;           ///< true voxels / voxels, over all frames
  double recall = 0.0;              ///< true voxels shared with direct's / direct's true voxels
  std::optional<double> recall_gt;  ///< with per-pixel labels: share of all visible object voxels
  double voxels_mean = 0.0;         ///< voxels per frame
  std::size_t voxels_total = 0;
  double ms_mean = 0.0, ms_max = 0.0, ms_min = 0.0;
  std::vector<FrameScore> frames;
};

struct Exp1Report {
  std::string format;  ///< the recording's format (recording::formatName)
  std::string data_dir;
  std::string masks_dir;
  std::string boxes_dir;  ///< empty when the masks were used
  /// What the voxels were scored against: "labels" (the TUM layout's gt_ids/), "boxes" (its
  /// truth_objects.txt), "scannet-aggregation" (ScanNet's aggregated instances, one box per
  /// instance id) or "masks" (the recording's own instance masks as per-pixel labels: what the
  /// 3D step keeps off an instance's pixels, so direct's precision is 1 by construction).
  std::string truth;
  std::string truth_file;  ///< the aggregation file, for "scannet-aggregation"
  double voxel_m = 0.0;
  std::size_t frames_used = 0;
  std::size_t frames_skipped = 0;
  std::vector<MethodScore> methods;
};

/// Runs the experiment. Fails on an unknown method, a sequence without ground truth, or an
/// unreadable frame.
Result<Exp1Report> runExp1(const dataset::Sequence& sequence, const Exp1Options& options);

/// Runs the experiment on the frames of `recording` that have instances, at the poses of their
/// transforms (the chain from info().frame_names.map to .sensor): against the boxes of
/// `scannet` by instance id when given, else against each frame's own instance masks.
/// Exp1Options::boxes_dir and min_pose_agreement are the TUM layout's and are not read.
Result<Exp1Report> runExp1(recording::Recording& recording, const Exp1Options& options,
                           const ScanNetTruth* scannet = nullptr);

/// Runs the experiment on the recording at `path` in whichever format it has: the TUM layout as
/// a dataset::Sequence (masks from `masks_dir`), a ScanNet scene against its aggregated
/// instances when it has them (readScanNetTruth), any other recording against its masks.
Result<Exp1Report> runExp1(const std::string& path, const recording::RecordingOptions& recording,
                           const Exp1Options& options, const std::string& masks_dir = "");

/// The report as one JSON object: {"methods": {"direct": {"precision": ..., ...}, ...}, ...}.
std::string toJson(const Exp1Report& report, bool per_frame);

/// The report as a Markdown table.
std::string toTable(const Exp1Report& report);

}  // namespace semmap::eval
