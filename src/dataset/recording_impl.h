#pragma once
// What the recording readers share, inside src/dataset: the openers of each format and the
// helpers that turn images into frame parts. OpenCV stays here.

#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "semmap/dataset/recording.h"

namespace semmap::dataset::detail {

/// The openers, one per format; each checks the whole recording before it returns.
Result<std::unique_ptr<Recording>> openTumLayout(const std::string& dir,
                                                 const RecordingOptions& options);
Result<std::unique_ptr<Recording>> openTumBenchmark(const std::string& dir,
                                                    const RecordingOptions& options);
Result<std::unique_ptr<Recording>> openScanNet(const std::string& dir,
                                               const RecordingOptions& options);
Result<std::unique_ptr<Recording>> openRosbag(const std::string& file,
                                              const RecordingOptions& options);

/// PNG bytes of an 8-bit (grey, BGR) or 16-bit image; fails when OpenCV cannot encode it.
Result<std::string> encodePng(const cv::Mat& image);

/// The two dynamic edges map -> base_footprint -> sensor of a camera pose (splitCameraPose).
std::vector<FrameEdge> cameraPoseEdges(const Eigen::Isometry3d& T_world_camera,
                                       const FrameNames& names);

/// A frame's instances from RecordingOptions::instances_dir (by the stamp string `stem`) or
/// boxes_dir (by `position`); sets frame.instances and frame.masks for an image of
/// width x height. No file for the frame gives no instance.
Status attachInstances(const RecordingOptions& options, const std::string& stem,
                       std::size_t position, int width, int height, RecordedFrame& frame);

/// Ok when the options give the frames instances or allow frames without any.
Status checkMaskSource(const RecordingOptions& options, const std::string& format);

/// Linear interpolation of translation and slerp of rotation between two poses; t in [0, 1].
Eigen::Isometry3d interpolatePose(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, double t);

/// A stamped pose of a TUM-format trajectory (`stamp tx ty tz qx qy qz qw`).
struct StampedPose {
  double stamp_s = 0.0;
  Eigen::Isometry3d T_world_camera = Eigen::Isometry3d::Identity();
};

/// Reads a TUM-format trajectory file, sorted by stamp.
Result<std::vector<StampedPose>> readTrajectory(const std::string& path);

/// The pose at `stamp_s`, interpolated between the samples around it, when both are within
/// max_gap_s of it (or one sample is that close and the stamp lies outside the trajectory).
std::optional<Eigen::Isometry3d> poseAt(const std::vector<StampedPose>& trajectory, double stamp_s,
                                        double max_gap_s);

}  // namespace semmap::dataset::detail
