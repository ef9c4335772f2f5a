#include "settings_rows.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>

#include <nlohmann/json.hpp>

namespace semmap::server {

namespace {

// Values as text: numbers with enough digits to read back bit for bit.
std::string text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}
std::string text(int v) { return std::to_string(v); }
std::string text(std::uint64_t v) { return std::to_string(v); }
std::string text(bool v) { return v ? "true" : "false"; }
std::string text(const std::string& v) { return v; }

bool read(const std::string& s, double& out) {
  if (s.empty()) return false;
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size() || errno != 0 || !std::isfinite(v)) return false;
  out = v;
  return true;
}
bool read(const std::string& s, std::int64_t& out, std::int64_t min, std::int64_t max) {
  if (s.empty()) return false;
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(s.c_str(), &end, 10);
  if (end != s.c_str() + s.size() || errno != 0 || v < min || v > max) return false;
  out = v;
  return true;
}
bool read(const std::string& s, int& out) {
  std::int64_t v = 0;
  if (!read(s, v, INT32_MIN, INT32_MAX)) return false;
  out = static_cast<int>(v);
  return true;
}
bool read(const std::string& s, std::uint64_t& out) {
  if (s.empty() || s[0] == '-') return false;
  char* end = nullptr;
  errno = 0;
  const unsigned long long v = std::strtoull(s.c_str(), &end, 10);
  if (end != s.c_str() + s.size() || errno != 0) return false;
  out = v;
  return true;
}
bool read(const std::string& s, bool& out) {
  if (s != "true" && s != "false") return false;
  out = s == "true";
  return true;
}
bool read(const std::string& s, std::string& out) {
  out = s;
  return true;
}

// An enum kept by name.
template <typename E>
struct Names {
  std::vector<std::pair<E, const char*>> names;
  std::string text(E v) const {
    for (const auto& [e, n] : names) {
      if (e == v) return n;
    }
    return names.front().second;
  }
  bool read(const std::string& s, E& out) const {
    for (const auto& [e, n] : names) {
      if (s == n) {
        out = e;
        return true;
      }
    }
    return false;
  }
};

const Names<SupportPlaneOptions::Mode> kFloors{{{SupportPlaneOptions::Mode::kGiven, "frame_tree"},
                                                {SupportPlaneOptions::Mode::kRansac, "ransac"},
                                                {SupportPlaneOptions::Mode::kOff, "off"}}};
const Names<ExpansionOptions::Seed> kSeeds{
    {{ExpansionOptions::Seed::kLargestComponent, "largest_component"},
     {ExpansionOptions::Seed::kCentrePixel, "centre_pixel"}}};
const Names<NoiseModel> kNoiseModels{
    {{NoiseModel::kFull, "full"}, {NoiseModel::kDiagonal, "diagonal"}}};
const Names<NoiseAt> kNoiseAt{{{NoiseAt::kRobotPose, "robot_pose"}, {NoiseAt::kOdomFrame, "odom"}}};

// One setting: its key, and how it is written and read.
struct Field {
  const char* key;
  std::function<std::string(SessionSettings&)> write;
  std::function<bool(SessionSettings&, const std::string&)> read;
};

template <typename T>
Field field(const char* key, T& (*at)(SessionSettings&)) {
  return {key, [at](SessionSettings& s) { return text(at(s)); },
          [at](SessionSettings& s, const std::string& v) { return read(v, at(s)); }};
}

template <typename E>
Field named(const char* key, E& (*at)(SessionSettings&), const Names<E>& names) {
  return {key, [at, &names](SessionSettings& s) { return names.text(at(s)); },
          [at, &names](SessionSettings& s, const std::string& v) { return names.read(v, at(s)); }};
}

using S = SessionSettings;

