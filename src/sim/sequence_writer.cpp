// Mask degradation and the writer of recorded sequences in the TUM layout.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <random>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "semmap/sim/scene.h"

namespace semmap::sim {

namespace fs = std::filesystem;
using nlohmann::json;

std::vector<std::uint32_t> degradeMask(const std::vector<std::uint32_t>& ids, int width, int height,
                                       const MaskDegradation& g, std::uint64_t seed) {
  const std::size_t n = ids.size();
  std::vector<std::uint32_t> out(n, 0);
  // Shift: the mask lands g.shift_* pixels off the surfaces it was computed for.
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      const int su = u - g.shift_u_px;
      const int sv = v - g.shift_v_px;
      if (su < 0 || sv < 0 || su >= width || sv >= height) continue;
      out[static_cast<std::size_t>(v) * width + u] = ids[static_cast<std::size_t>(sv) * width + su];
    }
  }
  // Dilation: each instance grows into background pixels; existing labels stay.
  if (g.dilate_px > 0) {
    std::vector<std::uint32_t> present;
    for (std::uint32_t id : out) {
      if (id != 0 && std::find(present.begin(), present.end(), id) == present.end())
        present.push_back(id);
    }
    const cv::Mat kernel = cv::getStructuringElement(
        cv::MORPH_ELLIPSE, cv::Size(2 * g.dilate_px + 1, 2 * g.dilate_px + 1));
    const std::vector<std::uint32_t> before = out;
    for (std::uint32_t id : present) {
      cv::Mat bin(height, width, CV_8UC1);
      for (std::size_t i = 0; i < n; ++i) bin.data[i] = before[i] == id ? 255 : 0;
      cv::Mat grown;
      cv::dilate(bin, grown, kernel);
      for (std::size_t i = 0; i < n; ++i) {
        if (grown.data[i] != 0 && out[i] == 0) out[i] = id;
      }
    }
  }
  // Holes: discs inside an instance that the segmenter missed.
  if (g.holes > 0) {
    std::mt19937_64 rng(seed);
    std::vector<std::uint32_t> present;
    for (std::uint32_t id : out) {
      if (id != 0 && std::find(present.begin(), present.end(), id) == present.end())
        present.push_back(id);
    }
    for (std::uint32_t id : present) {
      std::vector<std::size_t> pixels;
      for (std::size_t i = 0; i < n; ++i) {
        if (out[i] == id) pixels.push_back(i);
      }
      std::uniform_int_distribution<std::size_t> pick(0, pixels.size() - 1);
      for (int h = 0; h < g.holes; ++h) {
        const std::size_t c = pixels[pick(rng)];
        const int cu = static_cast<int>(c % width);
        const int cv_ = static_cast<int>(c / width);
        const int r = g.hole_radius_px;
        for (int v = std::max(0, cv_ - r); v <= std::min(height - 1, cv_ + r); ++v) {
          for (int u = std::max(0, cu - r); u <= std::min(width - 1, cu + r); ++u) {
            const std::size_t i = static_cast<std::size_t>(v) * width + u;
            if ((u - cu) * (u - cu) + (v - cv_) * (v - cv_) <= r * r && out[i] == id) out[i] = 0;
          }
        }
      }
    }
  }
  return out;
}

namespace {

Status writePng(const fs::path& path, const cv::Mat& img) {
  bool ok = false;
  try {
    ok = cv::imwrite(path.string(), img);
  } catch (const cv::Exception& e) {
    return makeError(ErrorCode::kIo, "cannot write " + path.string() + ": " + e.what());
  }
  if (!ok) return makeError(ErrorCode::kIo, "cannot write " + path.string());
  return {};
}

cv::Mat idsToMat(const std::vector<std::uint32_t>& ids, int width, int height) {
  cv::Mat m(height, width, CV_8UC1);
  for (std::size_t i = 0; i < ids.size(); ++i) m.data[i] = static_cast<std::uint8_t>(ids[i]);
  return m;
}

std::string frameName(int index) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "%04d", index);
  return buf;
}

Status writeText(const fs::path& path, const std::string& text) {
  std::ofstream f(path);
  f << text;
  if (!f) return makeError(ErrorCode::kIo, "cannot write " + path.string());
  return {};
}

}  // namespace

