// The TUM RGB-D benchmark as published: rgb/ and depth/ named by timestamp, rgb.txt and
// depth.txt, groundtruth.txt at 100 Hz, the camera named by the folder (freiburg1/2/3).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <sstream>

#include "recording_impl.h"
#include "semmap/recording/tum_layout.h"

namespace semmap::recording::detail {

namespace {

namespace fs = std::filesystem;

struct Stamped {
  double stamp_s = 0.0;
  std::string file;  ///< relative to the folder
  int line = 0;
};

// "timestamp filename" lines; '#' lines skipped.
Result<std::vector<Stamped>> readStampList(const fs::path& path) {
  auto text = readFile(path.string());
  if (!text) return text.error();
  std::vector<Stamped> out;
  std::istringstream in(*text);
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (line.find_first_not_of(" \t\r") == std::string::npos || line[0] == '#') continue;
    std::istringstream ls(line);
    Stamped s;
    s.line = n;
    if (!(ls >> s.stamp_s >> s.file) || !std::isfinite(s.stamp_s)) {
      return makeError(ErrorCode::kInvalidArgument,
                       path.string() + ":" + std::to_string(n) + ": expected \"timestamp file\"");
    }
    out.push_back(std::move(s));
  }
  return out;
}

// The benchmark's published intrinsics of its three Kinects (the "ROS default" for freiburg3,
// which its images were registered with), 640 x 480, depth factor 5000.
std::optional<PinholeIntrinsics> cameraOfFolder(const std::string& name) {
  if (name.find("freiburg1") != std::string::npos)
    return PinholeIntrinsics{640, 480, 517.3, 516.5, 318.6, 255.3};
  if (name.find("freiburg2") != std::string::npos)
    return PinholeIntrinsics{640, 480, 520.9, 521.0, 325.1, 249.7};
  if (name.find("freiburg3") != std::string::npos)
    return PinholeIntrinsics{640, 480, 535.4, 539.2, 320.1, 247.6};
  return std::nullopt;
}

// Camera.fx/fy/cx/cy/width/height and DepthMapFactor of an OpenCV-style YAML file.
Result<std::pair<PinholeIntrinsics, double>> readCameraYaml(const std::string& path) {
  auto text = readFile(path);
  if (!text) return text.error();
  std::map<std::string, double> numbers;
  std::istringstream in(*text);
  std::string line;
  while (std::getline(in, line)) {
    const auto colon = line.find(':');
    if (line.empty() || line[0] == '#' || line[0] == '%' || colon == std::string::npos) continue;
    const std::string value = line.substr(colon + 1);
    char* end = nullptr;
    const double v = std::strtod(value.c_str(), &end);
    if (end != value.c_str()) numbers[line.substr(0, colon)] = v;
  }
  PinholeIntrinsics K{640, 480, 0, 0, 0, 0};
  for (auto [key, out] : {std::pair{"Camera.fx", &K.fx}, std::pair{"Camera.fy", &K.fy},
                          std::pair{"Camera.cx", &K.cx}, std::pair{"Camera.cy", &K.cy}}) {
    if (numbers.count(key) == 0) {
      return makeError(ErrorCode::kInvalidArgument, path + " has no " + key);
    }
    *out = numbers.at(key);
  }
  if (numbers.count("Camera.width")) K.width = static_cast<int>(numbers.at("Camera.width"));
  if (numbers.count("Camera.height")) K.height = static_cast<int>(numbers.at("Camera.height"));
  if (Status s = K.validate(); !s.ok())
    return makeError(s.error().code, path + ": " + s.error().message);
  const double factor = numbers.count("DepthMapFactor") ? numbers.at("DepthMapFactor") : 5000.0;
  return std::pair{K, factor};
}

// associate.py's matching: every colour-depth pair closer than max_gap_s, closest first, each
// image used once; the pairs in colour order.
std::vector<std::pair<std::size_t, std::size_t>> associate(const std::vector<Stamped>& colour,
                                                           const std::vector<Stamped>& depth,
                                                           double max_gap_s) {
  std::vector<std::size_t> by_stamp(depth.size());
  for (std::size_t k = 0; k < depth.size(); ++k) by_stamp[k] = k;
  std::sort(by_stamp.begin(), by_stamp.end(),
            [&](std::size_t a, std::size_t b) { return depth[a].stamp_s < depth[b].stamp_s; });
  struct Candidate {
    double gap_s;
    std::size_t c, d;
  };
  std::vector<Candidate> candidates;
  for (std::size_t c = 0; c < colour.size(); ++c) {
    const double t = colour[c].stamp_s;
    auto it = std::lower_bound(by_stamp.begin(), by_stamp.end(), t - max_gap_s,
                               [&](std::size_t k, double s) { return depth[k].stamp_s < s; });
    for (; it != by_stamp.end() && depth[*it].stamp_s <= t + max_gap_s; ++it) {
      candidates.push_back({std::fabs(depth[*it].stamp_s - t), c, *it});
    }
  }
  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const Candidate& a, const Candidate& b) { return a.gap_s < b.gap_s; });
  std::vector<bool> used_c(colour.size(), false);
  std::vector<bool> used_d(depth.size(), false);
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  for (const Candidate& k : candidates) {
    if (used_c[k.c] || used_d[k.d]) continue;
    used_c[k.c] = used_d[k.d] = true;
    pairs.emplace_back(k.c, k.d);
  }
  std::sort(pairs.begin(), pairs.end());
  return pairs;
}

