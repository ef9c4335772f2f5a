#include "semmap/recording/recording.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "recording_impl.h"
#include "semmap/geometry/transform.h"
#include "semmap/recording/tum_layout.h"

namespace semmap::recording {

namespace fs = std::filesystem;
using nlohmann::json;

std::string formatName(RecordingFormat format) {
  switch (format) {
    case RecordingFormat::kTum:
      return "tum";
    case RecordingFormat::kTumBenchmark:
      return "tum-benchmark";
    case RecordingFormat::kScanNet:
      return "scannet";
    case RecordingFormat::kRosbag:
      return "rosbag";
  }
  return "tum";
}

Result<RecordingFormat> parseFormat(const std::string& name) {
  for (RecordingFormat f : {RecordingFormat::kTum, RecordingFormat::kTumBenchmark,
                            RecordingFormat::kScanNet, RecordingFormat::kRosbag}) {
    if (formatName(f) == name) return f;
  }
  return makeError(ErrorCode::kInvalidArgument,
                   "unknown format \"" + name + "\" (tum, tum-benchmark, scannet or rosbag)");
}

Result<RecordingFormat> detectFormat(const std::string& path) {
  std::error_code ec;
  const fs::path p(path);
  if (fs::is_regular_file(p, ec)) {
    if (p.extension() == ".bag") return RecordingFormat::kRosbag;
    // A bag whatever its name: the format's first line.
    std::ifstream f(path, std::ios::binary);
    std::string head(13, '\0');
    if (f.read(head.data(), 13) && head == "#ROSBAG V2.0\n") return RecordingFormat::kRosbag;
    return makeError(ErrorCode::kInvalidArgument,
                     path + " is a file but not a ROS bag (no #ROSBAG V2.0 header)");
  }
  if (!fs::is_directory(p, ec)) return makeError(ErrorCode::kNotFound, "no such folder " + path);
  auto has = [&](const char* name) { return fs::exists(p / name, ec); };
  if (has("TUM3.yaml") && has("rgb.txt")) return RecordingFormat::kTum;
  if (has("rgb.txt") && has("depth.txt") && has("rgb") && has("depth"))
    return RecordingFormat::kTumBenchmark;
  if (has("color") && has("depth") && has("pose") && has("intrinsic"))
    return RecordingFormat::kScanNet;
  return makeError(ErrorCode::kInvalidArgument,
                   "cannot open " + path +
                       " as a recording: expected TUM3.yaml and rgb.txt (tum), rgb/, depth/, "
                       "rgb.txt and depth.txt (tum-benchmark), or color/, depth/, pose/ and "
                       "intrinsic/ (scannet)");
}

Result<RecordingFormat> formatOf(const std::string& path, const RecordingOptions& options) {
  if (options.format) return *options.format;
  return detectFormat(path);
}

Result<std::unique_ptr<Recording>> openRecording(const std::string& path,
                                                 const RecordingOptions& options) {
  auto known = formatOf(path, options);
  if (!known) return known.error();
  const RecordingFormat format = *known;
  if (options.every < 1) return makeError(ErrorCode::kInvalidArgument, "every must be >= 1");
  if (!(options.max_stamp_gap_s >= 0.0)) {
    return makeError(ErrorCode::kInvalidArgument, "the stamp gap must be >= 0");
  }
  switch (format) {
    case RecordingFormat::kTum:
      return detail::openTumLayout(path, options);
    case RecordingFormat::kTumBenchmark:
      return detail::openTumBenchmark(path, options);
    case RecordingFormat::kScanNet:
      return detail::openScanNet(path, options);
    case RecordingFormat::kRosbag:
      return detail::openRosbag(path, options);
  }
  return makeError(ErrorCode::kInvalidArgument, "unknown format");
}

namespace {

json edgeJson(const FrameEdge& e) {
  const Eigen::Quaterniond q(e.T_parent_child.rotation());
  const Eigen::Vector3d t = e.T_parent_child.translation();
  return {{"parent", e.parent},
          {"child", e.child},
          {"translation", {t.x(), t.y(), t.z()}},
          {"rotation", {q.x(), q.y(), q.z(), q.w()}}};
}

}  // namespace

Covariance6d declaredCovariance(const DeclaredNoise& noise) {
  Covariance6d cov = Covariance6d::Zero();
  for (int r = 0; r < 6; ++r) {
    const double s = r < 3 ? noise.sigma_m : noise.sigma_rad;
    cov(r, r) = s * s;
  }
  return cov;
}

Result<FrameMessage> frameMessage(const RecordedFrame& frame, const DeclaredNoise& noise) {
  FrameMessage m;
  m.colour = frame.colour;
  m.depth = frame.depth;
  m.masks = frame.masks;
  json instances = json::parse(frame.instances_json, nullptr, false);
  if (!instances.is_array()) {
    return makeError(ErrorCode::kInvalidArgument, frame.source + ": the instances are not a list");
  }
  json transforms = json::array();
  for (const FrameEdge& e : frame.transforms) transforms.push_back(edgeJson(e));
  const Covariance6d cov6 = declaredCovariance(noise);
  json cov = json::array();
  for (int r = 0; r < 6; ++r) {
    for (int c = 0; c < 6; ++c) cov.push_back(cov6(r, c));
  }
  const PinholeIntrinsics& K = frame.intrinsics;
  const json meta = {{"stamp", frame.stamp_s},
                     {"intrinsics",
                      {{"width", K.width},
                       {"height", K.height},
                       {"fx", K.fx},
                       {"fy", K.fy},
                       {"cx", K.cx},
                       {"cy", K.cy}}},
                     {"depth_scale", frame.depth_scale},
                     {"transforms", transforms},
                     {"covariance", cov},
                     {"instances", instances}};
  m.meta = meta.dump();
  return m;
}

namespace detail {

Result<RecordedFrame> frameOfFiles(const std::string& source, double stamp_s,
                                   const std::string& colour_path, const std::string& depth_path) {
  RecordedFrame out;
  out.stamp_s = stamp_s;
  out.source = source;
  auto colour = readFile(colour_path);
  if (!colour) return colour.error();
  auto depth = readFile(depth_path);
  if (!depth) return depth.error();
  out.colour = std::move(*colour);
  out.depth = std::move(*depth);
  return out;
}

std::vector<FrameEdge> cameraPoseEdges(const Eigen::Isometry3d& T_world_camera,
                                       const FrameNames& names) {
  const auto [T_map_base, T_base_sensor] = splitCameraPose(T_world_camera);
  return {FrameEdge{names.map, names.base_footprint, T_map_base, false},
          FrameEdge{names.base_footprint, names.sensor, T_base_sensor, false}};
}

Status checkMaskSource(const RecordingOptions& options, const std::string& format) {
  if (!options.instances_dir.empty() && !options.boxes_dir.empty()) {
    return makeError(ErrorCode::kInvalidArgument, "instances and boxes exclude each other");
  }
  for (const std::string* dir : {&options.instances_dir, &options.boxes_dir}) {
    std::error_code ec;
    if (!dir->empty() && !fs::is_directory(*dir, ec)) {
      return makeError(ErrorCode::kNotFound, "no such folder " + *dir);
    }
  }
  if (options.instances_dir.empty() && options.boxes_dir.empty() && !options.allow_empty) {
    return makeError(ErrorCode::kInvalidArgument,
                     "a " + format +
                         " recording has no instance masks, so nothing would be detected: give "
                         "instances (--instances DIR) or boxes (--boxes DIR), or allow frames "
                         "without them (--allow-empty; a session with a 2D segmenter finds its "
                         "own)");
  }
  return Status();
}

Status attachInstances(const RecordingOptions& options, const std::string& stem,
                       std::size_t position, RecordedFrame& frame) {
  frame.instances_json = "[]";
  frame.masks.clear();
  if (!options.boxes_dir.empty()) {
    auto boxes = readFrameBoxes(options.boxes_dir, static_cast<int>(position));
    if (!boxes) return boxes.error();
    // Box-only instances as the API takes them: the pixels whose centres lie in the box.
    json list = json::array();
    for (std::size_t k = 0; k < boxes->size(); ++k) {
      const BoxDetection& b = (*boxes)[k];
      list.push_back({{"id", k + 1},
                      {"class", options.box_class},
                      {"score", b.score},
                      {"box", {b.x, b.y, b.width, b.height}}});
    }
    frame.instances_json = list.dump();
    return Status();
  }
  if (options.instances_dir.empty()) return Status();
  const fs::path dir(options.instances_dir);
  const fs::path png = dir / (stem + ".png");
  const fs::path list_file = dir / (stem + ".json");
  std::error_code ec;
  if (!fs::exists(list_file, ec)) return Status();  // no instance in this frame
  auto text = readFile(list_file.string());
  if (!text) return text.error();
  // An id PNG with its instance list, or COCO RLE per instance in the list alone: passed on
  // as the API's instances either way.
  const json j = json::parse(*text, nullptr, false);
  const json* list = &j;
  if (j.is_object() && j.contains("instances")) list = &j["instances"];
  if (!list->is_array()) {
    return makeError(
        ErrorCode::kInvalidArgument,
        list_file.string() + ": expected a list of instances (or {\"instances\": [...]})");
  }
  frame.instances_json = list->dump();
  if (fs::exists(png, ec)) {
    auto bytes = readFile(png.string());
    if (!bytes) return bytes.error();
    frame.masks = std::move(*bytes);
  }
  return Status();
}

Eigen::Isometry3d interpolatePose(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b,
                                  double t) {
  const Eigen::Quaterniond qa(a.rotation());
  const Eigen::Quaterniond qb(b.rotation());
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = qa.slerp(t, qb).normalized().toRotationMatrix();
  out.translation() = (1.0 - t) * a.translation() + t * b.translation();
  return out;
}

Result<std::vector<StampedPose>> readTrajectory(const std::string& path) {
  auto text = readFile(path);
  if (!text) return text.error();
  std::vector<StampedPose> out;
  std::istringstream in(*text);
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (line.find_first_not_of(" \t\r") == std::string::npos || line[0] == '#') continue;
    std::istringstream ls(line);
    double stamp, tx, ty, tz, qx, qy, qz, qw;
    if (!(ls >> stamp >> tx >> ty >> tz >> qx >> qy >> qz >> qw)) {
      return makeError(
          ErrorCode::kInvalidArgument,
          path + ":" + std::to_string(n) + ": expected \"timestamp tx ty tz qx qy qz qw\"");
    }
    auto T = makeTransform(Eigen::Vector3d(tx, ty, tz), qx, qy, qz, qw);
    if (!T) {
      return makeError(ErrorCode::kInvalidArgument,
                       path + ":" + std::to_string(n) + ": " + T.error().message);
    }
    out.push_back(StampedPose{stamp, *T});
  }
  std::stable_sort(out.begin(), out.end(), [](const StampedPose& x, const StampedPose& y) {
    return x.stamp_s < y.stamp_s;
  });
  return out;
}

std::optional<Eigen::Isometry3d> poseAt(const std::vector<StampedPose>& trajectory, double stamp_s,
                                        double max_gap_s) {
  if (trajectory.empty()) return std::nullopt;
  const auto after = std::lower_bound(trajectory.begin(), trajectory.end(), stamp_s,
                                      [](const StampedPose& p, double s) { return p.stamp_s < s; });
  if (after == trajectory.begin()) {
    if (after->stamp_s - stamp_s > max_gap_s) return std::nullopt;
    return after->T_world_camera;
  }
  const auto before = after - 1;
  if (after == trajectory.end()) {
    if (stamp_s - before->stamp_s > max_gap_s) return std::nullopt;
    return before->T_world_camera;
  }
  if (std::min(stamp_s - before->stamp_s, after->stamp_s - stamp_s) > max_gap_s) {
    return std::nullopt;
  }
  const double span = after->stamp_s - before->stamp_s;
  const double t = span > 0.0 ? (stamp_s - before->stamp_s) / span : 0.0;
  return interpolatePose(before->T_world_camera, after->T_world_camera, t);
}

}  // namespace detail

}  // namespace semmap::recording
