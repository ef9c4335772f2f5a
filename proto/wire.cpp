#include "semmap/proto/wire.h"

#include <cmath>
#include <cstdlib>
#include <initializer_list>
#include <sstream>

namespace semmap::proto {

namespace {

Error bad(const std::string& message) { return makeError(ErrorCode::kInvalidArgument, message); }

Status onlyKeys(const json& j, std::initializer_list<const char*> keys, const std::string& where) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    bool known = false;
    for (const char* k : keys) known = known || it.key() == k;
    if (!known) return bad(where + ": unknown field \"" + it.key() + "\"");
  }
  return {};
}

Status readNumber(const json& j, const char* key, const std::string& where, double& out) {
  if (!j.contains(key)) return {};
  const json& v = j[key];
  if (!v.is_number() || !std::isfinite(v.get<double>())) {
    return bad(where + "." + key + " must be a finite number");
  }
  out = v.get<double>();
  return {};
}

Status readInt(const json& j, const char* key, const std::string& where, int& out) {
  if (!j.contains(key)) return {};
  const json& v = j[key];
  if (!v.is_number_integer() || v.get<long long>() < -1000000000 ||
      v.get<long long>() > 1000000000) {
    return bad(where + "." + key + " must be an integer");
  }
  out = v.get<int>();
  return {};
}

Status readBool(const json& j, const char* key, const std::string& where, bool& out) {
  if (!j.contains(key)) return {};
  if (!j[key].is_boolean()) return bad(where + "." + key + " must be true or false");
  out = j[key].get<bool>();
  return {};
}

Status readString(const json& j, const char* key, const std::string& where, std::string& out) {
  if (!j.contains(key)) return {};
  if (!j[key].is_string()) return bad(where + "." + key + " must be a string");
  out = j[key].get<std::string>();
  return {};
}

Result<Eigen::Vector3d> readVector3(const json& j, const std::string& where) {
  if (!j.is_array() || j.size() != 3) return bad(where + " must be an array of 3 numbers");
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i) {
    if (!j[i].is_number() || !std::isfinite(j[i].get<double>())) {
      return bad(where + " must be an array of 3 finite numbers");
    }
    v[i] = j[i].get<double>();
  }
  return v;
}

const char* floorName(SupportPlaneOptions::Mode m) {
  switch (m) {
    case SupportPlaneOptions::Mode::kOff:
      return "off";
    case SupportPlaneOptions::Mode::kGiven:
      return "frame_tree";
    case SupportPlaneOptions::Mode::kRansac:
      return "ransac";
  }
  return "off";
}

Status parseSegmentation(const json& j, SessionSpec& spec) {
  const std::string w = "segmentation";
  if (!j.is_object()) return bad(w + " must be an object");
  if (Status s = onlyKeys(j,
                          {"method", "voxel_m", "erosion_kernel_px", "floor", "floor_distance_m",
                           "contact_voxels", "min_points_per_voxel", "seed"},
                          w);
      !s.ok()) {
    return s;
  }
  SegmenterOptions& o = spec.config.segmenter;
  if (Status s = readString(j, "method", w, spec.config.method); !s.ok()) return s;
  if (Status s = readNumber(j, "voxel_m", w, o.voxel_m); !s.ok()) return s;
  if (Status s = readInt(j, "erosion_kernel_px", w, o.erosion.kernel_px); !s.ok()) return s;
  if (Status s = readNumber(j, "floor_distance_m", w, o.support_plane.distance_m); !s.ok()) {
    return s;
  }
  if (Status s = readInt(j, "contact_voxels", w, o.expansion.contact_voxels); !s.ok()) return s;
  if (Status s = readInt(j, "min_points_per_voxel", w, o.expansion.min_points_per_voxel); !s.ok()) {
    return s;
  }
  if (j.contains("floor")) {
    const std::string f = j["floor"].is_string() ? j["floor"].get<std::string>() : "";
    if (f == "frame_tree") {
      o.support_plane.mode = SupportPlaneOptions::Mode::kGiven;
    } else if (f == "ransac") {
      o.support_plane.mode = SupportPlaneOptions::Mode::kRansac;
    } else if (f == "off") {
      o.support_plane.mode = SupportPlaneOptions::Mode::kOff;
    } else {
      return bad(
          "segmentation.floor must be \"frame_tree\" (z = 0 in base_footprint), \"ransac\" or "
          "\"off\"");
    }
  }
  if (j.contains("seed")) {
    const std::string s = j["seed"].is_string() ? j["seed"].get<std::string>() : "";
    if (s == "largest_component") {
      o.expansion.seed = ExpansionOptions::Seed::kLargestComponent;
    } else if (s == "centre_pixel") {
      o.expansion.seed = ExpansionOptions::Seed::kCentrePixel;
    } else {
      return bad("segmentation.seed must be \"largest_component\" or \"centre_pixel\"");
    }
  }
  return {};
}

