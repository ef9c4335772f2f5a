#include "semmap/proto/session.h"

#include <cmath>
#include <initializer_list>

#include "reading.h"
#include "semmap/core/class_registry.h"
#include "semmap/core/names.h"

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

Status read(const json& j, const char* key, const std::string& where, std::optional<double>& out) {
  if (!j.contains(key)) return {};
  const json& v = j[key];
  if (!v.is_number() || !std::isfinite(v.get<double>())) {
    return bad(where + "." + key + " must be a finite number");
  }
  out = v.get<double>();
  return {};
}

Status read(const json& j, const char* key, const std::string& where, std::optional<int>& out) {
  if (!j.contains(key)) return {};
  const json& v = j[key];
  if (!v.is_number_integer() || v.get<long long>() < -1000000000 ||
      v.get<long long>() > 1000000000) {
    return bad(where + "." + key + " must be an integer");
  }
  out = v.get<int>();
  return {};
}

Status read(const json& j, const char* key, const std::string& where, std::optional<bool>& out) {
  if (!j.contains(key)) return {};
  if (!j[key].is_boolean()) return bad(where + "." + key + " must be true or false");
  out = j[key].get<bool>();
  return {};
}

Status read(const json& j, const char* key, const std::string& where,
            std::optional<std::string>& out) {
  if (!j.contains(key)) return {};
  if (!j[key].is_string()) return bad(where + "." + key + " must be a string");
  out = j[key].get<std::string>();
  return {};
}

// A string that must be one of `choices`; `message` says so.
Status readChoice(const json& j, const char* key, std::initializer_list<const char*> choices,
                  const std::string& message, std::optional<std::string>& out) {
  if (!j.contains(key)) return {};
  const std::string v = j[key].is_string() ? j[key].get<std::string>() : "";
  for (const char* c : choices) {
    if (v == c) {
      out = v;
      return {};
    }
  }
  return bad(message);
}

template <typename T>
void put(json& j, const char* key, const std::optional<T>& v) {
  if (v) j[key] = *v;
}

Status readSegmentation(const json& j, SegmentationSpec& s) {
  const std::string w = "segmentation";
  if (!j.is_object()) return bad(w + " must be an object");
  if (Status st = onlyKeys(j,
                           {"method", "voxel_m", "erosion_kernel_px", "floor", "floor_distance_m",
                            "contact_voxels", "min_points_per_voxel", "seed"},
                           w);
      !st.ok()) {
    return st;
  }
  for (Status st : {read(j, "method", w, s.method), read(j, "voxel_m", w, s.voxel_m),
                    read(j, "erosion_kernel_px", w, s.erosion_kernel_px),
                    read(j, "floor_distance_m", w, s.floor_distance_m),
                    read(j, "contact_voxels", w, s.contact_voxels),
                    read(j, "min_points_per_voxel", w, s.min_points_per_voxel),
                    readChoice(j, "floor", {"frame_tree", "ransac", "off"},
                               "segmentation.floor must be \"frame_tree\" (z = 0 in "
                               "base_footprint), \"ransac\" or \"off\"",
                               s.floor),
                    readChoice(j, "seed", {"largest_component", "centre_pixel"},
                               "segmentation.seed must be \"largest_component\" or "
                               "\"centre_pixel\"",
                               s.seed)}) {
    if (!st.ok()) return st;
  }
  return {};
}

