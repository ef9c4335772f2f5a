// ScanNet's exported scenes: color/N.jpg, depth/N.png (mm), pose/N.txt (camera to world, -inf
// when tracking was lost), intrinsic/intrinsic_color.txt and intrinsic_depth.txt, and the
// instance masks instance-filt/N.png with label-filt/N.png, named through
// scannetv2-labels.combined.tsv. Colour and masks are resampled onto the depth grid.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include <nlohmann/json.hpp>

#include "recording_impl.h"
#include "semmap/core/class_registry.h"
#include "semmap/core/image_size.h"
#include "semmap/recording/scannet_labels.h"

namespace semmap::recording::detail {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

Result<Image8> readColour(const fs::path& path) {
  auto bytes = readFile(path.string());
  if (!bytes) return bytes.error();
  auto image = decodeColour(*bytes);
  if (!image) return makeError(image.error().code, path.string() + ": " + image.error().message);
  return image;
}

Result<Image16> readGrey(const fs::path& path) {
  auto bytes = readFile(path.string());
  if (!bytes) return bytes.error();
  auto image = decodeGrey(*bytes);
  if (!image) {
    return makeError(image.error().code, "cannot decode " + path.string() +
                                             " as a one-channel PNG: " + image.error().message);
  }
  return image;
}

// A 4x4 matrix of a ScanNet text file, row by row.
Result<Eigen::Matrix4d> readMatrix4(const fs::path& path) {
  auto text = readFile(path.string());
  if (!text) return text.error();
  std::istringstream in(*text);
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) {
      std::string word;
      if (!(in >> word)) {
        return makeError(ErrorCode::kInvalidArgument,
                         path.string() + ": expected a 4x4 matrix, 16 numbers");
      }
      // ScanNet writes lost poses as -inf, which operator>> does not read.
      m(r, c) = std::strtod(word.c_str(), nullptr);
    }
  }
  return m;
}

Result<PinholeIntrinsics> readIntrinsics(const fs::path& path) {
  auto m = readMatrix4(path);
  if (!m) return m.error();
  PinholeIntrinsics K;
  K.fx = (*m)(0, 0);
  K.fy = (*m)(1, 1);
  K.cx = (*m)(0, 2);
  K.cy = (*m)(1, 2);
  if (!(K.fx > 0.0) || !(K.fy > 0.0) || !std::isfinite(K.cx) || !std::isfinite(K.cy)) {
    return makeError(ErrorCode::kInvalidArgument, path.string() + ": no pinhole intrinsics");
  }
  return K;
}

// For each pixel of the depth grid, the pixel of an image of size w x h whose intrinsics are
// K_image (nearest neighbour; -1 outside).
std::vector<int> depthToImageLookup(const PinholeIntrinsics& K_depth,
                                    const PinholeIntrinsics& K_image, int w, int h) {
  std::vector<int> out(static_cast<std::size_t>(K_depth.width) * K_depth.height, -1);
  for (int v = 0; v < K_depth.height; ++v) {
    const long vi = std::lround(K_image.fy * (v - K_depth.cy) / K_depth.fy + K_image.cy);
    for (int u = 0; u < K_depth.width; ++u) {
      const long ui = std::lround(K_image.fx * (u - K_depth.cx) / K_depth.fx + K_image.cx);
      if (ui < 0 || vi < 0 || ui >= w || vi >= h) continue;
      out[static_cast<std::size_t>(v) * K_depth.width + u] = static_cast<int>(vi * w + ui);
    }
  }
  return out;
}

struct ScanNetFrame {
  std::string name;  ///< N of color/N.jpg
  fs::path colour, depth, instances, labels;
  Eigen::Isometry3d T_world_camera = Eigen::Isometry3d::Identity();
};

class ScanNetRecording : public ListedRecording {
 public:
  ScanNetRecording(std::vector<ScanNetFrame> frames, PinholeIntrinsics K_colour,
                   PinholeIntrinsics K_depth, std::map<int, std::string> labels, RecordingInfo info)
      : ListedRecording(std::move(info)),
        frames_(std::move(frames)),
        K_colour_(K_colour),
        K_depth_(K_depth),
        labels_(std::move(labels)) {}