Status parseFusion(const json& j, SessionSpec& spec) {
  const std::string w = "fusion";
  if (!j.is_object()) return bad(w + " must be an object");
  if (Status s = onlyKeys(
          j,
          {"k", "samples", "min_probability", "core_probability", "prune_below", "surface_band_m",
           "max_view_depth_m", "decay", "min_object_voxels", "noise_model", "noise_at", "seed"},
          w);
      !s.ok()) {
    return s;
  }
  FusionOptions& f = spec.config.fusion;
  for (auto [key, out] : {std::pair<const char*, double*>{"k", &f.k},
                          {"min_probability", &f.min_probability},
                          {"core_probability", &f.core_probability},
                          {"prune_below", &f.prune_below},
                          {"surface_band_m", &f.surface_band_m},
                          {"max_view_depth_m", &f.max_view_depth_m}}) {
    if (Status s = readNumber(j, key, w, *out); !s.ok()) return s;
  }
  if (Status s = readInt(j, "samples", w, spec.config.samples); !s.ok()) return s;
  if (Status s = readInt(j, "min_object_voxels", w, f.min_object_voxels); !s.ok()) return s;
  if (Status s = readBool(j, "decay", w, f.decay); !s.ok()) return s;
  if (j.contains("noise_model")) {
    const std::string m = j["noise_model"].is_string() ? j["noise_model"].get<std::string>() : "";
    if (m == "full") {
      spec.config.noise_model = NoiseModel::kFull;
    } else if (m == "diagonal") {
      spec.config.noise_model = NoiseModel::kDiagonal;
    } else {
      return bad("fusion.noise_model must be \"full\" or \"diagonal\"");
    }
  }
  if (j.contains("noise_at")) {
    const std::string m = j["noise_at"].is_string() ? j["noise_at"].get<std::string>() : "";
    if (m == "robot_pose") {
      spec.config.noise_at = NoiseAt::kRobotPose;
    } else if (m == "odom") {
      spec.config.noise_at = NoiseAt::kOdomFrame;
    } else {
      return bad("fusion.noise_at must be \"robot_pose\" or \"odom\"");
    }
  }
  if (j.contains("seed")) {
    if (!j["seed"].is_number_unsigned()) return bad("fusion.seed must be a non-negative integer");
    spec.config.seed = j["seed"].get<std::uint64_t>();
  }
  return {};
}

}  // namespace

