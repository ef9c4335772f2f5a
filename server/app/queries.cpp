// The queries of Service: objects, nearest, goal and what is at a point. All but the point query
// read the session's snapshot and never wait for a frame.

#include "semmap/mapping/navigation.h"
#include "service.h"
#include "session.h"
#include "wire.h"

namespace semmap::server {

namespace {

Error notFound(const std::string& what) { return makeError(ErrorCode::kNotFound, what); }

Result<Eigen::Vector3f> startPoint(const Snapshot& snap,
                                   const std::optional<Eigen::Vector3f>& from) {
  if (from) return *from;
  if (!snap.T_map_base) {
    return makeError(ErrorCode::kInvalidArgument,
                     "the session has no robot pose yet; give from=x,y,z");
  }
  return Eigen::Vector3f(snap.T_map_base->translation().cast<float>());
}

// The nearest object of the class from `start`, by path on the grid when there is one.
Result<NearestAnswer> nearestFrom(const Snapshot& snap, const std::string& class_name,
                                  const Eigen::Vector3f& start, float min_confidence,
                                  const std::string& id) {
  NearestQuery q;
  q.class_name = class_name;
  q.from = start;
  q.min_confidence = min_confidence;
  q.planner = snap.planner.get();
  auto answer = semmap::nearest(snap.objects, q);
  if (!answer.ok()) return answer.error();
  if (!*answer) {
    return notFound("no " + std::string(q.planner ? "reachable " : "") + "object of class \"" +
                    normalizeClassName(class_name) + "\" in session " + id);
  }
  return **answer;
}

}  // namespace

Result<proto::ObjectList> Service::objects(const std::string& id,
                                           const ObjectFilter& filter) const {
  auto s = find(id);
  if (!s.ok()) return s.error();
  const auto snap = (*s)->snapshot();
  return proto::ObjectList{snap->frames, objectsOf(filterObjects(snap->objects, filter))};
}

Result<proto::Object> Service::object(const std::string& id, std::uint32_t object) const {
  auto s = find(id);
  if (!s.ok()) return s.error();
  const auto snap = (*s)->snapshot();
  for (const SemanticObject& o : snap->objects) {
    if (o.id == object) return objectOf(o);
  }
  return notFound("session " + id + " has no object " + std::to_string(object));
}

Result<proto::Nearest> Service::nearest(const std::string& id, const std::string& class_name,
                                        const std::optional<Eigen::Vector3f>& from,
                                        float min_confidence) const {
  auto s = find(id);
  if (!s.ok()) return s.error();
  const auto snap = (*s)->snapshot();
  auto start = startPoint(*snap, from);
  if (!start.ok()) return start.error();
  auto answer = nearestFrom(*snap, class_name, *start, min_confidence, id);
  if (!answer.ok()) return answer.error();
  return proto::Nearest{*start, objectOf(answer->object), answer->distance_m,
                        snap->planner ? "path" : "euclidean", answer->path_length_m};
}

Result<proto::Goal> Service::goal(const std::string& id, const std::string& class_name,
                                  std::uint32_t object,
                                  const std::optional<Eigen::Vector3f>& from) const {
  auto s = find(id);
  if (!s.ok()) return s.error();
  const auto snap = (*s)->snapshot();
  auto start = startPoint(*snap, from);
  if (!start.ok()) return start.error();
  std::optional<SemanticObject> target;
  if (object != 0) {
    for (const SemanticObject& o : snap->objects) {
      if (o.id == object) target = o;
    }
    if (!target) return notFound("session " + id + " has no object " + std::to_string(object));
  } else {
    auto answer = nearestFrom(*snap, class_name, *start, 0.0f, id);
    if (!answer.ok()) return answer.error();
    target = answer->object;
  }
  auto g =
      goalNear(*target, start->head<2>().cast<double>(), snap->planner.get(), (*s)->settings.nav);
  if (!g.ok()) return g.error();
  proto::Goal out;
  out.object = objectOf(*target);
  out.position = g->position;
  out.yaw_rad = g->yaw;
  out.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(g->yaw, Eigen::Vector3d::UnitZ()));
  out.path_length_m = g->path_length_m;
  out.clearance_m = g->clearance_m;
  out.checked_against_grid = snap->planner != nullptr;
  return out;
}

Result<proto::PointAnswer> Service::at(const std::string& id, const Eigen::Vector3f& p) const {
  auto s = find(id);
  if (!s.ok()) return s.error();
  std::shared_lock lock((*s)->map_mutex);
  const PointQuery q = queryPoint((*s)->mapping->map(), p);
  proto::PointAnswer out;
  out.point = p;
  out.key = Eigen::Vector3i(q.key.x, q.key.y, q.key.z);
  out.occupied = q.occupied;
  for (const auto& [name, prob] : q.classes) out.classes.emplace_back(name, prob);
  if (q.object != 0) {
    if (const SemanticObject* o = (*s)->mapping->objects().find(q.object))
      out.object = objectOf(*o);
  }
  return out;
}

}  // namespace semmap::server
