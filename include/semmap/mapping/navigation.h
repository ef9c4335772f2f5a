#pragma once
// Semantic navigation queries: the nearest object of a class by straight line or by path length
// on the session's occupancy grid, and a goal pose next to an object.

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "semmap/core/result.h"
#include "semmap/mapping/objects.h"
#include "semmap/nav/planner.h"

namespace semmap {

struct NearestQuery {
  std::string class_name;
  Eigen::Vector3f from = Eigen::Vector3f::Zero();  ///< map frame
  float min_confidence = 0.0f;
  /// With a planner, objects are ranked by path length from `from` to the free cells within the
  /// planner's standoff (its NavOptions) of their footprint, and unreachable ones are left out;
  /// goalNear with the same options then finds a goal for the answer.
  const GridPlanner* planner = nullptr;
  /// Cells the path search may expand (kUnavailable beyond); the planner's max_expansions when
  /// unset.
  std::optional<std::size_t> max_expansions;
};

struct NearestAnswer {
  SemanticObject object;
  double distance_m = 0.0;  ///< straight line from `from` to the object's centroid
  std::optional<double> path_length_m;
};

/// The nearest object of the class, or nothing when there is none (or none reachable). Fails
/// when a planner is given and `from` lies outside its grid or in a blocked cell, and with
/// kUnavailable when the path search needs more than max_expansions cells (see
/// nearestObjectByPath in nav/planner.h: its cost is the answer's, not the grid's).
Result<std::optional<NearestAnswer>> nearest(const std::vector<SemanticObject>& objects,
                                             const NearestQuery& query);

/// A pose at options.standoff_m from the object's footprint, facing its centroid; with a
/// planner, on a free cell reachable from `start` (see goalNearObject in nav/planner.h).
Result<GoalPose> goalNear(const SemanticObject& object, const Eigen::Vector2d& start,
                          const GridPlanner* planner, const NavOptions& options);

}  // namespace semmap