Result<SessionSpec> parseSessionSpec(const json& j) {
  if (!j.is_object()) return bad("the session must be a JSON object");
  if (Status s = onlyKeys(j,
                          {"name", "voxel_m", "segmentation", "fusion", "frames", "classes",
                           "navigation", "keep_raw_frames", "segmenter_2d"},
                          "session");
      !s.ok()) {
    return s.error();
  }
  SessionSpec spec;
  if (!j.contains("name") || !j["name"].is_string()) return bad("session.name must be a string");
  spec.name = j["name"].get<std::string>();
  if (spec.name.empty() || spec.name.size() > 128) {
    return bad("session.name must have 1 to 128 characters");
  }
  for (unsigned char c : spec.name) {
    if (c < 0x20 || c == 0x7f) return bad("session.name must not hold control characters");
  }
  if (Status s = readNumber(j, "voxel_m", "session", spec.config.fusion.voxel_m); !s.ok()) {
    return s.error();
  }
  if (j.contains("segmentation")) {
    if (Status s = parseSegmentation(j["segmentation"], spec); !s.ok()) return s.error();
  }
  if (j.contains("fusion")) {
    if (Status s = parseFusion(j["fusion"], spec); !s.ok()) return s.error();
  }
  if (j.contains("frames")) {
    const json& f = j["frames"];
    if (!f.is_object()) return bad("session.frames must be an object");
    if (Status s = onlyKeys(f, {"map", "odom", "base_footprint", "base_link", "sensor"}, "frames");
        !s.ok()) {
      return s.error();
    }
    FrameNames& n = spec.config.frames;
    for (auto [key, out] : {std::pair<const char*, std::string*>{"map", &n.map},
                            {"odom", &n.odom},
                            {"base_footprint", &n.base_footprint},
                            {"base_link", &n.base_link},
                            {"sensor", &n.sensor}}) {
      if (Status s = readString(f, key, "frames", *out); !s.ok()) return s.error();
    }
  }
  if (j.contains("classes")) {
    const json& c = j["classes"];
    if (!c.is_object()) return bad("session.classes must map class names to \"#rrggbb\" colours");
    if (c.size() > 1024) return makeError(ErrorCode::kTooLarge, "more than 1024 class colours");
    for (auto it = c.begin(); it != c.end(); ++it) {
      auto checked = checkClassName(it.key(), "session.classes");
      if (!checked.ok()) return checked.error();
      const std::string name = *checked;
      if (!it.value().is_string()) return bad("the colour of class " + name + " must be a string");
      auto colour = parseHexColour(it.value().get<std::string>());
      if (!colour.ok()) return bad("class " + name + ": " + colour.error().message);
      spec.colours.emplace_back(name, *colour);
    }
  }
  if (j.contains("navigation")) {
    const json& n = j["navigation"];
    if (!n.is_object()) return bad("session.navigation must be an object");
    if (Status s = onlyKeys(n, {"robot_radius_m", "standoff_m", "unknown_is_free"}, "navigation");
        !s.ok()) {
      return s.error();
    }
    if (Status s = readNumber(n, "robot_radius_m", "navigation", spec.nav.robot_radius_m); !s.ok())
      return s.error();
    if (Status s = readNumber(n, "standoff_m", "navigation", spec.nav.standoff_m); !s.ok())
      return s.error();
    if (Status s = readBool(n, "unknown_is_free", "navigation", spec.nav.unknown_is_free); !s.ok())
      return s.error();
    if (Status s = validate(spec.nav); !s.ok()) return bad("navigation: " + s.error().message);
  }
  if (Status s = readBool(j, "keep_raw_frames", "session", spec.keep_raw_frames); !s.ok()) {
    return s.error();
  }
  if (j.contains("segmenter_2d") && !j["segmenter_2d"].is_null()) {
    // Whether the server has it is checked when the session is created.
    if (!j["segmenter_2d"].is_string() || j["segmenter_2d"].get<std::string>().empty() ||
        j["segmenter_2d"].get<std::string>().size() > 64) {
      return bad(
          "session.segmenter_2d must be null or the name of one of the server's 2D "
          "segmenters (1 to 64 characters)");
    }
    spec.segmenter_2d = j["segmenter_2d"].get<std::string>();
  }
  if (Status s = validate(spec.config); !s.ok()) return s.error();
  return spec;
}