Status readFusion(const json& j, FusionSpec& f) {
  const std::string w = "fusion";
  if (!j.is_object()) return bad(w + " must be an object");
  if (Status st = onlyKeys(
          j,
          {"k", "samples", "min_probability", "core_probability", "prune_below", "surface_band_m",
           "max_view_depth_m", "decay", "min_object_voxels", "noise_model", "noise_at", "seed"},
          w);
      !st.ok()) {
    return st;
  }
  for (Status st :
       {read(j, "k", w, f.k), read(j, "min_probability", w, f.min_probability),
        read(j, "core_probability", w, f.core_probability),
        read(j, "prune_below", w, f.prune_below), read(j, "surface_band_m", w, f.surface_band_m),
        read(j, "max_view_depth_m", w, f.max_view_depth_m), read(j, "samples", w, f.samples),
        read(j, "min_object_voxels", w, f.min_object_voxels), read(j, "decay", w, f.decay),
        readChoice(j, "noise_model", {"full", "diagonal"},
                   "fusion.noise_model must be \"full\" or \"diagonal\"", f.noise_model),
        readChoice(j, "noise_at", {"robot_pose", "odom"},
                   "fusion.noise_at must be \"robot_pose\" or \"odom\"", f.noise_at)}) {
    if (!st.ok()) return st;
  }
  if (j.contains("seed")) {
    if (!j["seed"].is_number_unsigned()) return bad("fusion.seed must be a non-negative integer");
    f.seed = j["seed"].get<std::uint64_t>();
  }
  return {};
}

Status readFrames(const json& f, FrameNamesSpec& n) {
  if (!f.is_object()) return bad("session.frames must be an object");
  if (Status st = onlyKeys(f, {"map", "odom", "base_footprint", "base_link", "sensor"}, "frames");
      !st.ok()) {
    return st;
  }
  for (Status st :
       {read(f, "map", "frames", n.map), read(f, "odom", "frames", n.odom),
        read(f, "base_footprint", "frames", n.base_footprint),
        read(f, "base_link", "frames", n.base_link), read(f, "sensor", "frames", n.sensor)}) {
    if (!st.ok()) return st;
  }
  return {};
}

Status readClasses(const json& c, std::vector<std::pair<std::string, Rgb>>& out) {
  if (!c.is_object()) return bad("session.classes must map class names to \"#rrggbb\" colours");
  if (c.size() > 1024) return makeError(ErrorCode::kTooLarge, "more than 1024 class colours");
  for (auto it = c.begin(); it != c.end(); ++it) {
    auto name = checkClassName(it.key(), "session.classes");
    if (!name.ok()) return name.error();
    if (!it.value().is_string()) return bad("the colour of class " + *name + " must be a string");
    auto colour = parseHexColour(it.value().get<std::string>());
    if (!colour.ok()) return bad("class " + *name + ": " + colour.error().message);
    out.emplace_back(*name, *colour);
  }
  return {};
}

Status readNavigation(const json& n, NavigationSpec& s) {
  if (!n.is_object()) return bad("session.navigation must be an object");
  if (Status st = onlyKeys(n, {"robot_radius_m", "standoff_m", "unknown_is_free"}, "navigation");
      !st.ok()) {
    return st;
  }
  for (Status st : {read(n, "robot_radius_m", "navigation", s.robot_radius_m),
                    read(n, "standoff_m", "navigation", s.standoff_m),
                    read(n, "unknown_is_free", "navigation", s.unknown_is_free)}) {
    if (!st.ok()) return st;
  }
  return {};
}

Status checkSessionName(const std::string& name) {
  auto checked = checkName(name, NameKind::kSession, "session.name");
  if (!checked.ok()) return checked.error();
  return {};
}

}  // namespace

