#include "semmap/mapping/navigation.h"

#include <cmath>

#include <gtest/gtest.h>

using namespace semmap;

namespace {

// A 6 m x 4 m room of 5 cm cells with its corner at (0, 0) and walls on its border; a wall at
// x = 3 m splits it, with a door at its top end (y in [3.2, 3.8]).
OccupancyGrid splitRoom() {
  OccupancyGrid g;
  g.width = 120;
  g.height = 80;
  g.resolution_m = 0.05;
  g.cells.assign(static_cast<std::size_t>(g.width) * g.height, CellState::kFree);
  auto occupy = [&](int cx, int cy) {
    g.cells[static_cast<std::size_t>(cy) * g.width + cx] = CellState::kOccupied;
  };
  for (int cx = 0; cx < g.width; ++cx) {
    occupy(cx, 0);
    occupy(cx, g.height - 1);
  }
  for (int cy = 0; cy < g.height; ++cy) {
    occupy(0, cy);
    occupy(g.width - 1, cy);
    if (cy < 64 || cy > 76) occupy(60, cy);  // the door: y in [3.2, 3.8]
  }
  return g;
}

SemanticObject object(std::uint32_t id, const std::string& cls, Eigen::Vector3f centre) {
  SemanticObject o;
  o.id = id;
  o.class_name = cls;
  o.centroid = centre;
  o.box.extend(centre - Eigen::Vector3f(0.2f, 0.2f, centre.z()));
  o.box.extend(centre + Eigen::Vector3f(0.2f, 0.2f, 0.3f));
  o.confidence = 0.8f;
  return o;
}

}  // namespace

TEST(Navigation, PathLengthRanksObjectsBehindAWallAfterOnesInTheRoom) {
  const std::vector<SemanticObject> objects = {
      object(1, "oven", {3.6f, 1.0f, 0.3f}),  // 1.1 m away, behind the wall
      object(2, "oven", {1.0f, 3.0f, 0.3f}),  // 2.1 m away, in the robot's half
  };
  NavOptions nav;
  nav.robot_radius_m = 0.15;
  nav.standoff_m = 0.5;
  const GridPlanner planner(splitRoom(), nav);
  NearestQuery q;
  q.class_name = "oven";
  q.from = Eigen::Vector3f(2.5f, 1.0f, 0.0f);

  auto straight = nearest(objects, q);
  ASSERT_TRUE(straight.ok());
  ASSERT_TRUE(straight->has_value());
  EXPECT_EQ((*straight)->object.id, 1u);
  EXPECT_NEAR((*straight)->distance_m, std::hypot(1.1, 0.3), 1e-5);
  EXPECT_FALSE((*straight)->path_length_m.has_value());

  q.planner = &planner;
  auto by_path = nearest(objects, q);
  ASSERT_TRUE(by_path.ok()) << by_path.error().message;
  ASSERT_TRUE(by_path->has_value());
  EXPECT_EQ((*by_path)->object.id, 2u);
  ASSERT_TRUE((*by_path)->path_length_m.has_value());
  // At least the straight line to the standoff ring, at most a generous detour.
  EXPECT_GT(*(*by_path)->path_length_m, (*by_path)->distance_m - 0.5 - 0.3);
  EXPECT_LT(*(*by_path)->path_length_m, 3.0);
}

TEST(Navigation, UnreachableObjectsAreLeftOutAndBadStartsFail) {
  OccupancyGrid g = splitRoom();
  for (int cy = 64; cy <= 76; ++cy)
    g.cells[static_cast<std::size_t>(cy) * g.width + 60] = CellState::kOccupied;  // close the door
  NavOptions nav;
  nav.robot_radius_m = 0.15;
  const GridPlanner planner(g, nav);
  NearestQuery q;
  q.class_name = "oven";
  q.from = Eigen::Vector3f(2.5f, 1.0f, 0.0f);
  q.planner = &planner;
  auto none = nearest({object(1, "oven", {4.5f, 2.0f, 0.3f})}, q);
  ASSERT_TRUE(none.ok());
  EXPECT_FALSE(none->has_value());
  q.from = Eigen::Vector3f(3.0f, 1.0f, 0.0f);  // inside the wall
  EXPECT_FALSE(nearest({object(1, "oven", {1.0f, 2.0f, 0.3f})}, q).ok());
}

TEST(Navigation, GoalFacesTheObjectFromAFreeReachableCell) {
  NavOptions nav;
  nav.robot_radius_m = 0.15;
  nav.standoff_m = 0.5;
  const GridPlanner planner(splitRoom(), nav);
  const SemanticObject oven = object(1, "oven", {4.5f, 2.0f, 0.3f});
  auto goal = goalNear(oven, Eigen::Vector2d(1.0, 1.0), &planner, nav);
  ASSERT_TRUE(goal.ok()) << goal.error().message;
  const Eigen::Vector2d p = goal->position.head<2>();
  EXPECT_NEAR(footprintDistance(oven.box, p), 0.5, 0.05 + 1e-6);
  const auto cell = planner.grid().cellOf(p);
  ASSERT_TRUE(cell.has_value());
  EXPECT_TRUE(planner.traversable(cell->x(), cell->y()));
  EXPECT_GT(p.x(), 3.0);  // on the object's side of the wall, reached through the door
  const Eigen::Vector2d to_object = oven.centroid.head<2>().cast<double>() - p;
  EXPECT_NEAR(goal->yaw, std::atan2(to_object.y(), to_object.x()), 1e-6);
  EXPECT_GT(goal->path_length_m, (p - Eigen::Vector2d(1.0, 1.0)).norm());

  NavOptions bad = nav;
  bad.standoff_m = -1.0;
  EXPECT_FALSE(goalNear(oven, Eigen::Vector2d(1.0, 1.0), &planner, bad).ok());
}

TEST(Navigation, APathSearchBeyondItsBudgetIsUnavailable) {
  // The oven behind the wall is reached through the door, a detour of some 200 cells: a budget
  // of 50 expanded cells cannot answer, the planner's default can.
  const std::vector<SemanticObject> objects = {object(1, "oven", {4.5f, 1.0f, 0.3f})};
  NavOptions nav;
  nav.robot_radius_m = 0.15;
  nav.standoff_m = 0.5;
  const GridPlanner planner(splitRoom(), nav);
  NearestQuery q;
  q.class_name = "oven";
  q.from = Eigen::Vector3f(1.0f, 1.0f, 0.0f);
  q.planner = &planner;
  auto answer = nearest(objects, q);
  ASSERT_TRUE(answer.ok()) << answer.error().message;
  ASSERT_TRUE(answer->has_value());
  q.max_expansions = 50;
  auto capped = nearest(objects, q);
  ASSERT_FALSE(capped.ok());
  EXPECT_EQ(capped.error().code, ErrorCode::kUnavailable);

  NavOptions small = nav;
  small.max_expansions = 50;
  const GridPlanner small_planner(splitRoom(), small);
  EXPECT_EQ(goalNear(objects[0], Eigen::Vector2d(1.0, 1.0), &small_planner, small).error().code,
            ErrorCode::kUnavailable);
  // Without a grid the query needs no search and no budget.
  q.planner = nullptr;
  EXPECT_TRUE(nearest(objects, q).ok());
}
