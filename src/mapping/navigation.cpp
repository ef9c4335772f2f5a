#include "semmap/mapping/navigation.h"

#include <cmath>

namespace semmap {

Result<std::optional<NearestAnswer>> nearest(const std::vector<SemanticObject>& objects,
                                             const NearestQuery& query) {
  const std::string wanted = normalizeClassName(query.class_name);
  std::vector<float> distances;
  if (query.planner != nullptr) {
    auto d = query.planner->distancesFrom(query.from.head<2>().cast<double>());
    if (!d.ok()) return d.error();
    distances = std::move(*d);
  }
  std::optional<NearestAnswer> best;
  for (const SemanticObject& o : objects) {
    if (o.class_name != wanted || o.confidence < query.min_confidence) continue;
    NearestAnswer a{o, (o.centroid - query.from).cast<double>().norm(), std::nullopt};
    if (query.planner != nullptr) {
      a.path_length_m = pathLengthToObject(*query.planner, distances, o.box);
      if (!a.path_length_m) continue;  // unreachable
    }
    const double key = a.path_length_m.value_or(a.distance_m);
    if (!best || key < best->path_length_m.value_or(best->distance_m)) best = std::move(a);
  }
  return best;
}

Result<GoalPose> goalNear(const SemanticObject& object, const Eigen::Vector2d& start,
                          const GridPlanner* planner, const NavOptions& options) {
  if (Status s = validate(options); !s.ok()) return s.error();
  return goalNearObject(planner, object.box, object.centroid.cast<double>(), start, options);
}

}  // namespace semmap
