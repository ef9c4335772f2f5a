// The queries of Service: objects, nearest, goal, what is at a point, the named regions and
// phrases. All but the point query read the session's snapshot and never wait for a frame.

#include "semmap/core/names.h"
#include "semmap/language/answer.h"
#include "semmap/language/region_goal.h"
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

// The goal answer of a goal pose; object is empty for a region's goal.
proto::Goal goalOf(const GoalPose& g, const std::optional<SemanticObject>& object,
                   const Snapshot& snap) {
  proto::Goal out;
  if (object) out.object = objectOf(*object);
  out.position = g.position;
  out.yaw_rad = g.yaw;
  out.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(g.yaw, Eigen::Vector3d::UnitZ()));
  out.path_length_m = g.path_length_m;
  out.clearance_m = g.clearance_m;
  out.checked_against_grid = snap.planner != nullptr;
  return out;
}

// The longest phrase read, in bytes: far beyond any spoken order.
constexpr std::size_t kMaxPhraseBytes = 1024;

// A phrase answered over a session's snapshot, with the session and that snapshot.
struct Asked {
  std::shared_ptr<Session> session;
  std::shared_ptr<const Snapshot> snap;
  PhraseAnswer answer;
};

// Answers `phrase` over the session's objects and regions as they are now, from `from` or the
// robot's pose.
Result<Asked, PhraseFailure> ask(const Result<std::shared_ptr<Session>>& session,
                                 const std::string& phrase,
                                 const std::optional<Eigen::Vector3f>& from) {
  if (!session.ok()) return PhraseFailure(session.error());
  Asked out{*session, (*session)->snapshot(), {}};
  const Snapshot& snap = *out.snap;
  if (phrase.empty()) {
    return PhraseFailure(makeError(ErrorCode::kInvalidArgument, "the q parameter is required"));
  }
  if (phrase.size() > kMaxPhraseBytes) {
    return PhraseFailure(
        makeError(ErrorCode::kInvalidArgument,
                  "a phrase has at most " + std::to_string(kMaxPhraseBytes) + " bytes"));
  }
  const Viewpoint view = from              ? Viewpoint::at(from->cast<double>())
                         : snap.T_map_base ? Viewpoint::fromPose(*snap.T_map_base)
                                           : Viewpoint::none();
  PhraseOptions options;
  for (const auto& [name, colour] : out.session->settings.colours) {
    options.extra_classes.push_back(name);
  }
  auto a = answerPhrase(phrase, snap.objects, *snap.regions, view, options);
  if (!a.ok()) return PhraseFailure(a.error().toError(), phraseProblemOf(a.error()));
  out.answer = std::move(*a);
  return out;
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
  return goalOf(*g, target, *snap);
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

Result<proto::RegionList> Service::putRegions(const std::string& id,
                                              const proto::RegionList& body) {
  auto s = find(id);
  if (!s.ok()) return s.error();
  std::vector<Region> regions;
  for (const proto::Region& r : body.regions) {
    auto name = checkName(r.name, NameKind::kClass, "region name");
    if (!name.ok()) return name.error();
    regions.push_back(regionOf(r));
    regions.back().name = *name;
  }
  if (Status st = validateRegions(regions); !st.ok()) return st.error();
  Session& session = **s;
  Turn turn(session.turns);
  turn.wait();
  if (Status st = session.takesChanges(); !st.ok()) return st.error();
  if (Status st = store_->putRegions(id, regions); !st.ok()) return st.error();
  proto::RegionList out{regionsOf(regions)};
  {
    std::unique_lock lock(session.map_mutex);
    session.regions = std::make_shared<const std::vector<Region>>(std::move(regions));
    session.publish();
  }
  session.events->publish("regions", proto::toJson(out));
  return out;
}

Result<proto::RegionList> Service::regions(const std::string& id) const {
  auto s = find(id);
  if (!s.ok()) return s.error();
  return proto::RegionList{regionsOf(*(*s)->snapshot()->regions)};
}

Result<proto::PhraseAnswer, PhraseFailure> Service::query(
    const std::string& id, const std::string& phrase,
    const std::optional<Eigen::Vector3f>& from) const {
  auto a = ask(find(id), phrase, from);
  if (!a.ok()) return a.error();
  return phraseAnswerOf(a->answer, phrase);
}

Result<proto::PhraseGoal, PhraseFailure> Service::phraseGoal(
    const std::string& id, const std::string& phrase,
    const std::optional<Eigen::Vector3f>& from) const {
  auto asked = ask(find(id), phrase, from);
  if (!asked.ok()) return asked.error();
  const PhraseAnswer* a = &asked->answer;
  const Snapshot* snap = asked->snap.get();
  auto start = startPoint(*snap, from);
  if (!start.ok()) return PhraseFailure(start.error());
  const Eigen::Vector2d start_xy = start->head<2>().cast<double>();
  proto::PhraseGoal out;
  out.query = phraseAnswerOf(*a, phrase);
  if (a->region) {
    std::vector<Aabb> obstacles;
    for (const SemanticObject& o : snap->objects) obstacles.push_back(o.box);
    auto g = goalInRegion(*a->region, snap->planner.get(), start_xy, obstacles,
                          asked->session->settings.nav.robot_radius_m);
    if (!g.ok()) return PhraseFailure(g.error());
    out.goal = goalOf(*g, std::nullopt, *snap);
    out.region = regionOf(*a->region);
    return out;
  }
  if (a->objects.empty()) {
    // "how many" of none answers a count of zero; a goal needs an object.
    return PhraseFailure(
        notFound(a->note.empty() ? "the phrase denotes no object to go to" : a->note));
  }
  const SemanticObject& target = a->objects.front().object;
  auto g = goalNear(target, start_xy, snap->planner.get(), asked->session->settings.nav);
  if (!g.ok()) return PhraseFailure(g.error());
  out.goal = goalOf(*g, target, *snap);
  return out;
}

}  // namespace semmap::server
