// The cabinet folder's own layout (see tum_layout.h) as a Recording: frame i of rgb.txt has
// stamp i * frame_period_s, as `semmap replay` has always posted it.
#include <filesystem>

#include "recording_impl.h"
#include "semmap/core/image_size.h"
#include "semmap/recording/tum_layout.h"

namespace semmap::recording::detail {

namespace {

namespace fs = std::filesystem;

class TumLayoutRecording : public ListedRecording {
 public:
  TumLayoutRecording(TumLayout sequence, std::vector<std::size_t> frames, RecordingInfo info)
      : ListedRecording(std::move(info)),
        sequence_(std::move(sequence)),
        frames_(std::move(frames)) {}

 protected:
  Result<RecordedFrame> read(std::size_t position) override {
    return recordedFrame(sequence_, frames_[position], info_.stamps_s[position], info_.frame_names);
  }

 private:
  TumLayout sequence_;
  std::vector<std::size_t> frames_;  ///< indices into sequence_.frames, in order
};

}  // namespace

}  // namespace semmap::recording::detail

namespace semmap::recording {

Result<RecordedFrame> recordedFrame(const TumLayout& layout, std::size_t i, double stamp_s,
                                    const FrameNames& names) {
  if (i >= layout.frames.size()) {
    return makeError(ErrorCode::kOutOfRange, "the sequence has " +
                                                 std::to_string(layout.frames.size()) +
                                                 " frames, not " + std::to_string(i + 1));
  }
  const SequenceFrame& f = layout.frames[i];
  if (!f.T_world_camera) {
    return makeError(ErrorCode::kNotFound,
                     "frame " + std::to_string(f.index) + " has no ground-truth pose");
  }
  auto read = detail::frameOfFiles(f.colour_path, stamp_s, f.colour_path, f.depth_path);
  if (!read) return read.error();
  RecordedFrame& out = *read;
  out.position = i;
  if (!f.mask_path.empty()) {
    auto masks = readFile(f.mask_path);
    if (!masks) return masks.error();
    out.masks = std::move(*masks);
    out.instances_json = layout.instances_json;
  }
  out.intrinsics = layout.intrinsics;
  if (out.intrinsics.width == 0 || out.intrinsics.height == 0) {
    // TUM3.yaml does not say; the depth image does.
    std::uint64_t w = 0;
    std::uint64_t h = 0;
    if (!peekImageSize(out.depth, w, h)) {
      return makeError(ErrorCode::kInvalidArgument, f.depth_path + " is not a PNG or PNM image");
    }
    out.intrinsics.width = static_cast<int>(w);
    out.intrinsics.height = static_cast<int>(h);
  }
  out.depth_scale = layout.depth_scale;
  out.transforms = detail::cameraPoseEdges(*f.T_world_camera, names);
  return read;
}

}  // namespace semmap::recording

namespace semmap::recording::detail {

Result<std::unique_ptr<Recording>> openTumLayout(const std::string& dir,
                                                 const RecordingOptions& options) {
  auto seq = readTumLayout(dir, options.masks_dir);
  if (!seq) return seq.error();
  RecordingInfo info;
  info.format = RecordingFormat::kTum;
  info.path = dir;
  std::vector<std::size_t> frames;
  std::error_code ec;
  for (std::size_t i = 0; i < seq->frames.size(); ++i) {
    const SequenceFrame& f = seq->frames[i];
    for (const std::string* p : {&f.colour_path, &f.depth_path, &f.mask_path}) {
      if (!p->empty() && !fs::is_regular_file(*p, ec)) {
        return makeError(ErrorCode::kNotFound,
                         "frame " + std::to_string(f.index) + ": no file " + *p);
      }
    }
    if (!f.T_world_camera) {
      ++info.skipped_no_pose;
      continue;
    }
    if (i % options.every != 0) {
      ++info.skipped_every;
      continue;
    }
    if (!f.mask_path.empty()) info.has_masks = true;
    frames.push_back(i);
    info.stamps_s.push_back(options.frame_period_s * static_cast<double>(i));
  }
  info.frames = frames.size();
  return std::unique_ptr<Recording>(
      new TumLayoutRecording(std::move(*seq), std::move(frames), std::move(info)));
}

}  // namespace semmap::recording::detail
