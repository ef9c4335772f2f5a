#include "semmap/language/region_goal.h"

#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

using namespace semmap;

namespace {

// A 4 m x 4 m room of 5 cm cells with its corner at (0, 0), walls on its border, a pillar
// covering [1.8, 2.2]^2 and, when `closed`, a wall at x = 3 m from floor to ceiling.
OccupancyGrid room(bool closed) {
  OccupancyGrid g;
  g.width = 80;
  g.height = 80;
  g.resolution_m = 0.05;
  g.cells.assign(static_cast<std::size_t>(g.width) * g.height, CellState::kFree);
  auto occupy = [&](int cx, int cy) {
    g.cells[static_cast<std::size_t>(cy) * g.width + cx] = CellState::kOccupied;
  };
  for (int i = 0; i < 80; ++i) {
    occupy(i, 0);
    occupy(i, 79);
    occupy(0, i);
    occupy(79, i);
    if (closed) occupy(60, i);
  }
  for (int cx = 36; cx < 44; ++cx) {
    for (int cy = 36; cy < 44; ++cy) occupy(cx, cy);
  }
  return g;
}

Region square(const std::string& name, double x0, double y0, double x1, double y1) {
  return Region{name, {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}}, {}, {}};
}

}  // namespace

TEST(RegionGoal, WithoutAGridTheCentroidOrTheNearestPointInside) {
  auto g = goalInRegion(square("kitchen", 1, 1, 3, 2), nullptr, {0, 0});
  ASSERT_TRUE(g.ok()) << g.error().message;
  EXPECT_NEAR(g->position.x(), 2.0, 1e-9);
  EXPECT_NEAR(g->position.y(), 1.5, 1e-9);
  EXPECT_NEAR(g->path_length_m, std::hypot(2.0, 1.5), 1e-9);
  EXPECT_NEAR(g->yaw, std::atan2(1.5, 2.0), 1e-9);  // facing the way it came
  // A U whose centroid (1.5, 1.357) lies in its notch: the nearest lattice point inside is on
  // the notch's floor, (1.5, 1.0).
  const Region u{"hall", {{0, 0}, {3, 0}, {3, 3}, {2, 3}, {2, 1}, {1, 1}, {1, 3}, {0, 3}}, {}, {}};
  auto in_u = goalInRegion(u, nullptr, {0, 0});
  ASSERT_TRUE(in_u.ok()) << in_u.error().message;
  EXPECT_NEAR(in_u->position.x(), 1.5, 1e-9);
  EXPECT_NEAR(in_u->position.y(), 1.0, 1e-9);
  EXPECT_FALSE(goalInRegion(Region{"x", {{0, 0}, {1, 0}}, {}, {}}, nullptr, {0, 0}).ok());
}

// Without a grid the goal keeps the robot's radius from the objects' footprints: an object on
// the centroid moves it to the nearest free lattice point, and a region the objects fill has
// none.
TEST(RegionGoal, WithoutAGridTheGoalKeepsClearOfTheObjects) {
  const Region kitchen = square("kitchen", 1, 1, 3, 2);
  const Aabb table{Eigen::Vector3f(1.8f, 1.3f, 0.0f), Eigen::Vector3f(2.2f, 1.7f, 0.8f)};
  auto g = goalInRegion(kitchen, nullptr, {0, 0}, {table}, 0.2);
  ASSERT_TRUE(g.ok()) << g.error().message;
  // Free: at least 0.2 m from the table's footprint, inside the kitchen, and as near the
  // centroid as a 5 cm lattice allows (the free points nearest to it are 0.4 m away, on either
  // side of the table; float rounding of the box may push it one lattice step further).
  const double dx = std::max({1.8 - g->position.x(), 0.0, g->position.x() - 2.2});
  const double dy = std::max({1.3 - g->position.y(), 0.0, g->position.y() - 1.7});
  EXPECT_GE(std::hypot(dx, dy), 0.2 - 1e-6) << g->position.transpose();
  EXPECT_TRUE(regionContains(kitchen, g->position)) << g->position.transpose();
  const double from_centre = std::hypot(g->position.x() - 2.0, g->position.y() - 1.5);
  EXPECT_GE(from_centre, 0.4 - 1e-6);
  EXPECT_LE(from_centre, 0.45 + 1e-6);
  // Without clearance the centroid is refused only where the box covers it.
  auto touching = goalInRegion(kitchen, nullptr, {0, 0}, {table}, 0.0);
  ASSERT_TRUE(touching.ok());
  EXPECT_GT(std::abs(touching->position.x() - 2.0) + std::abs(touching->position.y() - 1.5), 0.1);
  // A box over the whole region leaves no free point.
  const Aabb cover{Eigen::Vector3f(0.5f, 0.5f, 0.0f), Eigen::Vector3f(3.5f, 2.5f, 1.0f)};
  auto none = goalInRegion(kitchen, nullptr, {0, 0}, {cover}, 0.2);
  ASSERT_FALSE(none.ok());
  EXPECT_EQ(none.error().code, ErrorCode::kNotFound);
}

TEST(RegionGoal, OnAGridTheFreeReachableCellNearestTheCentroid) {
  NavOptions nav;
  nav.robot_radius_m = 0.2;
  const GridPlanner planner(room(false), nav);
  // The region's centroid (2, 2) is the pillar's middle: the goal is the nearest traversable
  // cell, beyond the pillar's half width (0.2 m) and about the robot's radius (0.2 m).
  auto g = goalInRegion(square("kitchen", 1, 1, 3, 3), &planner, {0.5, 0.5});
  ASSERT_TRUE(g.ok()) << g.error().message;
  const Eigen::Vector2d p = g->position.head<2>();
  const auto cell = planner.grid().cellOf(p);
  ASSERT_TRUE(cell);
  EXPECT_TRUE(planner.traversable(cell->x(), cell->y()));
  const double from_centre = (p - Eigen::Vector2d(2, 2)).norm();
  EXPECT_GE(from_centre, 0.3);
  EXPECT_LE(from_centre, 0.5);
  EXPECT_TRUE(std::isfinite(g->path_length_m));
  EXPECT_GE(g->path_length_m, (p - Eigen::Vector2d(0.5, 0.5)).norm() - 1e-6);

  // Behind a closed wall: inside the grid but unreachable.
  const GridPlanner closed(room(true), nav);
  auto behind = goalInRegion(square("store", 3.2, 1, 3.8, 3), &closed, {0.5, 0.5});
  ASSERT_FALSE(behind.ok());
  EXPECT_EQ(behind.error().code, ErrorCode::kNotFound);
  EXPECT_NE(behind.error().message.find("reachable"), std::string::npos);
  auto outside = goalInRegion(square("garden", 10, 10, 12, 12), &planner, {0.5, 0.5});
  ASSERT_FALSE(outside.ok());
  EXPECT_NE(outside.error().message.find("outside the grid"), std::string::npos);
}