json toJson(const SessionSpec& spec) {
  const SessionConfig& c = spec.config;
  const FusionOptions& f = c.fusion;
  const SegmenterOptions& o = c.segmenter;
  json classes = json::object();
  for (const auto& [name, colour] : spec.colours) classes[name] = toHexColour(colour);
  return {
      {"name", spec.name},
      {"voxel_m", f.voxel_m},
      {"segmentation",
       {{"method", c.method},
        {"voxel_m", o.voxel_m},
        {"erosion_kernel_px", o.erosion.kernel_px},
        {"floor", floorName(o.support_plane.mode)},
        {"floor_distance_m", o.support_plane.distance_m},
        {"contact_voxels", o.expansion.contact_voxels},
        {"min_points_per_voxel", o.expansion.min_points_per_voxel},
        {"seed", o.expansion.seed == ExpansionOptions::Seed::kLargestComponent ? "largest_component"
                                                                               : "centre_pixel"}}},
      {"fusion",
       {{"k", f.k},
        {"samples", c.samples},
        {"min_probability", f.min_probability},
        {"core_probability", f.core_probability},
        {"prune_below", f.prune_below},
        {"surface_band_m", f.surface_band_m},
        {"max_view_depth_m", f.max_view_depth_m},
        {"decay", f.decay},
        {"min_object_voxels", f.min_object_voxels},
        {"noise_model", c.noise_model == NoiseModel::kFull ? "full" : "diagonal"},
        {"noise_at", c.noise_at == NoiseAt::kRobotPose ? "robot_pose" : "odom"},
        {"seed", c.seed}}},
      {"frames",
       {{"map", c.frames.map},
        {"odom", c.frames.odom},
        {"base_footprint", c.frames.base_footprint},
        {"base_link", c.frames.base_link},
        {"sensor", c.frames.sensor}}},
      {"classes", classes},
      {"navigation",
       {{"robot_radius_m", spec.nav.robot_radius_m},
        {"standoff_m", spec.nav.standoff_m},
        {"unknown_is_free", spec.nav.unknown_is_free}}},
      {"keep_raw_frames", spec.keep_raw_frames},
      {"segmenter_2d", spec.segmenter_2d.empty() ? json(nullptr) : json(spec.segmenter_2d)}};
}

ClassRegistry registryOf(const SessionSpec& spec) {
  ClassRegistry r;
  for (const auto& [name, colour] : spec.colours) {
    // The names were checked non-empty when the spec was parsed; setColour fails only on empty.
    (void)r.setColour(name, colour);
  }
  return r;
}

Result<Eigen::Isometry3d> parseTransform(const json& j, const std::string& where) {
  if (!j.is_object() || !j.contains("translation") || !j.contains("rotation")) {
    return bad(where + " needs \"translation\" [x, y, z] and \"rotation\" [x, y, z, w]");
  }
  auto t = readVector3(j["translation"], where + ".translation");
  if (!t.ok()) return t.error();
  const json& r = j["rotation"];
  if (!r.is_array() || r.size() != 4) return bad(where + ".rotation must be [x, y, z, w]");
  double q[4];
  for (int i = 0; i < 4; ++i) {
    if (!r[i].is_number() || !std::isfinite(r[i].get<double>())) {
      return bad(where + ".rotation must hold 4 finite numbers");
    }
    q[i] = r[i].get<double>();
  }
  const Eigen::Quaterniond quat(q[3], q[0], q[1], q[2]);
  if (std::abs(quat.norm() - 1.0) > 1e-3) {
    return bad(where + ".rotation is not a unit quaternion (norm " + std::to_string(quat.norm()) +
               ")");
  }
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = quat.normalized().toRotationMatrix();
  T.translation() = *t;
  return T;
}

json toJson(const Eigen::Isometry3d& T) {
  const Eigen::Quaterniond q(T.rotation());
  const Eigen::Vector3d t = T.translation();
  return {{"translation", {t.x(), t.y(), t.z()}}, {"rotation", {q.x(), q.y(), q.z(), q.w()}}};
}

json matrixJson(const Eigen::Isometry3d& T) {
  json m = json::array();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) m.push_back(T.matrix()(r, c));
  }
  return m;
}

