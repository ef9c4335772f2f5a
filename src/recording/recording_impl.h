#pragma once
// What the recording readers share, inside src/recording: the openers of each format and the
// helpers that turn their files into frame parts.

#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "image_io.h"
#include "semmap/recording/recording.h"

namespace semmap::recording::detail {

/// The openers, one per format; each checks the whole recording before it returns.
Result<std::unique_ptr<Recording>> openTumLayout(const std::string& dir,
                                                 const RecordingOptions& options);
Result<std::unique_ptr<Recording>> openTumBenchmark(const std::string& dir,
                                                    const RecordingOptions& options);
Result<std::unique_ptr<Recording>> openScanNet(const std::string& dir,
                                               const RecordingOptions& options);
Result<std::unique_ptr<Recording>> openRosbag(const std::string& file,
                                              const RecordingOptions& options);

/// A recording whose first pass listed its frames (info().frames of them): next() reads them
/// one at a time through read(), in order, and skip() passes over one.
class ListedRecording : public Recording {
 public:
  explicit ListedRecording(RecordingInfo info) : info_(std::move(info)) {}

  const RecordingInfo& info() const override { return info_; }

  Result<std::optional<RecordedFrame>> next() override {
    if (next_ >= info_.frames) return std::optional<RecordedFrame>();
    auto frame = read(next_);
    if (!frame) return frame.error();
    frame->position = next_;
    ++next_;
    return std::optional<RecordedFrame>(std::move(*frame));
  }

  Result<bool> skip() override {
    if (next_ >= info_.frames) return false;
    ++next_;
    return true;
  }

 protected:
  /// The listed frame at `position` (0 to info().frames - 1).
  virtual Result<RecordedFrame> read(std::size_t position) = 0;

  RecordingInfo info_;

 private:
  std::size_t next_ = 0;
};

/// A frame of `source` at `stamp_s` with the colour and depth images of the two files, as they
/// are on disk.
Result<RecordedFrame> frameOfFiles(const std::string& source, double stamp_s,
                                   const std::string& colour_path, const std::string& depth_path);

/// The two dynamic edges map -> base_footprint -> sensor of a camera pose (splitCameraPose).
std::vector<FrameEdge> cameraPoseEdges(const Eigen::Isometry3d& T_world_camera,
                                       const FrameNames& names);

/// A frame's instances from RecordingOptions::instances_dir (by the stamp string `stem`) or
/// boxes_dir (by `position`); sets frame.instances_json and frame.masks. No file for the frame
/// gives no instance.
Status attachInstances(const RecordingOptions& options, const std::string& stem,
                       std::size_t position, RecordedFrame& frame);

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

}  // namespace semmap::recording::detail
