#include "semmap/mapping/navigation.h"

#include "semmap/nav/path_search.h"

#include <cmath>

namespace semmap {

Result<std::optional<NearestAnswer>> nearest(const std::vector<SemanticObject>& objects,
                                             const NearestQuery& query) {
  const std::string wanted = normalizeClassName(query.class_name);
  std::vector<const SemanticObject*> candidates;
  for (const SemanticObject& o : objects) {
    if (o.class_name == wanted && o.confidence >= query.min_confidence) candidates.push_back(&o);
  }
  auto answer = [&query](const SemanticObject& o) {
    return NearestAnswer{o, (o.centroid - query.from).cast<double>().norm(), std::nullopt};
  };
  std::optional<NearestAnswer> best;
  if (query.planner == nullptr) {
    for (const SemanticObject* o : candidates) {
      NearestAnswer a = answer(*o);
      if (!best || a.distance_m < best->distance_m) best = std::move(a);
    }
    return best;
  }
  // One search for all candidates: it stops at the first object's cells it reaches.
  std::vector<Aabb> boxes;
  boxes.reserve(candidates.size());
  for (const SemanticObject* o : candidates) boxes.push_back(o->box);
  auto path =
      nearestObjectByPath(*query.planner, query.from.head<2>().cast<double>(), boxes,
                          query.max_expansions.value_or(query.planner->options().max_expansions));
  if (!path.ok()) return path.error();
  if (*path) {
    best = answer(*candidates[(*path)->index]);
    best->path_length_m = (*path)->path_length_m;
  }
  return best;
}

Result<GoalPose> goalNear(const SemanticObject& object, const Eigen::Vector2d& start,
                          const GridPlanner* planner, const NavOptions& options) {
  if (Status s = validate(options); !s.ok()) return s.error();
  return goalNearObject(planner, object.box, object.centroid.cast<double>(), start, options);
}

}  // namespace semmap
