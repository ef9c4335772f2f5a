#pragma once
// Grids, options and boxes shared by the nav module's tests.

#include <cstddef>

#include "semmap/core/types.h"
#include "semmap/nav/occupancy_grid.h"
#include "semmap/nav/planner.h"

namespace semmap::test {

/// A width x height grid of free cells at `res` m, its corner at the map origin.
inline OccupancyGrid openGrid(int width, int height, double res) {
  OccupancyGrid g;
  g.width = width;
  g.height = height;
  g.resolution_m = res;
  g.cells.assign(static_cast<std::size_t>(width) * static_cast<std::size_t>(height),
                 CellState::kFree);
  return g;
}

/// Sets cell (cx, cy) of the grid.
inline void set(OccupancyGrid& g, int cx, int cy, CellState s) {
  g.cells[static_cast<std::size_t>(cy) * static_cast<std::size_t>(g.width) +
          static_cast<std::size_t>(cx)] = s;
}

/// Navigation options with the given radius (m), standoff (m) and unknown-space rule.
inline NavOptions options(double radius, double standoff = 0.6, bool unknown_is_free = false) {
  NavOptions o;
  o.robot_radius_m = radius;
  o.standoff_m = standoff;
  o.unknown_is_free = unknown_is_free;
  return o;
}

/// A box whose footprint is [x0, x1] x [y0, y1] (m), 0.5 m high.
inline Aabb box(double x0, double y0, double x1, double y1) {
  Aabb b;
  b.extend(Eigen::Vector3f(static_cast<float>(x0), static_cast<float>(y0), 0.0f));
  b.extend(Eigen::Vector3f(static_cast<float>(x1), static_cast<float>(y1), 0.5f));
  return b;
}

/// The box's centre (m).
inline Eigen::Vector3d centroid(const Aabb& b) { return ((b.min + b.max) / 2.0f).cast<double>(); }

}  // namespace semmap::test
