#pragma once
// A goal pose inside a named region ("go to the kitchen"), on the session's occupancy grid
// when it has one.

#include <vector>

#include <Eigen/Core>

#include "semmap/core/types.h"

#include "semmap/core/result.h"
#include "semmap/language/region.h"
#include "semmap/nav/planner.h"

namespace semmap {

/// A pose inside `region` (map frame, z = 0), facing away from `start_map` (the direction of
/// arrival). With a planner: of the traversable cells reachable from the start whose centres lie
/// inside the region's polygon, the one nearest to the region's area centroid (the shorter path
/// on a tie), with its path length; kNotFound when the region holds none, and the planner's
/// error when the start is outside its grid or blocked. Without: the region's centroid when it
/// lies inside the polygon, else the point of a 5 cm lattice inside it nearest to the centroid;
/// the path length is then the straight line, and a point is free when it lies at least
/// `clearance_m` (the robot's radius) from the x-y footprint of every box of `obstacles` (the
/// map's objects): the centroid when it is free and inside the polygon, else the free point of
/// a 5 cm lattice inside it nearest to the centroid, and kNotFound when none is free. The grid,
/// when there is one, already holds the obstacles. clearance_m of the answer is 0 (there is no
/// goal object).
Result<GoalPose> goalInRegion(const Region& region, const GridPlanner* planner,
                              const Eigen::Vector2d& start_map,
                              const std::vector<Aabb>& obstacles = {}, double clearance_m = 0.0);

}  // namespace semmap
