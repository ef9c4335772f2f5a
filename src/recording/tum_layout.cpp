#include "semmap/recording/tum_layout.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include <nlohmann/json.hpp>

#include "semmap/geometry/transform.h"
#include "semmap/recording/recording.h"

namespace semmap::recording {

namespace fs = std::filesystem;
using nlohmann::json;

Result<std::string> readFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return makeError(ErrorCode::kNotFound, "cannot open " + path);
  std::ostringstream s;
  s << f.rdbuf();
  if (f.bad()) return makeError(ErrorCode::kIo, "cannot read " + path);
  return s.str();
}

namespace {

// "index path" lines of rgb.txt / depth.txt, '#' lines skipped.
Result<std::map<int, std::string>> readIndex(const fs::path& path) {
  auto text = readFile(path.string());
  if (!text) return text.error();
  std::map<int, std::string> out;
  std::istringstream in(*text);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    double stamp = 0;
    std::string file;
    if (!(ls >> stamp >> file)) {
      return makeError(ErrorCode::kInvalidArgument, path.string() + ": bad line \"" + line + "\"");
    }
    out[static_cast<int>(out.size())] = file;
  }
  return out;
}

// The "Key: value" numbers of an OpenCV-style YAML file.
std::map<std::string, double> readYamlNumbers(const std::string& text) {
  std::map<std::string, double> out;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    const auto colon = line.find(':');
    if (line.empty() || line[0] == '#' || line[0] == '%' || colon == std::string::npos) continue;
    const std::string key = line.substr(0, colon);
    char* end = nullptr;
    const std::string value = line.substr(colon + 1);
    const double v = std::strtod(value.c_str(), &end);
    if (end != value.c_str()) out[key] = v;
  }
  return out;
}

std::string frameName(int index) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "%04d", index);
  return buf;
}

}  // namespace

Result<std::vector<BoxDetection>> readFrameBoxes(const std::string& dir, int index) {
  char prefix[16];
  std::snprintf(prefix, sizeof prefix, "%04d_", index);
  std::error_code ec;
  std::string path;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind(prefix, 0) == 0 && e.path().extension() == ".txt") path = e.path().string();
  }
  if (ec) return makeError(ErrorCode::kIo, "cannot list the box folder " + dir);
  std::vector<BoxDetection> boxes;
  if (path.empty()) return boxes;
  auto text = readFile(path);
  if (!text) return text.error();
  std::istringstream lines(*text);
  std::string line;
  for (int n = 1; std::getline(lines, line); ++n) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::istringstream in(line);
    BoxDetection b;
    if (!(in >> b.x >> b.y >> b.width >> b.height >> b.score) || !(b.width > 0.0) ||
        !(b.height > 0.0)) {
      return makeError(ErrorCode::kInvalidArgument,
                       path + ":" + std::to_string(n) + ": expected \"x y w h score\"");
    }
    boxes.push_back(b);
  }
  return boxes;
}