 protected:
  Result<RecordedFrame> read(std::size_t position) override {
    const ScanNetFrame& f = frames_[position];
    RecordedFrame out;
    out.stamp_s = info_.stamps_s[position];
    out.source = f.colour.string();
    out.intrinsics = K_depth_;
    out.depth_scale = 1000.0;
    out.transforms = cameraPoseEdges(f.T_world_camera, info_.frame_names);
    auto depth = readFile(f.depth.string());
    if (!depth) return depth.error();
    out.depth = std::move(*depth);
    std::uint64_t dw = 0;
    std::uint64_t dh = 0;
    if (!peekImageSize(out.depth, dw, dh) || static_cast<int>(dw) != K_depth_.width ||
        static_cast<int>(dh) != K_depth_.height) {
      return makeError(ErrorCode::kInvalidArgument,
                       f.depth.string() + " is not a " + std::to_string(K_depth_.width) + "x" +
                           std::to_string(K_depth_.height) + " PNG as the first depth image");
    }
    // Colour onto the depth grid.
    auto colour = readColour(f.colour);
    if (!colour) return colour.error();
    const auto lookup = lookupFor(colour->width, colour->height, lookup_colour_, colour_size_);
    Image8 resampled;
    resampled.width = K_depth_.width;
    resampled.height = K_depth_.height;
    resampled.data.assign(lookup.size() * 3, 0);
    for (std::size_t k = 0; k < lookup.size(); ++k) {
      if (lookup[k] < 0) continue;
      const auto from = colour->data.begin() + static_cast<std::ptrdiff_t>(lookup[k]) * 3;
      std::copy(from, from + 3, resampled.data.begin() + static_cast<std::ptrdiff_t>(k) * 3);
    }
    auto png = encodePng(resampled);
    if (!png) return png.error();
    out.colour = std::move(*png);
    if (!f.instances.empty()) {
      if (Status s = attachMasks(f, out); !s.ok()) return s.error();
    }
    return out;
  }

 private:
  // The nearest-neighbour lookup from the depth grid into an image of w x h: through the
  // colour camera's intrinsics for an image of the colour camera's size, by scaling otherwise.
  const std::vector<int>& lookupFor(int w, int h, std::vector<int>& cache,
                                    std::pair<int, int>& cached_size) const {
    if (cached_size != std::pair{w, h}) {
      PinholeIntrinsics K = K_colour_;
      if (w != K_colour_.width || h != K_colour_.height) {
        const double sx = static_cast<double>(w) / K_depth_.width;
        const double sy = static_cast<double>(h) / K_depth_.height;
        K = PinholeIntrinsics{w,
                              h,
                              K_depth_.fx * sx,
                              K_depth_.fy * sy,
                              (K_depth_.cx + 0.5) * sx - 0.5,
                              (K_depth_.cy + 0.5) * sy - 0.5};
      }
      cache = depthToImageLookup(K_depth_, K, w, h);
      cached_size = {w, h};
    }
    return cache;
  }

  Status attachMasks(const ScanNetFrame& f, RecordedFrame& out) {
    auto inst = readGrey(f.instances);
    if (!inst) return inst.error();
    auto label = readGrey(f.labels);
    if (!label) return label.error();
    if (label->width != inst->width || label->height != inst->height) {
      return makeError(
          ErrorCode::kInvalidArgument,
          f.labels.string() + " is not a one-channel PNG the size of " + f.instances.string());
    }
    const auto lookup = lookupFor(inst->width, inst->height, lookup_mask_, mask_size_);
    Image16 ids;
    ids.width = K_depth_.width;
    ids.height = K_depth_.height;
    ids.data.assign(lookup.size(), 0);
    // Each instance's class: the label most of its pixels carry.
    std::map<int, std::map<int, std::size_t>> votes;
    for (std::size_t k = 0; k < lookup.size(); ++k) {
      if (lookup[k] < 0) continue;
      const std::uint16_t id = inst->data[static_cast<std::size_t>(lookup[k])];
      if (id == 0) continue;
      ids.data[k] = id;
      ++votes[id][label->data[static_cast<std::size_t>(lookup[k])]];
    }
    json instances = json::array();
    for (const auto& [id, count] : votes) {
      const auto best =
          std::max_element(count.begin(), count.end(),
                           [](const auto& a, const auto& b) { return a.second < b.second; });
      const auto name = labels_.find(best->first);
      if (name == labels_.end()) {
        return makeError(ErrorCode::kInvalidArgument,
                         f.labels.string() + ": label " + std::to_string(best->first) +
                             " of instance " + std::to_string(id) + " is not in the label tsv");
      }
      instances.push_back({{"id", id}, {"class", name->second}, {"score", 1.0}});
    }
    auto png = encodePng(ids);
    if (!png) return png.error();
    out.instances_json = instances.dump();
    out.masks = std::move(*png);
    return Status();
  }

  std::vector<ScanNetFrame> frames_;
  PinholeIntrinsics K_colour_;
  PinholeIntrinsics K_depth_;
  std::map<int, std::string> labels_;
  std::vector<int> lookup_colour_, lookup_mask_;
  std::pair<int, int> colour_size_{0, 0}, mask_size_{0, 0};
};

}  // namespace

