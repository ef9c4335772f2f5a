#pragma once
// Path lengths and goal poses on an occupancy grid, for semantic navigation: how far an object
// is along free space, and a pose next to it from which the robot faces it.

#include <cstddef>
#include <functional>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "semmap/core/result.h"
#include "semmap/core/types.h"
#include "semmap/nav/occupancy_grid.h"

namespace semmap {

/// Default number of cells one path query may expand before it answers kUnavailable: a 512 x
/// 512 region searched in full, about a quarter of a second of one core at worst (measured by
/// bench/navigation_bench.cpp, BM_UnreachableSearch).
inline constexpr std::size_t kDefaultMaxExpansions = std::size_t{1} << 18;

struct NavOptions {
  /// Cells closer than this to an occupied cell (or an unknown one, unless unknown_is_free)
  /// are blocked.
  double robot_radius_m = 0.2;
  bool unknown_is_free = false;  ///< whether the robot may drive through unknown cells
  double standoff_m = 0.6;       ///< goal distance from the object's footprint
  /// Cells a path query (nearest by path, goal) may expand; beyond, it fails with kUnavailable.
  std::size_t max_expansions = kDefaultMaxExpansions;
};

/// Status of the options: radius in [0, 10] m, standoff in (0, 20] m, max_expansions >= 1.
Status validate(const NavOptions& options);

/// Path lengths over a grid's traversable cells (8-connected, diagonal steps of sqrt(2) cells),
/// after the obstacles are inflated by the robot's radius.
class GridPlanner {
 public:
  GridPlanner(OccupancyGrid grid, NavOptions options);

  const OccupancyGrid& grid() const { return grid_; }
  const NavOptions& options() const { return options_; }

  /// Whether the robot's centre may be in cell (cx, cy).
  bool traversable(int cx, int cy) const;

  /// Path length (m) from `start` to the centre of every cell; infinity where unreachable.
  /// Fails when start lies outside the grid or in a blocked cell.
  Result<std::vector<float>> distancesFrom(const Eigen::Vector2d& start_map) const;

 private:
  OccupancyGrid grid_;
  NavOptions options_;
  std::vector<std::uint8_t> blocked_;
};

/// A navigation goal in the map frame: position on the floor and yaw facing the object.
struct GoalPose {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  ///< z = 0
  double yaw = 0.0;
  double path_length_m = 0.0;  ///< from the start along the grid (Euclidean without a grid)
  double clearance_m = 0.0;    ///< distance from the goal to the object's footprint
};

/// Distance (m) from a point to the footprint (x-y projection) of a box; 0 inside it.
double footprintDistance(const Aabb& box, const Eigen::Vector2d& p);

/// Path length from `start` to the nearest traversable cell within standoff + one cell of the
/// object's footprint and in line of sight of it (no occupied cell between, so not behind a
/// wall), or nothing when no such cell is reachable. `distances` comes from
/// planner.distancesFrom(start).
std::optional<double> pathLengthToObject(const GridPlanner& planner,
                                         const std::vector<float>& distances, const Aabb& box);

/// Cells where a path search may end: those of the range [lo, hi] (cell indices, inclusive)
/// that `accepts(cx, cy)` admits. The range bounds them, for the search's straight-line
/// estimate; it is empty when lo > hi on an axis.
struct PathTarget {
  Eigen::Vector2i lo = Eigen::Vector2i::Zero();
  Eigen::Vector2i hi = Eigen::Vector2i::Constant(-1);
  std::function<bool(int, int)> accepts;
  bool empty() const { return lo.x() > hi.x() || lo.y() > hi.y() || !accepts; }
};

/// The traversable cells whose centre lies within the planner's standoff + one cell of the
/// box's footprint and in line of sight of it: where pathLengthToObject's paths may end. Holds
/// the planner by reference and the box by value.
PathTarget approachTarget(const GridPlanner& planner, const Aabb& box);

/// The traversable cells whose centre lies standoff_m +- one cell from the box's footprint and
/// in line of sight of it: where goalNearObject may put a goal.
PathTarget goalRingTarget(const GridPlanner& planner, const Aabb& box, double standoff_m);

/// A goal at `options.standoff_m` from the object's footprint, facing `target` (the object's
/// centroid); which cells are blocked comes from the planner's own options. With a planner: the
/// reachable traversable cell on that ring, in line of sight of the footprint, with the shortest
/// path from start (a search of at most options.max_expansions cells, kUnavailable beyond);
/// kNotFound when there is none. Without: the point on the ring towards the start.
Result<GoalPose> goalNearObject(const GridPlanner* planner, const Aabb& box,
                                const Eigen::Vector3d& target, const Eigen::Vector2d& start,
                                const NavOptions& options);

/// goalNearObject's answer on a grid from a full distance field (distances =
/// planner.distancesFrom(start)): every cell of the grid is looked at. The reference that the
/// search above is tested and measured against.
Result<GoalPose> goalFromDistances(const GridPlanner& planner, const std::vector<float>& distances,
                                   const Aabb& box, const Eigen::Vector3d& target,
                                   const Eigen::Vector2d& start, const NavOptions& options);

}  // namespace semmap
