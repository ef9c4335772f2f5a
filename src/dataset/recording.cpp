#include "semmap/dataset/recording.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "recording_impl.h"
#include "semmap/dataset/tum_sequence.h"
#include "semmap/geometry/transform.h"
#include "semmap/segmentation/decode.h"

namespace semmap::dataset {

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

Result<std::unique_ptr<Recording>> openRecording(const std::string& path,
                                                 const RecordingOptions& options) {
  RecordingFormat format = RecordingFormat::kTum;
  if (options.format) {
    format = *options.format;
  } else {
    auto f = detectFormat(path);
    if (!f) return f.error();
    format = *f;
  }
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

Covariance6d declaredCovariance(const DeclaredNoise& noise) {
  Covariance6d cov = Covariance6d::Zero();
  for (int r = 0; r < 6; ++r) {
    const double s = r < 3 ? noise.sigma_m : noise.sigma_rad;
    cov(r, r) = s * s;
  }
  return cov;
}

}  // namespace

Result<FrameMessage> frameMessage(const RecordedFrame& frame, const DeclaredNoise& noise) {
  FrameMessage m;
  m.colour = frame.colour;
  m.depth = frame.depth;
  m.masks = frame.masks;
  json instances = json::array();
  for (const InstanceInfo& inst : frame.instances) {
    json j = {{"id", inst.id}, {"class", inst.class_name}, {"score", inst.score}};
    if (inst.box) {
      // The pixels whose centres lie in [x, x + w) x [y, y + h): the box's own pixels.
      j["box"] = {inst.box->u_min, inst.box->v_min, inst.box->u_max - inst.box->u_min + 1,
                  inst.box->v_max - inst.box->v_min + 1};
    }
    instances.push_back(std::move(j));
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

Result<FrameInput> frameInput(const RecordedFrame& frame, const DeclaredNoise& noise) {
  auto colour = decodeColourImage(frame.colour);
  if (!colour) return makeError(colour.error().code, frame.source + ": " + colour.error().message);
  auto depth = decodeDepthImage(frame.depth, frame.depth_scale);
  if (!depth) return makeError(depth.error().code, frame.source + ": " + depth.error().message);
  const PinholeIntrinsics& K = frame.intrinsics;
  auto cloud = makeOrganizedCloud(*depth, &*colour, K);
  if (!cloud) return makeError(cloud.error().code, frame.source + ": " + cloud.error().message);
  FrameInput in;
  in.stamp = frame.stamp_s;
  in.cloud = std::move(*cloud);
  in.intrinsics = K;
  in.transforms = frame.transforms;
  for (FrameEdge& e : in.transforms) e.is_static = false;
  in.covariance = declaredCovariance(noise);
  if (frame.masks.empty()) {
    in.mask =
        InstanceMask{K.width, K.height,
                     std::vector<std::uint32_t>(static_cast<std::size_t>(K.width) * K.height, 0),
                     frame.instances};
  } else {
    auto mask = decodeInstanceMask(frame.masks, frame.instances, K.width, K.height);
    if (!mask) return makeError(mask.error().code, frame.source + ": " + mask.error().message);
    in.mask = std::move(*mask);
  }
  return in;
}

Result<ReplaySummary> replayRecording(const std::string& path, const RecordingOptions& options,
                                      MappingSession& session, const DeclaredNoise& noise) {
  auto rec = openRecording(path, options);
  if (!rec) return rec.error();
  const RecordingInfo& info = (*rec)->info();
  ReplaySummary summary;
  summary.format = info.format;
  summary.skipped_no_pose = info.skipped_no_pose;
  summary.skipped_no_depth = info.skipped_no_depth;
  summary.skipped_every = info.skipped_every;
  for (;;) {
    auto frame = (*rec)->next();
    if (!frame) return frame.error();
    if (!*frame) break;
    auto input = frameInput(**frame, noise);
    if (!input) return input.error();
    auto result = session.ingest(*input);
    if (!result) {
      return makeError(result.error().code, (*frame)->source + ": " + result.error().message);
    }
    ++summary.ingested;
  }
  return summary;
}

namespace detail {

Result<std::string> encodePng(const cv::Mat& image) {
  std::vector<std::uint8_t> bytes;
  try {
    if (!cv::imencode(".png", image, bytes)) {
      return makeError(ErrorCode::kInternal, "cannot encode a PNG");
    }
  } catch (const cv::Exception& e) {
    return makeError(ErrorCode::kInternal, std::string("cannot encode a PNG: ") + e.what());
  }
  return std::string(bytes.begin(), bytes.end());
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
                       std::size_t position, int width, int height, RecordedFrame& frame) {
  frame.instances.clear();
  frame.masks.clear();
  if (!options.boxes_dir.empty()) {
    auto boxes = readFrameBoxes(options.boxes_dir, static_cast<int>(position));
    if (!boxes) return boxes.error();
    frame.instances = boxInstances(*boxes, options.box_class, 1, width, height).instances;
    return Status();
  }
  if (options.instances_dir.empty()) return Status();
  const fs::path dir(options.instances_dir);
  const fs::path png = dir / (stem + ".png");
  const fs::path list = dir / (stem + ".json");
  std::error_code ec;
  if (!fs::exists(list, ec)) return Status();  // no instance in this frame
  auto text = readFile(list.string());
  if (!text) return text.error();
  if (fs::exists(png, ec)) {
    auto inst = parseInstanceList(*text);
    if (!inst) return makeError(inst.error().code, list.string() + ": " + inst.error().message);
    auto bytes = readFile(png.string());
    if (!bytes) return bytes.error();
    frame.instances = std::move(*inst);
    frame.masks = std::move(*bytes);
    return Status();
  }
  // COCO RLE per instance: painted into an id image, as the API's id PNG.
  auto mask = decodeRleInstances(*text, width, height);
  if (!mask) return makeError(mask.error().code, list.string() + ": " + mask.error().message);
  cv::Mat ids(height, width, CV_16UC1);
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      ids.at<std::uint16_t>(v, u) = static_cast<std::uint16_t>(
          mask->ids[static_cast<std::size_t>(v) * static_cast<std::size_t>(width) +
                    static_cast<std::size_t>(u)]);
    }
  }
  auto bytes = encodePng(ids);
  if (!bytes) return bytes.error();
  frame.instances = std::move(mask->instances);
  frame.masks = std::move(*bytes);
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

}  // namespace semmap::dataset
