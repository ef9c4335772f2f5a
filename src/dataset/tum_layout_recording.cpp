// The cabinet folder's own layout (see tum_sequence.h) as a Recording: frame i of rgb.txt has
// stamp i * frame_period_s, as `semmap replay` has always posted it.
#include <filesystem>

#include "recording_impl.h"
#include "semmap/core/image_size.h"
#include "semmap/dataset/tum_sequence.h"

namespace semmap::dataset::detail {

namespace {

namespace fs = std::filesystem;

class TumLayoutRecording : public Recording {
 public:
  TumLayoutRecording(Sequence sequence, std::vector<std::size_t> frames, RecordingInfo info)
      : sequence_(std::move(sequence)), frames_(std::move(frames)), info_(std::move(info)) {}

  const RecordingInfo& info() const override { return info_; }

  Result<std::optional<RecordedFrame>> next() override {
    if (next_ >= frames_.size()) return std::optional<RecordedFrame>();
    const SequenceFrame& f = sequence_.frames[frames_[next_]];
    RecordedFrame out;
    out.position = next_;
    out.stamp_s = info_.stamps_s[next_];
    out.source = f.colour_path;
    auto colour = readFile(f.colour_path);
    if (!colour) return colour.error();
    auto depth = readFile(f.depth_path);
    if (!depth) return depth.error();
    out.colour = std::move(*colour);
    out.depth = std::move(*depth);
    if (!f.mask_path.empty()) {
      auto masks = readFile(f.mask_path);
      if (!masks) return masks.error();
      out.masks = std::move(*masks);
      out.instances = sequence_.instances;
    }
    out.intrinsics = sequence_.intrinsics;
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
    out.depth_scale = sequence_.depth_scale;
    out.transforms = cameraPoseEdges(*f.T_world_camera, info_.frame_names);
    ++next_;
    return std::optional<RecordedFrame>(std::move(out));
  }

  Result<bool> skip() override {
    if (next_ >= frames_.size()) return false;
    ++next_;
    return true;
  }

 private:
  Sequence sequence_;
  std::vector<std::size_t> frames_;  ///< indices into sequence_.frames, in order
  RecordingInfo info_;
  std::size_t next_ = 0;
};

}  // namespace

Result<std::unique_ptr<Recording>> openTumLayout(const std::string& dir,
                                                 const RecordingOptions& options) {
  auto seq = openSequence(dir, options.masks_dir);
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

}  // namespace semmap::dataset::detail