Status fromJson(const json& j, SessionSpec& spec) {
  if (!j.is_object()) return bad("the session must be a JSON object");
  if (Status st = onlyKeys(j,
                           {"name", "voxel_m", "segmentation", "fusion", "frames", "classes",
                            "navigation", "keep_raw_frames", "segmenter_2d"},
                           "session");
      !st.ok()) {
    return st;
  }
  spec = SessionSpec{};
  if (!j.contains("name") || !j["name"].is_string()) return bad("session.name must be a string");
  spec.name = j["name"].get<std::string>();
  if (Status st = checkSessionName(spec.name); !st.ok()) return st;
  if (Status st = read(j, "voxel_m", "session", spec.voxel_m); !st.ok()) return st;
  if (j.contains("segmentation")) {
    if (Status st = readSegmentation(j["segmentation"], spec.segmentation); !st.ok()) return st;
  }
  if (j.contains("fusion")) {
    if (Status st = readFusion(j["fusion"], spec.fusion); !st.ok()) return st;
  }
  if (j.contains("frames")) {
    if (Status st = readFrames(j["frames"], spec.frames); !st.ok()) return st;
  }
  if (j.contains("classes")) {
    if (Status st = readClasses(j["classes"], spec.classes); !st.ok()) return st;
  }
  if (j.contains("navigation")) {
    if (Status st = readNavigation(j["navigation"], spec.navigation); !st.ok()) return st;
  }
  if (j.contains("keep_raw_frames")) {
    if (!j["keep_raw_frames"].is_boolean()) {
      return bad("session.keep_raw_frames must be true or false");
    }
    spec.keep_raw_frames = j["keep_raw_frames"].get<bool>();
  }
  if (j.contains("segmenter_2d") && !j["segmenter_2d"].is_null()) {
    // Whether the server has it is checked when the session is created.
    const json& s = j["segmenter_2d"];
    if (!s.is_string() || s.get<std::string>().empty() || s.get<std::string>().size() > 64) {
      return bad(
          "session.segmenter_2d must be null or the name of one of the server's 2D "
          "segmenters (1 to 64 characters)");
    }
    spec.segmenter_2d = s.get<std::string>();
  }
  return {};
}

json toJson(const SessionSpec& spec) {
  json j = {{"name", spec.name}};
  put(j, "voxel_m", spec.voxel_m);
  json s = json::object();
  const SegmentationSpec& g = spec.segmentation;
  put(s, "method", g.method);
  put(s, "voxel_m", g.voxel_m);
  put(s, "erosion_kernel_px", g.erosion_kernel_px);
  put(s, "floor", g.floor);
  put(s, "floor_distance_m", g.floor_distance_m);
  put(s, "contact_voxels", g.contact_voxels);
  put(s, "min_points_per_voxel", g.min_points_per_voxel);
  put(s, "seed", g.seed);
  json f = json::object();
  const FusionSpec& u = spec.fusion;
  put(f, "k", u.k);
  put(f, "samples", u.samples);
  put(f, "min_probability", u.min_probability);
  put(f, "core_probability", u.core_probability);
  put(f, "prune_below", u.prune_below);
  put(f, "surface_band_m", u.surface_band_m);
  put(f, "max_view_depth_m", u.max_view_depth_m);
  put(f, "decay", u.decay);
  put(f, "min_object_voxels", u.min_object_voxels);
  put(f, "noise_model", u.noise_model);
  put(f, "noise_at", u.noise_at);
  put(f, "seed", u.seed);
  json n = json::object();
  put(n, "map", spec.frames.map);
  put(n, "odom", spec.frames.odom);
  put(n, "base_footprint", spec.frames.base_footprint);
  put(n, "base_link", spec.frames.base_link);
  put(n, "sensor", spec.frames.sensor);
  json c = json::object();
  for (const auto& [name, colour] : spec.classes) c[name] = toHexColour(colour);
  json v = json::object();
  put(v, "robot_radius_m", spec.navigation.robot_radius_m);
  put(v, "standoff_m", spec.navigation.standoff_m);
  put(v, "unknown_is_free", spec.navigation.unknown_is_free);
  j["segmentation"] = s;
  j["fusion"] = f;
  j["frames"] = n;
  j["classes"] = c;
  j["navigation"] = v;
  j["keep_raw_frames"] = spec.keep_raw_frames;
  j["segmenter_2d"] = spec.segmenter_2d.empty() ? json(nullptr) : json(spec.segmenter_2d);
  return j;
}

json toJson(const SessionSummary& s) {
  json j = {{"id", s.id},
            {"name", s.name},
            {"created", s.created_s},
            {"frames", s.frames},
            {"cells", s.cells},
            {"objects", s.objects},
            {"last_stamp", s.last_stamp_s}};
  if (s.owner) j["owner"] = *s.owner;
  return j;
}

