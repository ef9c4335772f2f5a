#include "semmap/language/region_goal.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

namespace semmap {

namespace {

constexpr double kLatticeM = 0.05;  // without a grid: where to look when the centroid is outside

bool insidePolygon(const Region& region, const Eigen::Vector2d& p) {
  Region flat = region;  // the polygon only: a goal lies on the floor whatever the heights
  flat.floor_z_m.reset();
  flat.ceiling_z_m.reset();
  return regionContains(flat, Eigen::Vector3d(p.x(), p.y(), 0.0));
}

GoalPose poseAt(const Eigen::Vector2d& p, const Eigen::Vector2d& start, double path_m) {
  GoalPose g;
  g.position = Eigen::Vector3d(p.x(), p.y(), 0.0);
  const Eigen::Vector2d dir = p - start;
  g.yaw = dir.norm() > 1e-9 ? std::atan2(dir.y(), dir.x()) : 0.0;
  g.path_length_m = path_m;
  return g;
}

// Whether p lies at least clearance_m from the x-y footprint of every obstacle.
bool freeOf(const std::vector<Aabb>& obstacles, double clearance_m, const Eigen::Vector2d& p) {
  for (const Aabb& b : obstacles) {
    const double dx = std::max(
        {static_cast<double>(b.min.x()) - p.x(), 0.0, p.x() - static_cast<double>(b.max.x())});
    const double dy = std::max(
        {static_cast<double>(b.min.y()) - p.y(), 0.0, p.y() - static_cast<double>(b.max.y())});
    if (std::hypot(dx, dy) < clearance_m || (dx == 0.0 && dy == 0.0)) return false;
  }
  return true;
}

}  // namespace

Result<GoalPose> goalInRegion(const Region& region, const GridPlanner* planner,
                              const Eigen::Vector2d& start_map, const std::vector<Aabb>& obstacles,
                              double clearance_m) {
  if (Status s = validateRegion(region); !s.ok()) return s.error();
  const Eigen::Vector2d centroid = regionCentroid(region);
  if (planner == nullptr) {
    if (insidePolygon(region, centroid) && freeOf(obstacles, clearance_m, centroid)) {
      return poseAt(centroid, start_map, (centroid - start_map).norm());
    }
    Eigen::Vector2d lo = region.polygon.front(), hi = lo;
    for (const auto& v : region.polygon) {
      lo = lo.cwiseMin(v);
      hi = hi.cwiseMax(v);
    }
    std::optional<Eigen::Vector2d> best;
    const long nx = static_cast<long>(std::ceil((hi.x() - lo.x()) / kLatticeM));
    const long ny = static_cast<long>(std::ceil((hi.y() - lo.y()) / kLatticeM));
    for (long i = 0; i <= nx; ++i) {
      for (long j = 0; j <= ny; ++j) {
        const Eigen::Vector2d p = lo + Eigen::Vector2d(i * kLatticeM, j * kLatticeM);
        if (!insidePolygon(region, p) || !freeOf(obstacles, clearance_m, p)) continue;
        if (!best || (p - centroid).squaredNorm() < (*best - centroid).squaredNorm()) best = p;
      }
    }
    if (!best) {
      return makeError(ErrorCode::kNotFound, "no point of region \"" + region.name +
                                                 "\" on a 5 cm lattice is free of the objects");
    }
    return poseAt(*best, start_map, (*best - start_map).norm());
  }
  auto distances = planner->distancesFrom(start_map);
  if (!distances.ok()) return distances.error();
  const OccupancyGrid& g = planner->grid();
  std::optional<Eigen::Vector2i> best;
  double best_centre = std::numeric_limits<double>::infinity();
  double best_path = std::numeric_limits<double>::infinity();
  bool any_inside = false;
  for (int cy = 0; cy < g.height; ++cy) {
    for (int cx = 0; cx < g.width; ++cx) {
      const Eigen::Vector2d p = g.cellCentre(cx, cy);
      if (!insidePolygon(region, p)) continue;
      any_inside = true;
      const double path = (*distances)[static_cast<std::size_t>(cy) * g.width + cx];
      if (!planner->traversable(cx, cy) || !std::isfinite(path)) continue;
      const double centre = (p - centroid).norm();
      if (centre < best_centre || (centre == best_centre && path < best_path)) {
        best = Eigen::Vector2i(cx, cy);
        best_centre = centre;
        best_path = path;
      }
    }
  }
  if (!best) {
    return makeError(
        ErrorCode::kNotFound,
        any_inside ? "no free cell of region \"" + region.name + "\" is reachable from the start"
                   : "region \"" + region.name + "\" lies outside the grid");
  }
  return poseAt(g.cellCentre(best->x(), best->y()), start_map, best_path);
}

}  // namespace semmap