Result<std::unique_ptr<Recording>> openScanNet(const std::string& dir,
                                               const RecordingOptions& options) {
  const fs::path root(dir);
  std::error_code ec;
  if (!fs::is_directory(root, ec)) return makeError(ErrorCode::kNotFound, "no folder " + dir);
  auto K_colour = readIntrinsics(root / "intrinsic" / "intrinsic_color.txt");
  if (!K_colour) return K_colour.error();
  auto K_depth = readIntrinsics(root / "intrinsic" / "intrinsic_depth.txt");
  if (!K_depth) return K_depth.error();

  // The frames: color/N.jpg in the order of N.
  std::vector<std::pair<long, std::string>> names;
  for (const auto& e : fs::directory_iterator(root / "color", ec)) {
    const std::string stem = e.path().stem().string();
    char* end = nullptr;
    const long n = std::strtol(stem.c_str(), &end, 10);
    if (e.path().extension() != ".jpg" || stem.empty() || *end != '\0' || n < 0) continue;
    names.emplace_back(n, stem);
  }
  if (ec) return makeError(ErrorCode::kIo, "cannot list " + (root / "color").string());
  std::sort(names.begin(), names.end());
  if (names.empty()) {
    return makeError(ErrorCode::kInvalidArgument, (root / "color").string() + " holds no N.jpg");
  }

  const bool masks = fs::is_directory(root / "instance-filt", ec);
  std::map<int, std::string> labels;
  if (masks) {
    const std::string tsv = findScanNetLabelTsv(dir);
    if (tsv.empty()) {
      return makeError(ErrorCode::kNotFound,
                       "instance-filt/ needs its label map scannetv2-labels.combined.tsv, in " +
                           dir + " or beside it");
    }
    auto l = readScanNetLabels(tsv, options.nyu40_labels);
    if (!l) return l.error();
    labels = std::move(l->by_id);
  } else if (!options.allow_empty) {
    return makeError(ErrorCode::kInvalidArgument,
                     dir +
                         " has no instance-filt/, so nothing would be detected; allow frames "
                         "without masks (--allow-empty; a session with a 2D segmenter finds "
                         "its own)");
  }

  RecordingInfo info;
  info.format = RecordingFormat::kScanNet;
  info.path = dir;
  info.has_masks = masks;
  std::vector<ScanNetFrame> frames;
  std::size_t with_pose = 0;
  for (const auto& [n, name] : names) {
    ScanNetFrame f;
    f.name = name;
    f.colour = root / "color" / (name + ".jpg");
    f.depth = root / "depth" / (name + ".png");
    const fs::path pose = root / "pose" / (name + ".txt");
    if (masks) {
      f.instances = root / "instance-filt" / (name + ".png");
      f.labels = root / "label-filt" / (name + ".png");
    }
    for (const fs::path* p :
         std::initializer_list<const fs::path*>{&f.depth, &pose, &f.instances, &f.labels}) {
      if (!p->empty() && !fs::is_regular_file(*p, ec)) {
        return makeError(ErrorCode::kNotFound, "frame " + name + ": no file " + p->string());
      }
    }
    auto m = readMatrix4(pose);
    if (!m) return m.error();
    if (!m->allFinite()) {
      ++info.skipped_no_pose;  // ScanNet's mark of lost tracking
      continue;
    }
    if (with_pose++ % options.every != 0) {
      ++info.skipped_every;
      continue;
    }
    const Eigen::Matrix3d R = m->topLeftCorner<3, 3>();
    if (std::fabs(R.determinant() - 1.0) > 1e-3 ||
        !(R * R.transpose()).isApprox(Eigen::Matrix3d::Identity(), 1e-3)) {
      return makeError(ErrorCode::kInvalidArgument, pose.string() + " is not a rigid transform");
    }
    f.T_world_camera.linear() = Eigen::Quaterniond(R).normalized().toRotationMatrix();
    f.T_world_camera.translation() = m->topRightCorner<3, 1>();
    frames.push_back(std::move(f));
    // ScanNet's sensor streams run at 30 Hz; frame N is N / 30 s into the scan.
    info.stamps_s.push_back(static_cast<double>(n) / 30.0);
  }
  if (frames.empty()) {
    return makeError(ErrorCode::kInvalidArgument, dir + ": no frame has a pose");
  }
  // Sizes: the depth grid from the first depth image, the colour's from the first colour one.
  auto first_depth = readFile(frames.front().depth.string());
  if (!first_depth) return first_depth.error();
  std::uint64_t w = 0;
  std::uint64_t h = 0;
  if (!peekImageSize(*first_depth, w, h)) {
    return makeError(ErrorCode::kInvalidArgument, frames.front().depth.string() + " is not a PNG");
  }
  K_depth->width = static_cast<int>(w);
  K_depth->height = static_cast<int>(h);
  auto first_colour = readColour(frames.front().colour);
  if (!first_colour) return first_colour.error();
  K_colour->width = first_colour->width;
  K_colour->height = first_colour->height;
  info.frames = frames.size();
  return std::unique_ptr<Recording>(new ScanNetRecording(std::move(frames), *K_colour, *K_depth,
                                                         std::move(labels), std::move(info)));
}

}  // namespace semmap::recording::detail