// Every setting but the classes, in the order they are kept.
const std::vector<Field>& fields() {
  static const std::vector<Field> all = {
      field<double>("voxel_m", [](S& s) -> double& { return s.config.fusion.voxel_m; }),
      field<std::string>("segmentation.method",
                         [](S& s) -> std::string& { return s.config.method; }),
      field<double>("segmentation.voxel_m",
                    [](S& s) -> double& { return s.config.segmenter.voxel_m; }),
      field<int>("segmentation.erosion_kernel_px",
                 [](S& s) -> int& { return s.config.segmenter.erosion.kernel_px; }),
      named<SupportPlaneOptions::Mode>(
          "segmentation.floor",
          [](S& s) -> SupportPlaneOptions::Mode& { return s.config.segmenter.support_plane.mode; },
          kFloors),
      field<double>("segmentation.floor_distance_m",
                    [](S& s) -> double& { return s.config.segmenter.support_plane.distance_m; }),
      field<int>("segmentation.contact_voxels",
                 [](S& s) -> int& { return s.config.segmenter.expansion.contact_voxels; }),
      field<int>("segmentation.min_points_per_voxel",
                 [](S& s) -> int& { return s.config.segmenter.expansion.min_points_per_voxel; }),
      named<ExpansionOptions::Seed>(
          "segmentation.seed",
          [](S& s) -> ExpansionOptions::Seed& { return s.config.segmenter.expansion.seed; },
          kSeeds),
      field<double>("fusion.k", [](S& s) -> double& { return s.config.fusion.k; }),
      field<int>("fusion.samples", [](S& s) -> int& { return s.config.samples; }),
      field<double>("fusion.min_probability",
                    [](S& s) -> double& { return s.config.fusion.min_probability; }),
      field<double>("fusion.core_probability",
                    [](S& s) -> double& { return s.config.fusion.core_probability; }),
      field<double>("fusion.prune_below",
                    [](S& s) -> double& { return s.config.fusion.prune_below; }),
      field<double>("fusion.surface_band_m",
                    [](S& s) -> double& { return s.config.fusion.surface_band_m; }),
      field<double>("fusion.max_view_depth_m",
                    [](S& s) -> double& { return s.config.fusion.max_view_depth_m; }),
      field<bool>("fusion.decay", [](S& s) -> bool& { return s.config.fusion.decay; }),
      field<int>("fusion.min_object_voxels",
                 [](S& s) -> int& { return s.config.fusion.min_object_voxels; }),
      named<NoiseModel>(
          "fusion.noise_model", [](S& s) -> NoiseModel& { return s.config.noise_model; },
          kNoiseModels),
      named<NoiseAt>(
          "fusion.noise_at", [](S& s) -> NoiseAt& { return s.config.noise_at; }, kNoiseAt),
      field<std::uint64_t>("fusion.seed", [](S& s) -> std::uint64_t& { return s.config.seed; }),
      field<std::string>("frames.map", [](S& s) -> std::string& { return s.config.frames.map; }),
      field<std::string>("frames.odom", [](S& s) -> std::string& { return s.config.frames.odom; }),
      field<std::string>("frames.base_footprint",
                         [](S& s) -> std::string& { return s.config.frames.base_footprint; }),
      field<std::string>("frames.base_link",
                         [](S& s) -> std::string& { return s.config.frames.base_link; }),
      field<std::string>("frames.sensor",
                         [](S& s) -> std::string& { return s.config.frames.sensor; }),
      field<double>("navigation.robot_radius_m",
                    [](S& s) -> double& { return s.nav.robot_radius_m; }),
      field<double>("navigation.standoff_m", [](S& s) -> double& { return s.nav.standoff_m; }),
      field<bool>("navigation.unknown_is_free",
                  [](S& s) -> bool& { return s.nav.unknown_is_free; }),
      field<bool>("keep_raw_frames", [](S& s) -> bool& { return s.keep_raw_frames; }),
      field<std::string>("segmenter_2d", [](S& s) -> std::string& { return s.segmenter_2d; }),
  };
  return all;
}

// A class colour's key: "classes." and the class name.
constexpr std::string_view kClassPrefix = "classes.";

Error corrupt(const std::string& what) {
  return makeError(ErrorCode::kIo, "a stored session setting is corrupt: " + what);
}

}  // namespace

SettingRows settingRows(const SessionSettings& settings) {
  SessionSettings s = settings;
  SettingRows rows;
  for (const Field& f : fields()) rows.emplace_back(f.key, f.write(s));
  for (const auto& [name, colour] : s.colours) {
    rows.emplace_back(std::string(kClassPrefix) + name, toHexColour(colour));
  }
  return rows;
}

Result<SessionSettings> settingsOfRows(const std::string& name, const SettingRows& rows) {
  SessionSettings s;
  s.name = name;
  for (const auto& [key, value] : rows) {
    if (key.rfind(kClassPrefix, 0) == 0) {
      auto colour = parseHexColour(value);
      if (!colour.ok() || key.size() == kClassPrefix.size()) return corrupt(key + " = " + value);
      s.colours.emplace_back(key.substr(kClassPrefix.size()), *colour);
      continue;
    }
    const Field* f = nullptr;
    for (const Field& candidate : fields()) {
      if (key == candidate.key) f = &candidate;
    }
    if (f == nullptr) return corrupt("unknown key " + key);
    if (!f->read(s, value)) return corrupt(key + " = " + value);
  }
  return s;
}

Result<SettingRows> settingRowsOfSpecJson(const std::string& spec_json) {
  using nlohmann::json;
  const json j = json::parse(spec_json, nullptr, false);
  if (!j.is_object()) return corrupt("the stored specification is not a JSON object");
  SettingRows rows;
  // A value as the rows write it; false when it is of no settings' type.
  auto value = [](const json& v, std::string& out) {
    if (v.is_boolean()) {
      out = text(v.get<bool>());
    } else if (v.is_number_unsigned()) {
      out = text(v.get<std::uint64_t>());
    } else if (v.is_number_integer()) {
      out = std::to_string(v.get<std::int64_t>());
    } else if (v.is_number()) {
      out = text(v.get<double>());
    } else if (v.is_string()) {
      out = v.get<std::string>();
    } else {
      return false;
    }
    return true;
  };
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string& key = it.key();
    const json& v = it.value();
    if (key == "name" || v.is_null()) continue;
    if (v.is_object()) {
      for (auto inner = v.begin(); inner != v.end(); ++inner) {
        std::string text_value;
        if (inner.value().is_null()) continue;
        if (!value(inner.value(), text_value)) return corrupt(key + "." + inner.key());
        rows.emplace_back(key + "." + inner.key(), text_value);
      }
      continue;
    }
    std::string text_value;
    if (!value(v, text_value)) return corrupt(key);
    rows.emplace_back(key, text_value);
  }
  // The rows must read as settings: nothing of the old document is lost unnoticed.
  auto check = settingsOfRows(j.value("name", ""), rows);
  if (!check.ok()) return check.error();
  return settingRows(*check);
}

}  // namespace semmap::server
