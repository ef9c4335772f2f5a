#include "semmap/proto/query.h"

#include "reading.h"

namespace semmap::proto {

using detail::boxAt;
using detail::objectAt;
using detail::pointAt;
using detail::reading;

Object detail::objectAt(const json& j) {
  Object o;
  o.id = j.at("id").get<std::uint32_t>();
  o.class_name = j.at("class").get<std::string>();
  o.centroid = pointAt(j.at("centroid"), "centroid");
  o.box = boxAt(j.at("box"), "box");
  o.confidence = j.at("confidence").get<float>();
  o.voxels = j.at("voxels").get<std::uint64_t>();
  o.observations = j.at("observations").get<std::uint32_t>();
  o.first_seen_s = j.at("first_seen").get<double>();
  o.last_seen_s = j.at("last_seen").get<double>();
  return o;
}

namespace {

json objectsJson(const std::vector<Object>& objects) {
  json list = json::array();
  for (const Object& o : objects) list.push_back(toJson(o));
  return list;
}

}  // namespace

json toJson(const Object& o) {
  return {{"id", o.id},
          {"class", o.class_name},
          {"centroid", toJson(o.centroid)},
          {"box", toJson(o.box)},
          {"confidence", number(o.confidence)},
          {"voxels", o.voxels},
          {"observations", o.observations},
          {"first_seen", o.first_seen_s},
          {"last_seen", o.last_seen_s}};
}

Status fromJson(const json& j, Object& out) {
  return reading("an object", [&]() -> Status {
    out = objectAt(j);
    return {};
  });
}

json toJson(const ObjectList& l) {
  return {{"frame_id", "map"}, {"sequence", l.sequence}, {"objects", objectsJson(l.objects)}};
}

Status fromJson(const json& j, ObjectList& out) {
  return reading("the object list", [&]() -> Status {
    out.sequence = j.at("sequence").get<std::uint32_t>();
    out.objects.clear();
    for (const json& o : j.at("objects")) out.objects.push_back(objectAt(o));
    return {};
  });
}

json toJson(const Nearest& n) {
  json j = {{"frame_id", "map"},
            {"from", toJson(n.from)},
            {"object", toJson(n.object)},
            {"distance_m", n.distance_m},
            {"metric", n.metric}};
  if (n.path_length_m) j["path_length_m"] = *n.path_length_m;
  return j;
}

Status fromJson(const json& j, Nearest& out) {
  return reading("a nearest answer", [&]() -> Status {
    out.from = pointAt(j.at("from"), "from");
    out.object = objectAt(j.at("object"));
    out.distance_m = j.at("distance_m").get<double>();
    out.metric = j.at("metric").get<std::string>();
    out.path_length_m.reset();
    if (j.contains("path_length_m")) out.path_length_m = j["path_length_m"].get<double>();
    return {};
  });
}

json toJson(const Goal& g) {
  const Eigen::Quaterniond& q = g.orientation;
  return {{"frame_id", "map"},
          {"object", g.object ? toJson(*g.object) : json(nullptr)},
          {"goal",
           {{"position", {g.position.x(), g.position.y(), g.position.z()}},
            {"yaw", g.yaw_rad},
            {"orientation", {q.x(), q.y(), q.z(), q.w()}},
            {"path_length_m", g.path_length_m},
            {"clearance_m", g.clearance_m}}},
          {"checked_against_grid", g.checked_against_grid}};
}

Status fromJson(const json& j, Goal& out) {
  return reading("a goal answer", [&]() -> Status {
    out.object.reset();
    if (!j.at("object").is_null()) out.object = objectAt(j["object"]);
    const json& goal = j.at("goal");
    for (int k = 0; k < 3; ++k) out.position[k] = goal.at("position").at(k).get<double>();
    out.yaw_rad = goal.at("yaw").get<double>();
    const json& q = goal.at("orientation");
    out.orientation = Eigen::Quaterniond(q.at(3).get<double>(), q.at(0).get<double>(),
                                         q.at(1).get<double>(), q.at(2).get<double>());
    out.path_length_m = goal.at("path_length_m").get<double>();
    out.clearance_m = goal.at("clearance_m").get<double>();
    out.checked_against_grid = j.at("checked_against_grid").get<bool>();
    return {};
  });
}

json toJson(const PointAnswer& a) {
  json classes = json::array();
  for (const auto& [name, p] : a.classes) classes.push_back({{"class", name}, {"p", number(p)}});
  return {{"frame_id", "map"},
          {"point", toJson(a.point)},
          {"key", {a.key.x(), a.key.y(), a.key.z()}},
          {"occupied", a.occupied},
          {"classes", classes},
          {"object", a.object ? toJson(*a.object) : json(nullptr)}};
}

Status fromJson(const json& j, PointAnswer& out) {
  return reading("a point answer", [&]() -> Status {
    out.point = pointAt(j.at("point"), "point");
    for (int k = 0; k < 3; ++k) out.key[k] = j.at("key").at(k).get<int>();
    out.occupied = j.at("occupied").get<bool>();
    out.classes.clear();
    for (const json& c : j.at("classes")) {
      out.classes.emplace_back(c.at("class").get<std::string>(), c.at("p").get<float>());
    }
    out.object.reset();
    if (!j.at("object").is_null()) out.object = objectAt(j["object"]);
    return {};
  });
}

json toJson(const GridInfo& g) {
  return {{"width", g.width},
          {"height", g.height},
          {"resolution", g.resolution_m},
          {"origin", {g.origin.x(), g.origin.y(), g.origin.z()}}};
}

Status fromJson(const json& j, GridInfo& out) {
  return reading("the grid", [&]() -> Status {
    out.width = j.at("width").get<int>();
    out.height = j.at("height").get<int>();
    out.resolution_m = j.at("resolution").get<double>();
    for (int k = 0; k < 3; ++k) out.origin[k] = j.at("origin").at(k).get<double>();
    return {};
  });
}

json toJson(const ImportAnswer& a) { return {{"cells", a.cells}, {"objects", a.objects}}; }

Status fromJson(const json& j, ImportAnswer& out) {
  return reading("an import's answer", [&]() -> Status {
    out.cells = j.at("cells").get<std::uint64_t>();
    out.objects = j.at("objects").get<std::uint32_t>();
    return {};
  });
}

json toJson(const ClassList& l) {
  json classes = json::array();
  for (const ClassInfo& c : l.classes) classes.push_back({{"name", c.name}, {"colour", c.colour}});
  return {{"classes", classes}};
}

Status fromJson(const json& j, ClassList& out) {
  return reading("the class list", [&]() -> Status {
    out.classes.clear();
    for (const json& c : j.at("classes")) {
      out.classes.push_back({c.at("name").get<std::string>(), c.at("colour").get<std::string>()});
    }
    return {};
  });
}

json toJson(const MethodList& l) { return {{"methods", l.methods}}; }

Status fromJson(const json& j, MethodList& out) {
  return reading("the method list", [&]() -> Status {
    out.methods = j.at("methods").get<std::vector<std::string>>();
    return {};
  });
}

}  // namespace semmap::proto