struct BenchmarkFrame {
  double stamp_s = 0.0;
  std::string colour_path;
  std::string depth_path;
  std::string stem;  ///< the colour file's name without extension: its timestamp
  std::size_t position = 0;
  Eigen::Isometry3d T_world_camera = Eigen::Isometry3d::Identity();
};

class TumBenchmarkRecording : public ListedRecording {
 public:
  TumBenchmarkRecording(std::vector<BenchmarkFrame> frames, PinholeIntrinsics K, double depth_scale,
                        RecordingOptions options, RecordingInfo info)
      : ListedRecording(std::move(info)),
        frames_(std::move(frames)),
        K_(K),
        depth_scale_(depth_scale),
        options_(std::move(options)) {}

 protected:
  Result<RecordedFrame> read(std::size_t position) override {
    const BenchmarkFrame& f = frames_[position];
    auto out = frameOfFiles(f.colour_path, f.stamp_s, f.colour_path, f.depth_path);
    if (!out) return out.error();
    out->intrinsics = K_;
    out->depth_scale = depth_scale_;
    out->transforms = cameraPoseEdges(f.T_world_camera, info_.frame_names);
    if (Status s = attachInstances(options_, f.stem, f.position, *out); !s.ok()) {
      return s.error();
    }
    return out;
  }

 private:
  std::vector<BenchmarkFrame> frames_;
  PinholeIntrinsics K_;
  double depth_scale_;
  RecordingOptions options_;
};

}  // namespace

