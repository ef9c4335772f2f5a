#include "semmap/proto/frame.h"

#include "reading.h"

namespace semmap::proto {

using detail::boxAt;
using detail::pointAt;
using detail::reading;
using detail::transformAt;

namespace {

// The public overloads stay visible beside the ones below.
using proto::toJson;

json toJson(const DetectionAnswer& d) {
  json j = {{"instance", d.instance},
            {"class", d.class_name},
            {"score", number(d.score)},
            {"points", d.points},
            {"voxels", d.voxels}};
  if (!d.dropped.empty()) {
    j["dropped"] = d.dropped;
  } else {
    j["sensor"] = {{"centroid", toJson(d.centroid_S)}, {"box", toJson(d.box_S)}};
    j["map"] = {{"centroid", toJson(d.centroid_map)}, {"box", toJson(d.box_map)}};
  }
  return j;
}

DetectionAnswer detectionAt(const json& j) {
  DetectionAnswer d;
  d.instance = j.at("instance").get<std::uint32_t>();
  d.class_name = j.at("class").get<std::string>();
  d.score = j.at("score").get<float>();
  d.points = j.at("points").get<std::uint64_t>();
  d.voxels = j.at("voxels").get<std::uint64_t>();
  if (j.contains("dropped")) {
    d.dropped = j["dropped"].get<std::string>();
  } else {
    d.centroid_S = pointAt(j.at("sensor").at("centroid"), "sensor.centroid");
    d.box_S = boxAt(j.at("sensor").at("box"), "sensor.box");
    d.centroid_map = pointAt(j.at("map").at("centroid"), "map.centroid");
    d.box_map = boxAt(j.at("map").at("box"), "map.box");
  }
  return d;
}

json toJson(const FrameLogEntry& e) {
  return {{"sequence", e.sequence},
          {"stamp", e.stamp_s},
          {"received", e.received_s},
          {"robot_pose", e.robot_pose ? toJson(*e.robot_pose) : json(nullptr)},
          {"raw", e.raw}};
}

void entryAt(const json& j, FrameLogEntry& e) {
  e.sequence = j.at("sequence").get<std::uint32_t>();
  e.stamp_s = j.at("stamp").get<double>();
  e.received_s = j.at("received").get<double>();
  e.robot_pose.reset();
  if (!j.at("robot_pose").is_null()) e.robot_pose = transformAt(j["robot_pose"], "robot_pose");
  e.raw = j.at("raw").get<bool>();
}

}  // namespace

std::uint32_t FrameAnswer::kept() const {
  std::uint32_t n = 0;
  for (const DetectionAnswer& d : detections) n += d.dropped.empty() ? 1 : 0;
  return n;
}

json toJson(const FrameAnswer& a) {
  json detections = json::array();
  for (const DetectionAnswer& d : a.detections) detections.push_back(toJson(d));
  json j = {{"sequence", a.sequence},
            {"stamp", a.stamp_s},
            {"detections", detections},
            {"fusion",
             {{"observed_cells", a.fusion.observed_cells},
              {"decayed_cells", a.fusion.decayed_cells},
              {"pruned_cells", a.fusion.pruned_cells},
              {"cells", a.fusion.cells}}},
            {"T_map_sensor", toJson(a.T_map_sensor)},
            {"times_ms", a.times_ms},
            {"objects", a.objects}};
  if (!a.segmenter_2d.empty()) {
    json found = json::array();
    for (const Segmented2dInstance& i : a.segmented_2d) {
      found.push_back({{"id", i.id},
                       {"class", i.class_name},
                       {"score", number(i.score)},
                       {"box", {i.box[0], i.box[1], i.box[2], i.box[3]}},
                       {"pixels", i.pixels}});
    }
    j["segmented_2d"] = {{"segmenter", a.segmenter_2d}, {"instances", found}};
  }
  if (a.localized) j["localized"] = toJson(*a.localized);
  return j;
}

Status fromJson(const json& j, FrameAnswer& a) {
  return reading("a frame's answer", [&]() -> Status {
    a = FrameAnswer{};
    a.sequence = j.at("sequence").get<std::uint32_t>();
    a.stamp_s = j.at("stamp").get<double>();
    for (const json& d : j.at("detections")) a.detections.push_back(detectionAt(d));
    const json& f = j.at("fusion");
    a.fusion = {f.at("observed_cells").get<std::uint64_t>(),
                f.at("decayed_cells").get<std::uint64_t>(),
                f.at("pruned_cells").get<std::uint64_t>(), f.at("cells").get<std::uint64_t>()};
    a.T_map_sensor = transformAt(j.at("T_map_sensor"), "T_map_sensor");
    a.times_ms = j.at("times_ms").get<std::map<std::string, double>>();
    a.objects = j.at("objects").get<std::uint32_t>();
    if (j.contains("segmented_2d")) {
      const json& s = j["segmented_2d"];
      a.segmenter_2d = s.at("segmenter").get<std::string>();
      for (const json& i : s.at("instances")) {
        Segmented2dInstance x;
        x.id = i.at("id").get<std::uint32_t>();
        x.class_name = i.at("class").get<std::string>();
        x.score = i.at("score").get<float>();
        for (int k = 0; k < 4; ++k) x.box[k] = i.at("box").at(k).get<int>();
        x.pixels = i.at("pixels").get<std::uint64_t>();
        a.segmented_2d.push_back(x);
      }
    }
    if (j.contains("localized")) {
      if (Status st = fromJson(j["localized"], a.localized.emplace()); !st.ok()) return st;
    }
    return {};
  });
}

json toJson(const FrameLog& l) {
  json list = json::array();
  for (const FrameLogEntry& e : l.frames) list.push_back(toJson(e));
  return {{"frames", list}};
}

Status fromJson(const json& j, FrameLog& out) {
  return reading("the frame log", [&]() -> Status {
    out.frames.clear();
    for (const json& e : j.at("frames")) entryAt(e, out.frames.emplace_back());
    return {};
  });
}

json toJson(const FrameRecord& r) {
  json j = toJson(static_cast<const FrameLogEntry&>(r));
  j["meta"] = r.meta;
  j["result"] = r.result;
  return j;
}

Status fromJson(const json& j, FrameRecord& out) {
  return reading("a frame record", [&]() -> Status {
    entryAt(j, out);
    out.meta = j.at("meta");
    out.result = j.at("result");
    return {};
  });
}

json toJson(const Trajectory& t) {
  json list = json::array();
  for (const TrajectoryPose& p : t.poses) {
    json pose = toJson(p.T_map_base);
    pose["sequence"] = p.sequence;
    pose["stamp"] = p.stamp_s;
    list.push_back(pose);
  }
  return {{"frame_id", "map"}, {"poses", list}};
}

Status fromJson(const json& j, Trajectory& out) {
  return reading("the trajectory", [&]() -> Status {
    out.poses.clear();
    for (const json& p : j.at("poses")) {
      out.poses.push_back({p.at("sequence").get<std::uint32_t>(), p.at("stamp").get<double>(),
                           transformAt(p, "pose")});
    }
    return {};
  });
}

}  // namespace semmap::proto