Result<Eigen::Isometry3d> parseMatrix(const json& j) {
  if (!j.is_array() || j.size() != 12) return makeError(ErrorCode::kIo, "a stored pose is corrupt");
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 12; ++i) {
    if (!j[i].is_number()) return makeError(ErrorCode::kIo, "a stored pose is corrupt");
    T.matrix()(i / 4, i % 4) = j[i].get<double>();
  }
  return T;
}

Result<FrameEdge> parseEdge(const json& j, const std::string& where) {
  if (!j.is_object()) return bad(where + " must be an object");
  if (Status s = onlyKeys(j, {"parent", "child", "translation", "rotation"}, where); !s.ok()) {
    return s.error();
  }
  FrameEdge e;
  if (!j.contains("parent") || !j["parent"].is_string() || !j.contains("child") ||
      !j["child"].is_string()) {
    return bad(where + " needs \"parent\" and \"child\" frame names");
  }
  e.parent = j["parent"].get<std::string>();
  e.child = j["child"].get<std::string>();
  auto T = parseTransform(j, where);
  if (!T.ok()) return T.error();
  e.T_parent_child = *T;
  return e;
}

json toJson(const FrameEdge& e) {
  json j = toJson(e.T_parent_child);
  j["parent"] = e.parent;
  j["child"] = e.child;
  return j;
}

json parseRequestJson(std::string_view text) {
  constexpr int kMaxDepth = 64;
  bool too_deep = false;
  json j = json::parse(
      text,
      [&](int depth, json::parse_event_t, json&) {
        if (depth > kMaxDepth) too_deep = true;
        return !too_deep;
      },
      false);
  return too_deep ? json(json::value_t::discarded) : j;
}

std::string dumpSafe(const json& j) {
  return j.dump(-1, ' ', false, json::error_handler_t::replace);
}

Result<std::string> checkClassName(const std::string& name, const std::string& where) {
  const std::string n = normalizeClassName(name);
  bool valid_utf8 = true;
  try {
    (void)json(n).dump();
  } catch (const json::exception&) {
    valid_utf8 = false;
  }
  if (n.empty() || n.size() > 64 || !valid_utf8) {
    return bad(where + " must be a class name of 1 to 64 characters of UTF-8");
  }
  return n;
}

Result<PinholeIntrinsics> parseIntrinsics(const json& j, const std::string& where) {
  if (!j.is_object()) return bad(where + " must be a JSON object");
  for (const char* key : {"width", "height"}) {
    if (!j.contains(key) || !j[key].is_number_integer() || j[key].get<long long>() < 1 ||
        j[key].get<long long>() > 65535) {
      return bad(where + "." + key + " must be an integer in [1, 65535]");
    }
  }
  for (const char* key : {"fx", "fy", "cx", "cy"}) {
    if (!j.contains(key) || !j[key].is_number() || !std::isfinite(j[key].get<double>())) {
      return bad(where + "." + key + " must be a finite number");
    }
  }
  PinholeIntrinsics K;
  K.width = j["width"].get<int>();
  K.height = j["height"].get<int>();
  K.fx = j["fx"].get<double>();
  K.fy = j["fy"].get<double>();
  K.cx = j["cx"].get<double>();
  K.cy = j["cy"].get<double>();
  if (Status s = K.validate(); !s.ok()) return bad(where + ": " + s.error().message);
  return K;
}

json toJson(const Eigen::Vector3f& v) { return json::array({v.x(), v.y(), v.z()}); }

json toJson(const Aabb& box) { return {{"min", toJson(box.min)}, {"max", toJson(box.max)}}; }

json toJson(const SemanticObject& o) {
  return {{"id", o.id},
          {"class", o.class_name},
          {"centroid", toJson(o.centroid)},
          {"box", toJson(o.box)},
          {"confidence", o.confidence},
          {"voxels", o.voxels},
          {"observations", o.observations},
          {"first_seen", o.first_seen},
          {"last_seen", o.last_seen}};
}