Status writeSequence(const std::string& dir, const Scene& scene,
                     const std::vector<Eigen::Isometry3d>& poses, const RenderOptions& render,
                     const MaskDegradation& degradation, std::uint64_t seed) {
  for (const SceneObject& o : scene.objects) {
    if (o.id == 0 || o.id > 255) {
      return makeError(ErrorCode::kInvalidArgument, "synthetic object ids must be in [1, 255]");
    }
  }
  const fs::path root(dir);
  std::error_code ec;
  for (const char* sub : {"raw_imgs", "depth_imgs", "masks", "gt_ids"}) {
    fs::create_directories(root / sub, ec);
    if (ec) return makeError(ErrorCode::kIo, "cannot create " + (root / sub).string());
  }
  const PinholeIntrinsics& K = render.intrinsics;
  std::ostringstream rgb_txt, depth_txt, poses_txt;
  rgb_txt << "# color images\n# file: synthetic semmap scene\n# timestamp filename\n";
  depth_txt << "# depth images\n# file: synthetic semmap scene\n# timestamp filename\n";
  poses_txt << std::fixed << std::setprecision(6);
  json frames = json::array();
  for (std::size_t k = 0; k < poses.size(); ++k) {
    const int index = static_cast<int>(k);
    const RenderedFrame f = renderFrame(scene, poses[k], render, seed + 7919 * k);
    cv::Mat bgr(K.height, K.width, CV_8UC3);
    cv::Mat depth(K.height, K.width, CV_16UC1);
    for (std::size_t i = 0; i < f.colour.pixels.size(); ++i) {
      const Rgb c = f.colour.pixels[i];
      bgr.at<cv::Vec3b>(static_cast<int>(i / K.width), static_cast<int>(i % K.width)) =
          cv::Vec3b(c.b, c.g, c.r);
      const float z = f.depth.depth_m[i];
      reinterpret_cast<std::uint16_t*>(depth.data)[i] =
          std::isfinite(z) ? static_cast<std::uint16_t>(std::lround(z * render.depth_scale)) : 0;
    }
    const std::string name = frameName(index);
    const auto mask = degradeMask(f.gt_ids, K.width, K.height, degradation, seed + 104729 * k);
    for (const auto& [path, img] :
         {std::pair{root / "raw_imgs" / (name + "_rgb_raw.png"), bgr},
          std::pair{root / "depth_imgs" / (name + "_depth_raw.png"), depth},
          std::pair{root / "masks" / (name + "_mask.png"), idsToMat(mask, K.width, K.height)},
          std::pair{root / "gt_ids" / (name + "_gt.png"), idsToMat(f.gt_ids, K.width, K.height)}}) {
      if (Status s = writePng(path, img); !s) return s;
    }
    std::size_t mask_pixels = 0;
    for (std::uint32_t id : mask) mask_pixels += id != 0;
    frames.push_back({{"frame", index}, {"mask_pixels", mask_pixels}});
    rgb_txt << index << " raw_imgs/" << name << "_rgb_raw.png\n";
    depth_txt << index << " depth_imgs/" << name << "_depth_raw.png\n";
    const Eigen::Quaterniond q(poses[k].linear());
    const Eigen::Vector3d t = poses[k].translation();
    poses_txt << (1.0 + 0.1 * index) << ' ' << t.x() << ' ' << t.y() << ' ' << t.z() << ' ' << q.x()
              << ' ' << q.y() << ' ' << q.z() << ' ' << q.w() << '\n';
  }
  json instances = json::array();
  json objects = json::array();
  std::ostringstream truth;
  truth << std::setprecision(6);
  for (const SceneObject& o : scene.objects) {
    const Eigen::Vector3d box_W =
        o.centre_W + Eigen::AngleAxisd(o.yaw_rad, Eigen::Vector3d::UnitZ()) * o.box_centre_m;
    instances.push_back({{"id", o.id}, {"class", o.class_name}, {"score", 0.9}});
    objects.push_back(
        {{"id", o.id},
         {"class", o.class_name},
         {"centre", {o.centre_W.x(), o.centre_W.y(), o.centre_W.z()}},
         {"yaw", o.yaw_rad},
         {"half_extents", {o.half_extents_m.x(), o.half_extents_m.y(), o.half_extents_m.z()}}});
    truth << box_W.x() << ' ' << box_W.y() << ' ' << box_W.z() << ' ' << o.yaw_rad << ' '
          << o.half_extents_m.x() << ' ' << o.half_extents_m.y() << ' ' << o.half_extents_m.z()
          << '\n';
  }
  const json masks = {{"instances", instances},
                      {"dilate_px", degradation.dilate_px},
                      {"shift_px", {degradation.shift_u_px, degradation.shift_v_px}},
                      {"holes", degradation.holes},
                      {"frames", frames}};
  std::ostringstream yaml;
  yaml << std::setprecision(10)
       << "%YAML:1.0\n# Synthetic semmap sequence: pinhole, no distortion.\n"
       << "Camera.fx: " << K.fx << "\nCamera.fy: " << K.fy << "\nCamera.cx: " << K.cx
       << "\nCamera.cy: " << K.cy << "\nCamera.width: " << K.width
       << "\nCamera.height: " << K.height << "\nDepthMapFactor: " << render.depth_scale << "\n";
  for (const auto& [path, text] :
       {std::pair{root / "rgb.txt", rgb_txt.str()}, std::pair{root / "depth.txt", depth_txt.str()},
        std::pair{root / "truth_cam_poses.txt", poses_txt.str()},
        std::pair{root / "truth_objects.txt", truth.str()},
        std::pair{root / "TUM3.yaml", yaml.str()},
        std::pair{root / "masks" / "masks.json", masks.dump(1)},
        std::pair{root / "objects.json", json{{"objects", objects}}.dump(1)},
        std::pair{root / "grid.yaml", mapServerYaml(floorPlan(scene), "grid.pgm")},
        std::pair{root / "grid.pgm", encodePgm(floorPlan(scene))}}) {
    if (Status s = writeText(path, text); !s) return s;
  }
  return {};
}