Status fromJson(const json& j, SessionSummary& s) {
  return readingJson("a session", [&]() -> Status {
    s.id = j.at("id").get<std::string>();
    s.name = j.at("name").get<std::string>();
    s.created_s = j.at("created").get<double>();
    s.frames = j.at("frames").get<std::uint32_t>();
    s.cells = j.at("cells").get<std::uint64_t>();
    s.objects = j.at("objects").get<std::uint32_t>();
    s.last_stamp_s = j.at("last_stamp").get<double>();
    if (j.contains("owner")) s.owner = j.at("owner").get<std::string>();
    return {};
  });
}

json toJson(const SessionDetails& d) {
  json j = toJson(static_cast<const SessionSummary&>(d));
  j["spec"] = toJson(d.spec);
  j["grid"] = d.grid;
  j["robot_pose"] = d.robot_pose ? toJson(*d.robot_pose) : json(nullptr);
  json classes = json::array();
  for (const ClassCount& c : d.classes) {
    classes.push_back(
        {{"name", c.name}, {"colour", c.colour}, {"voxels", c.voxels}, {"objects", c.objects}});
  }
  j["classes"] = classes;
  j["regions"] = toJson(RegionList{d.regions})["regions"];
  if (d.replayed_from) j["replayed_from"] = *d.replayed_from;
  if (d.replayed_frames) j["replayed_frames"] = *d.replayed_frames;
  return j;
}

Status fromJson(const json& j, SessionDetails& d) {
  if (Status st = fromJson(j, static_cast<SessionSummary&>(d)); !st.ok()) return st;
  return readingJson("a session's details", [&]() -> Status {
    if (Status st = fromJson(j.at("spec"), d.spec); !st.ok()) return st;
    d.grid = j.at("grid").get<bool>();
    d.robot_pose.reset();
    if (!j.at("robot_pose").is_null()) {
      auto T = parseTransform(j.at("robot_pose"), "robot_pose");
      if (!T.ok()) return T.error();
      d.robot_pose = *T;
    }
    d.classes.clear();
    for (const json& c : j.at("classes")) {
      d.classes.push_back({c.at("name").get<std::string>(), c.at("colour").get<std::string>(),
                           c.at("voxels").get<std::uint64_t>(),
                           c.at("objects").get<std::uint32_t>()});
    }
    d.regions.clear();
    if (j.contains("regions")) {
      RegionList regions;
      if (Status st = fromJson(json{{"regions", j["regions"]}}, regions); !st.ok()) return st;
      d.regions = std::move(regions.regions);
    }
    if (j.contains("replayed_from")) d.replayed_from = j["replayed_from"].get<std::string>();
    if (j.contains("replayed_frames")) {
      d.replayed_frames = j["replayed_frames"].get<std::uint32_t>();
    }
    return {};
  });
}

json toJson(const SessionList& l) { return {{"sessions", detail::arrayOf(l.sessions)}}; }

Status fromJson(const json& j, SessionList& out) {
  return readingJson("the session list",
                     [&]() -> Status { return detail::readEach(j.at("sessions"), out.sessions); });
}

json toJson(const Transforms& t) { return {{"transforms", detail::arrayOf(t.transforms)}}; }

Status fromJson(const json& j, Transforms& out) {
  if (!j.is_object() || !j.contains("transforms") || !j["transforms"].is_array()) {
    return bad(
        "the body must be {\"transforms\": [{\"parent\", \"child\", \"translation\", "
        "\"rotation\"}, ...]}");
  }
  const json& list = j["transforms"];
  if (list.size() > 64) return makeError(ErrorCode::kTooLarge, "more than 64 static transforms");
  out.transforms.clear();
  for (std::size_t i = 0; i < list.size(); ++i) {
    auto e = parseEdge(list[i], "transforms[" + std::to_string(i) + "]");
    if (!e.ok()) return e.error();
    out.transforms.push_back(*e);
  }
  return {};
}

}  // namespace semmap::proto