Result<SemanticObject> parseObject(const json& j) {
  try {
    SemanticObject o;
    o.id = j.at("id").get<std::uint32_t>();
    o.class_name = j.at("class").get<std::string>();
    for (int i = 0; i < 3; ++i) {
      o.centroid[i] = j.at("centroid").at(i).get<float>();
      o.box.min[i] = j.at("box").at("min").at(i).get<float>();
      o.box.max[i] = j.at("box").at("max").at(i).get<float>();
    }
    o.confidence = j.at("confidence").get<float>();
    o.voxels = j.at("voxels").get<std::size_t>();
    o.observations = j.at("observations").get<std::uint32_t>();
    o.first_seen = j.at("first_seen").get<double>();
    o.last_seen = j.at("last_seen").get<double>();
    return o;
  } catch (const json::exception& e) {
    return makeError(ErrorCode::kIo, std::string("stored object: ") + e.what());
  }
}

json toJson(const DetectionResult& d) {
  json j = {{"instance", d.instance},
            {"class", d.class_name},
            {"score", d.score},
            {"points", d.points},
            {"voxels", d.voxels}};
  if (!d.dropped_reason.empty()) {
    j["dropped"] = d.dropped_reason;
  } else {
    j["sensor"] = {{"centroid", toJson(d.centroid_sensor)}, {"box", toJson(d.box_sensor)}};
    j["map"] = {{"centroid", toJson(d.centroid_map)}, {"box", toJson(d.box_map)}};
  }
  return j;
}

json toJson(const FrameResult& r) {
  json detections = json::array();
  for (const DetectionResult& d : r.detections) detections.push_back(toJson(d));
  return {{"sequence", r.sequence},
          {"detections", detections},
          {"fusion",
           {{"observed_cells", r.fusion.observed_cells},
            {"decayed_cells", r.fusion.decayed_cells},
            {"pruned_cells", r.fusion.pruned_cells},
            {"cells", r.fusion.cells}}},
          {"T_map_sensor", toJson(r.T_map_sensor)}};
}

namespace {

Result<std::vector<double>> parseNumbers(const std::string& text, std::size_t count,
                                         const std::string& name) {
  std::vector<double> out;
  std::size_t start = 0;
  while (start <= text.size() && out.size() <= count) {
    const std::size_t end = std::min(text.find(',', start), text.size());
    const std::string item = text.substr(start, end - start);
    char* stop = nullptr;
    const double v = std::strtod(item.c_str(), &stop);
    if (item.empty() || stop != item.c_str() + item.size() || !std::isfinite(v)) {
      break;
    }
    out.push_back(v);
    start = end + 1;
    if (end == text.size()) {
      if (out.size() == count) return out;
      break;
    }
  }
  return bad(name + " must be " + std::to_string(count) + " comma-separated finite numbers");
}

}  // namespace

Result<Eigen::Vector3f> parsePoint(const std::string& text, const std::string& name) {
  auto v = parseNumbers(text, 3, name);
  if (!v.ok()) return v.error();
  const Eigen::Vector3f p(static_cast<float>((*v)[0]), static_cast<float>((*v)[1]),
                          static_cast<float>((*v)[2]));
  if (!p.allFinite()) return bad(name + " is beyond the range of single-precision numbers");
  return p;
}

Result<Aabb> parseBox(const std::string& text, const std::string& name) {
  auto v = parseNumbers(text, 6, name);
  if (!v.ok()) return v.error();
  Aabb box;
  for (int i = 0; i < 3; ++i) {
    box.min[i] = static_cast<float>((*v)[static_cast<std::size_t>(i)]);
    box.max[i] = static_cast<float>((*v)[static_cast<std::size_t>(i) + 3]);
    if (!std::isfinite(box.min[i]) || !std::isfinite(box.max[i])) {
      return bad(name + " is beyond the range of single-precision numbers");
    }
    if (box.min[i] > box.max[i]) return bad(name + ": min must not exceed max");
  }
  return box;
}

}  // namespace semmap::proto