Status degradeMaskFolder(const std::string& in_dir, const std::string& out_dir,
                         const MaskDegradation& degradation, std::uint64_t seed) {
  const fs::path in(in_dir);
  const fs::path out(out_dir);
  std::ifstream meta_file(in / "masks.json");
  if (!meta_file) return makeError(ErrorCode::kNotFound, "no masks.json in " + in_dir);
  json meta = json::parse(meta_file, nullptr, false);
  if (meta.is_discarded() || !meta.is_object())
    return makeError(ErrorCode::kInvalidArgument, "masks.json is not valid JSON");
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) return makeError(ErrorCode::kIo, "cannot create " + out_dir);
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(in, ec)) {
    const std::string name = e.path().filename().string();
    if (name.size() > 9 && name.substr(name.size() - 9) == "_mask.png") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  std::uint64_t k = 0;
  for (const fs::path& p : files) {
    cv::Mat m = cv::imread(p.string(), cv::IMREAD_UNCHANGED);
    if (m.empty() || m.channels() != 1 || m.depth() != CV_8U) {
      return makeError(ErrorCode::kInvalidArgument, p.string() + " is not an 8-bit mask");
    }
    std::vector<std::uint32_t> ids(m.data, m.data + m.total());
    const auto degraded = degradeMask(ids, m.cols, m.rows, degradation, seed + 104729 * k++);
    if (Status s = writePng(out / p.filename(), idsToMat(degraded, m.cols, m.rows)); !s) return s;
    // Keep the per-frame pixel counts of masks.json true for the degraded masks.
    const int frame = std::atoi(p.filename().string().c_str());
    if (meta.contains("frames") && meta["frames"].is_array()) {
      for (auto& f : meta["frames"]) {
        if (f.is_object() && f.contains("frame") && f["frame"].is_number_integer() &&
            f["frame"].get<int>() == frame) {
          f["mask_pixels"] = std::count_if(degraded.begin(), degraded.end(),
                                           [](std::uint32_t id) { return id != 0; });
        }
      }
    }
  }
  const int previous = meta.contains("dilate_px") && meta["dilate_px"].is_number_integer()
                           ? meta["dilate_px"].get<int>()
                           : 0;
  meta["dilate_px"] = previous + degradation.dilate_px;
  meta["shift_px"] = {degradation.shift_u_px, degradation.shift_v_px};
  meta["holes"] = degradation.holes;
  meta["degraded_from"] = in.filename().string();
  return writeText(out / "masks.json", meta.dump(1));
}

}  // namespace semmap::sim
