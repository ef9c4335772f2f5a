#include "semmap/proto/event.h"

#include "reading.h"

namespace semmap::proto {

using detail::arrayOf;
using detail::boxAt;
using detail::pointAt;
using detail::readEach;
using detail::reading;
using detail::transformAt;

json toJson(const FrameEvent& e) {
  json detections = json::array();
  for (const FrameEvent::Detection& d : e.detections) {
    detections.push_back({{"class", d.class_name},
                          {"score", number(d.score)},
                          {"centroid", toJson(d.centroid)},
                          {"box", toJson(d.box)}});
  }
  return {{"sequence", e.sequence},
          {"stamp", e.stamp_s},
          {"robot_pose", e.robot_pose ? toJson(*e.robot_pose) : json(nullptr)},
          {"T_map_sensor", toJson(e.T_map_sensor)},
          {"detections", detections},
          {"cells", e.cells},
          {"objects", e.objects}};
}

Status fromJson(const json& j, FrameEvent& out) {
  return reading("a frame event", [&]() -> Status {
    out = FrameEvent{};
    out.sequence = j.at("sequence").get<std::uint32_t>();
    out.stamp_s = j.at("stamp").get<double>();
    if (!j.at("robot_pose").is_null()) out.robot_pose = transformAt(j["robot_pose"], "robot_pose");
    out.T_map_sensor = transformAt(j.at("T_map_sensor"), "T_map_sensor");
    for (const json& d : j.at("detections")) {
      out.detections.push_back({d.at("class").get<std::string>(), d.at("score").get<float>(),
                                pointAt(d.at("centroid"), "centroid"), boxAt(d.at("box"), "box")});
    }
    out.cells = j.at("cells").get<std::uint64_t>();
    out.objects = j.at("objects").get<std::uint32_t>();
    return {};
  });
}

json toJson(const MapEvent& e) {
  if (e.omitted) return {{"sequence", e.sequence}, {"omitted", true}};
  json set = json::array();
  for (const MapEvent::Cell& c : e.set) set.push_back({c.x, c.y, c.z, c.class_name, number(c.p)});
  json removed = json::array();
  for (const Eigen::Vector3i& k : e.removed) removed.push_back({k.x(), k.y(), k.z()});
  return {{"sequence", e.sequence}, {"voxel_m", e.voxel_m}, {"set", set}, {"removed", removed}};
}

Status fromJson(const json& j, MapEvent& out) {
  return reading("a map event", [&]() -> Status {
    out = MapEvent{};
    out.sequence = j.at("sequence").get<std::uint32_t>();
    out.omitted = j.value("omitted", false);
    if (out.omitted) return {};
    out.voxel_m = j.at("voxel_m").get<double>();
    for (const json& c : j.at("set")) {
      out.set.push_back({c.at(0).get<std::int32_t>(), c.at(1).get<std::int32_t>(),
                         c.at(2).get<std::int32_t>(), c.at(3).get<std::string>(),
                         c.at(4).get<float>()});
    }
    for (const json& k : j.at("removed")) {
      out.removed.emplace_back(k.at(0).get<int>(), k.at(1).get<int>(), k.at(2).get<int>());
    }
    return {};
  });
}

json toJson(const ObjectsEvent& e) {
  return {{"sequence", e.sequence}, {"objects", arrayOf(e.objects)}};
}

Status fromJson(const json& j, ObjectsEvent& out) {
  return reading("an objects event", [&]() -> Status {
    out.sequence = j.at("sequence").get<std::uint32_t>();
    return readEach(j.at("objects"), out.objects);
  });
}

json toJson(const NoticeEvent& e) {
  json j = json::object();
  if (!e.reason.empty()) j["reason"] = e.reason;
  if (e.cells) j["cells"] = *e.cells;
  if (!e.session.empty()) j["session"] = e.session;
  return j;
}

Status fromJson(const json& j, NoticeEvent& out) {
  return reading("an event", [&]() -> Status {
    out = NoticeEvent{};
    out.reason = j.value("reason", "");
    if (j.contains("cells")) out.cells = j["cells"].get<std::uint64_t>();
    out.session = j.value("session", "");
    return {};
  });
}

}  // namespace semmap::proto