Result<std::unique_ptr<Recording>> openTumBenchmark(const std::string& dir,
                                                    const RecordingOptions& options) {
  const fs::path root(dir);
  std::error_code ec;
  if (!fs::is_directory(root, ec)) return makeError(ErrorCode::kNotFound, "no folder " + dir);
  if (Status s = checkMaskSource(options, "TUM benchmark"); !s.ok()) return s.error();

  // The camera: a given file, else the folder's name.
  PinholeIntrinsics K;
  double depth_scale = 5000.0;
  if (!options.camera_yaml.empty()) {
    auto cam = readCameraYaml(options.camera_yaml);
    if (!cam) return cam.error();
    K = cam->first;
    depth_scale = cam->second;
  } else {
    fs::path folder = fs::absolute(root, ec).lexically_normal();
    if (folder.filename().empty()) folder = folder.parent_path();
    auto cam = cameraOfFolder(folder.filename().string());
    if (!cam) {
      return makeError(ErrorCode::kInvalidArgument,
                       "the folder name " + folder.filename().string() +
                           " names no freiburg1/2/3 camera of the benchmark; give its "
                           "intrinsics with a camera file (--camera FILE.yaml)");
    }
    K = *cam;
  }

  // Colour-depth pairs: an association file, else nearest stamps.
  std::vector<Stamped> colour;
  std::vector<Stamped> depth;
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  std::size_t colour_count = 0;
  if (!options.association_file.empty()) {
    auto text = readFile(options.association_file);
    if (!text) return text.error();
    std::istringstream in(*text);
    std::string line;
    for (int n = 1; std::getline(in, line); ++n) {
      if (line.find_first_not_of(" \t\r") == std::string::npos || line[0] == '#') continue;
      std::istringstream ls(line);
      Stamped c, d;
      if (!(ls >> c.stamp_s >> c.file >> d.stamp_s >> d.file)) {
        return makeError(ErrorCode::kInvalidArgument,
                         options.association_file + ":" + std::to_string(n) +
                             ": expected \"stamp rgb/FILE stamp depth/FILE\"");
      }
      pairs.emplace_back(colour.size(), depth.size());
      colour.push_back(c);
      depth.push_back(d);
    }
    colour_count = colour.size();
  } else {
    auto c = readStampList(root / "rgb.txt");
    if (!c) return c.error();
    auto d = readStampList(root / "depth.txt");
    if (!d) return d.error();
    colour = std::move(*c);
    depth = std::move(*d);
    colour_count = colour.size();
    if (colour.empty())
      return makeError(ErrorCode::kInvalidArgument, dir + "/rgb.txt lists no image");
    if (depth.empty())
      return makeError(ErrorCode::kInvalidArgument, dir + "/depth.txt lists no image");
    pairs = associate(colour, depth, options.max_stamp_gap_s);
    if (pairs.empty()) {
      char buf[256];
      std::snprintf(buf, sizeof buf,
                    "no depth image of depth.txt (%.6f to %.6f) lies within %.0f ms of a colour "
                    "image of rgb.txt (%.6f to %.6f)",
                    depth.front().stamp_s, depth.back().stamp_s, options.max_stamp_gap_s * 1e3,
                    colour.front().stamp_s, colour.back().stamp_s);
      return makeError(ErrorCode::kInvalidArgument, dir + ": " + buf);
    }
  }

  auto trajectory = readTrajectory((root / "groundtruth.txt").string());
  if (!trajectory) return trajectory.error();

  RecordingInfo info;
  info.format = RecordingFormat::kTumBenchmark;
  info.path = dir;
  info.has_masks = !options.instances_dir.empty() || !options.boxes_dir.empty();
  info.skipped_no_depth = colour_count - pairs.size();
  std::vector<BenchmarkFrame> frames;
  std::size_t with_pose = 0;
  for (const auto& [ci, di] : pairs) {
    const Stamped& c = colour[ci];
    const Stamped& d = depth[di];
    for (const Stamped* s : {&c, &d}) {
      if (!fs::is_regular_file(root / s->file, ec)) {
        char stamp[32];
        std::snprintf(stamp, sizeof stamp, "%.6f", s->stamp_s);
        return makeError(ErrorCode::kNotFound,
                         "no file " + (root / s->file).string() + " (stamp " + stamp + ")");
      }
    }
    auto pose = poseAt(*trajectory, c.stamp_s, options.max_stamp_gap_s);
    if (!pose) {
      ++info.skipped_no_pose;
      continue;
    }
    if (with_pose++ % options.every != 0) {
      ++info.skipped_every;
      continue;
    }
    BenchmarkFrame f;
    f.stamp_s = c.stamp_s;
    f.colour_path = (root / c.file).string();
    f.depth_path = (root / d.file).string();
    f.stem = fs::path(c.file).stem().string();
    f.position = ci;
    f.T_world_camera = *pose;
    info.stamps_s.push_back(f.stamp_s);
    frames.push_back(std::move(f));
  }
  if (frames.empty()) {
    return makeError(ErrorCode::kInvalidArgument,
                     dir + ": none of the " + std::to_string(pairs.size()) +
                         " colour-depth pairs lies within " +
                         std::to_string(static_cast<int>(options.max_stamp_gap_s * 1e3)) +
                         " ms of a sample of groundtruth.txt");
  }
  info.frames = frames.size();
  return std::unique_ptr<Recording>(
      new TumBenchmarkRecording(std::move(frames), K, depth_scale, options, std::move(info)));
}

}  // namespace semmap::recording::detail
