#pragma once
// Goal-directed path searches on a GridPlanner's grid: the shortest path from a start to the
// nearest of several sets of cells, at the cost of the answer rather than of the grid.

#include <cstddef>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "semmap/core/result.h"
#include "semmap/core/types.h"
#include "semmap/nav/planner.h"

namespace semmap {

/// A target cell that a path search reached: which target, the cell, the path length (m).
struct PathHit {
  std::size_t target = 0;
  Eigen::Vector2i cell = Eigen::Vector2i::Zero();
  double path_length_m = 0.0;
};

/// Shortest paths from `start_map` to the nearest cell of any of the `targets`, with the same
/// steps and costs as distancesFrom. An A* search, guided by the straight-line (octile)
/// distance to each target's range, that stops once the shortest length is known: its cost and
/// memory are what the answer needs, not the grid's size. A cell counts for the first target
/// (lowest index) whose range holds it and which accepts it. Returns every target cell
/// reached within `tie_m` of the shortest length (shortest first; empty when no target is
/// reachable). Fails with kInvalidArgument when start lies outside the grid or in a blocked
/// cell, and with kUnavailable when it expanded `max_expansions` cells without an answer.
Result<std::vector<PathHit>> shortestPathsToTargets(const GridPlanner& planner,
                                                    const Eigen::Vector2d& start_map,
                                                    const std::vector<PathTarget>& targets,
                                                    double tie_m, std::size_t max_expansions);

/// The object (an index into `boxes`, footprints in the map frame) with the shortest path from
/// `start_map` to its approachTarget, and that length (m); nothing when none is reachable. The
/// same answer as distancesFrom with pathLengthToObject, at the cost of shortestPathsToTargets;
/// among equal lengths the lowest index wins. Fails as shortestPathsToTargets does.
struct ObjectPath {
  std::size_t index = 0;
  double path_length_m = 0.0;
};
Result<std::optional<ObjectPath>> nearestObjectByPath(const GridPlanner& planner,
                                                      const Eigen::Vector2d& start_map,
                                                      const std::vector<Aabb>& boxes,
                                                      std::size_t max_expansions);

}  // namespace semmap