Result<TumLayout> readTumLayout(const std::string& dir, const std::string& masks_dir) {
  TumLayout seq;
  seq.dir = dir;
  const fs::path root(dir);
  if (!fs::is_directory(root)) return makeError(ErrorCode::kNotFound, "no sequence folder " + dir);
  seq.masks_dir = masks_dir.empty() ? (root / "masks").string() : masks_dir;

  auto yaml = readFile((root / "TUM3.yaml").string());
  if (!yaml) return yaml.error();
  const auto numbers = readYamlNumbers(*yaml);
  for (const char* key : {"Camera.fx", "Camera.fy", "Camera.cx", "Camera.cy"}) {
    if (numbers.count(key) == 0)
      return makeError(ErrorCode::kInvalidArgument, std::string("TUM3.yaml has no ") + key);
  }
  seq.intrinsics.fx = numbers.at("Camera.fx");
  seq.intrinsics.fy = numbers.at("Camera.fy");
  seq.intrinsics.cx = numbers.at("Camera.cx");
  seq.intrinsics.cy = numbers.at("Camera.cy");
  if (numbers.count("Camera.width"))
    seq.intrinsics.width = static_cast<int>(numbers.at("Camera.width"));
  if (numbers.count("Camera.height"))
    seq.intrinsics.height = static_cast<int>(numbers.at("Camera.height"));
  if (numbers.count("DepthMapFactor")) seq.depth_scale = numbers.at("DepthMapFactor");

  auto rgb = readIndex(root / "rgb.txt");
  if (!rgb) return rgb.error();
  auto depth = readIndex(root / "depth.txt");
  if (!depth) return depth.error();
  if (rgb->size() != depth->size()) {
    return makeError(ErrorCode::kInvalidArgument,
                     "rgb.txt and depth.txt list different frame counts");
  }

  std::vector<std::optional<Eigen::Isometry3d>> poses;
  if (auto text = readFile((root / "truth_cam_poses.txt").string())) {
    std::istringstream in(*text);
    std::string line;
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == '#') continue;
      std::istringstream ls(line);
      double stamp, tx, ty, tz, qx, qy, qz, qw;
      if (!(ls >> stamp >> tx >> ty >> tz >> qx >> qy >> qz >> qw)) {
        return makeError(ErrorCode::kInvalidArgument,
                         "truth_cam_poses.txt: bad line \"" + line + "\"");
      }
      auto T = makeTransform(Eigen::Vector3d(tx, ty, tz), qx, qy, qz, qw);
      if (!T)
        return makeError(ErrorCode::kInvalidArgument, "truth_cam_poses.txt: " + T.error().message);
      poses.emplace_back(*T);
    }
  }

  if (auto text = readFile((root / "truth_objects.txt").string())) {
    std::istringstream in(*text);
    std::string line;
    while (std::getline(in, line)) {
      std::istringstream ls(line);
      GtBox b;
      if (ls >> b.centre_W.x() >> b.centre_W.y() >> b.centre_W.z() >> b.yaw_rad >>
          b.half_extents_m.x() >> b.half_extents_m.y() >> b.half_extents_m.z()) {
        seq.gt_boxes.push_back(b);
      }
    }
  }

  std::map<int, double> agreement;
  const fs::path masks(seq.masks_dir);
  if (auto text = readFile((masks / "masks.json").string())) {
    const json meta = json::parse(*text, nullptr, false);
    if (meta.is_discarded())
      return makeError(ErrorCode::kInvalidArgument, "masks.json is not valid JSON");
    const auto list = meta.is_object() ? meta.find("instances") : meta.end();
    if (list == meta.end() || !list->is_array()) {
      return makeError(ErrorCode::kInvalidArgument, "masks.json has no \"instances\" list");
    }
    seq.instances_json = list->dump();
    if (meta.contains("frames") && meta["frames"].is_array()) {
      for (const auto& f : meta["frames"]) {
        if (f.contains("frame") && f.contains("gt_pose_agreement") &&
            f["gt_pose_agreement"].is_number()) {
          agreement[f["frame"].get<int>()] = f["gt_pose_agreement"].get<double>();
        }
      }
    }
  } else {
    return makeError(ErrorCode::kNotFound, "no masks.json in " + seq.masks_dir);
  }

  for (const auto& [k, file] : *rgb) {
    SequenceFrame f;
    f.index = k;
    f.colour_path = (root / file).string();
    f.depth_path = (root / depth->at(k)).string();
    const fs::path mask = masks / (frameName(k) + "_mask.png");
    if (fs::exists(mask)) f.mask_path = mask.string();
    const fs::path gt = root / "gt_ids" / (frameName(k) + "_gt.png");
    if (fs::exists(gt)) f.gt_ids_path = gt.string();
    if (static_cast<std::size_t>(k) < poses.size())
      f.T_world_camera = poses[static_cast<std::size_t>(k)];
    if (agreement.count(k)) f.gt_pose_agreement = agreement[k];
    seq.frames.push_back(std::move(f));
  }
  return seq;
}

}  // namespace semmap::recording
