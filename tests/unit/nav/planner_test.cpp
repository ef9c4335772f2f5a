#include "semmap/nav/planner.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "unit/nav/nav_test_util.h"

using namespace semmap;
using test::box;
using test::centroid;
using test::openGrid;
using test::options;
using test::set;

namespace {

constexpr double kPi = 3.14159265358979323846;
const double kSqrt2 = std::sqrt(2.0);

// Occupies every cell of the rectangle [x0, x1] x [y0, y1] (cell indices, inclusive).
void fill(OccupancyGrid& g, int x0, int y0, int x1, int y1, CellState s = CellState::kOccupied) {
  for (int cy = y0; cy <= y1; ++cy) {
    for (int cx = x0; cx <= x1; ++cx) set(g, cx, cy, s);
  }
}

// Occupies the cells whose centre lies in the footprint of `box`.
void occupyFootprint(OccupancyGrid& g, const Aabb& box) {
  for (int cy = 0; cy < g.height; ++cy) {
    for (int cx = 0; cx < g.width; ++cx) {
      if (footprintDistance(box, g.cellCentre(cx, cy)) == 0.0) set(g, cx, cy, CellState::kOccupied);
    }
  }
}

float distanceAt(const GridPlanner& p, const std::vector<float>& d, int cx, int cy) {
  return d[static_cast<std::size_t>(cy) * p.grid().width + cx];
}

std::vector<float> distancesOk(const GridPlanner& p, const Eigen::Vector2d& start) {
  auto r = p.distancesFrom(start);
  EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.error().message);
  return r.ok() ? *r : std::vector<float>();
}

// A 4 m x 3 m map at 5 cm with a walled room spanning x 1..3 m, y 0.5..2.5 m and an object
// (0.4 m square, centred at (2, 1.5)) in it; with a door in the east wall when `door`.
struct RoomScene {
  OccupancyGrid grid = openGrid(80, 60, 0.05);
  Aabb object = box(1.8, 1.3, 2.2, 1.7);
};

RoomScene roomScene(bool door) {
  RoomScene s;
  fill(s.grid, 20, 10, 60, 10);
  fill(s.grid, 20, 50, 60, 50);
  fill(s.grid, 20, 10, 20, 50);
  fill(s.grid, 60, 10, 60, 50);
  if (door) fill(s.grid, 60, 26, 60, 34, CellState::kFree);  // 0.45 m wide
  occupyFootprint(s.grid, s.object);
  return s;
}

}  // namespace

TEST(NavOptions, ValidateChecksRanges) {
  EXPECT_TRUE(validate(NavOptions{}).ok());
  EXPECT_TRUE(validate(options(0.0, 20.0)).ok());
  EXPECT_TRUE(validate(options(10.0, 0.01)).ok());
  for (const NavOptions& o :
       {options(-0.01), options(10.5), options(std::nan("")), options(0.2, 0.0), options(0.2, -1.0),
        options(0.2, 20.5), options(0.2, std::nan("")),
        options(std::numeric_limits<double>::infinity())}) {
    const Status st = validate(o);
    ASSERT_FALSE(st.ok()) << o.robot_radius_m << " " << o.standoff_m;
    EXPECT_EQ(st.error().code, ErrorCode::kInvalidArgument);
    EXPECT_FALSE(st.error().message.empty());
  }
}

TEST(GridPlanner, InflationBlocksCellsNearWalls) {
  OccupancyGrid g = openGrid(21, 11, 0.1);
  fill(g, 10, 0, 10, 10);  // a wall along x = 1.0 .. 1.1 m
  const GridPlanner wide(g, options(0.25));
  EXPECT_FALSE(wide.traversable(10, 5));
  EXPECT_FALSE(wide.traversable(9, 5));  // 0.1 m from the wall's cell centres
  EXPECT_FALSE(wide.traversable(8, 5));  // 0.2 m
  EXPECT_TRUE(wide.traversable(7, 5));   // 0.3 m
  EXPECT_FALSE(wide.traversable(12, 5));
  EXPECT_TRUE(wide.traversable(13, 5));

  const GridPlanner exact(g, options(0.2));  // strictly closer than the radius is blocked
  EXPECT_FALSE(exact.traversable(9, 5));
  EXPECT_TRUE(exact.traversable(8, 5));

  const GridPlanner point(g, options(0.0));
  EXPECT_FALSE(point.traversable(10, 5));
  EXPECT_TRUE(point.traversable(9, 5));
  EXPECT_TRUE(point.traversable(11, 5));
  EXPECT_FALSE(point.traversable(-1, 5));
  EXPECT_FALSE(point.traversable(21, 5));
}

TEST(GridPlanner, InflationIsADisc) {
  OccupancyGrid g = openGrid(11, 11, 0.1);
  set(g, 5, 5, CellState::kOccupied);
  const GridPlanner p(g, options(0.15));
  EXPECT_FALSE(p.traversable(6, 6));  // 0.141 m
  EXPECT_FALSE(p.traversable(4, 4));
  EXPECT_TRUE(p.traversable(7, 6));  // 0.224 m
  EXPECT_TRUE(p.traversable(5, 7));  // 0.2 m
  int blocked = 0;
  for (int cy = 0; cy < g.height; ++cy) {
    for (int cx = 0; cx < g.width; ++cx) blocked += p.traversable(cx, cy) ? 0 : 1;
  }
  EXPECT_EQ(blocked, 9);
}

TEST(GridPlanner, InflationMatchesABruteForceDisc) {
  OccupancyGrid g = openGrid(41, 29, 0.1);
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> pick(0, 99);
  for (auto& c : g.cells) {
    const int r = pick(rng);
    c = r < 4 ? CellState::kOccupied : (r < 6 ? CellState::kUnknown : CellState::kFree);
  }
  for (const bool unknown_is_free : {false, true}) {
    for (const double radius : {0.0, 0.05, 0.1, 0.27, 0.45}) {
      const GridPlanner p(g, options(radius, 0.6, unknown_is_free));
      for (int cy = 0; cy < g.height; ++cy) {
        for (int cx = 0; cx < g.width; ++cx) {
          bool blocked = false;  // radii up to 4.5 cells: a window of +-5 cells suffices
          for (int oy = std::max(cy - 5, 0); oy <= std::min(cy + 5, g.height - 1) && !blocked;
               ++oy) {
            for (int ox = std::max(cx - 5, 0); ox <= std::min(cx + 5, g.width - 1) && !blocked;
                 ++ox) {
              const CellState s = g.at(ox, oy);
              const bool obstacle =
                  s == CellState::kOccupied || (s == CellState::kUnknown && !unknown_is_free);
              const double d = (g.cellCentre(ox, oy) - g.cellCentre(cx, cy)).norm();
              blocked = obstacle && (d == 0.0 || d < radius - 1e-9);
            }
          }
          ASSERT_EQ(p.traversable(cx, cy), !blocked)
              << cx << "," << cy << " radius " << radius << " unknown_is_free " << unknown_is_free;
        }
      }
    }
  }
}

TEST(GridPlanner, UnknownCellsBlockUnlessUnknownIsFree) {
  OccupancyGrid g = openGrid(11, 11, 0.1);
  set(g, 5, 5, CellState::kUnknown);
  const GridPlanner cautious(g, options(0.15));
  EXPECT_FALSE(cautious.traversable(5, 5));
  EXPECT_FALSE(cautious.traversable(6, 5));  // inflated like an obstacle
  EXPECT_TRUE(cautious.traversable(7, 5));
  const GridPlanner bold(g, options(0.15, 0.6, true));
  EXPECT_TRUE(bold.traversable(5, 5));
  EXPECT_TRUE(bold.traversable(6, 5));
}

TEST(GridPlanner, OpenGridDistancesAreOctileLengths) {
  const OccupancyGrid g = openGrid(30, 30, 0.1);
  const GridPlanner p(g, options(0.0));
  const auto d = distancesOk(p, g.cellCentre(2, 2));
  ASSERT_EQ(d.size(), 900u);
  EXPECT_FLOAT_EQ(distanceAt(p, d, 2, 2), 0.0f);
  EXPECT_NEAR(distanceAt(p, d, 12, 2), 1.0, 1e-5);                 // straight
  EXPECT_NEAR(distanceAt(p, d, 2, 29), 2.7, 1e-5);                 // straight, up
  EXPECT_NEAR(distanceAt(p, d, 12, 12), 1.0 * kSqrt2, 1e-5);       // diagonal
  EXPECT_NEAR(distanceAt(p, d, 12, 7), 0.5 + 0.5 * kSqrt2, 1e-5);  // mixed
  EXPECT_NEAR(distanceAt(p, d, 0, 0), 0.2 * kSqrt2, 1e-5);
}

TEST(GridPlanner, StartOffCentreAddsTheWayToTheCentre) {
  const OccupancyGrid g = openGrid(10, 10, 0.1);
  const GridPlanner p(g, options(0.0));
  const auto d = distancesOk(p, Eigen::Vector2d(0.28, 0.25));  // 3 cm right of centre (2, 2)
  EXPECT_NEAR(distanceAt(p, d, 2, 2), 0.03, 1e-6);
  EXPECT_NEAR(distanceAt(p, d, 5, 2), 0.33, 1e-6);
}

TEST(GridPlanner, PathsDetourAroundWallsWithoutCuttingCorners) {
  OccupancyGrid g = openGrid(21, 21, 0.1);
  fill(g, 10, 0, 10, 14);  // wall up from the bottom edge; pass above it at cy >= 15
  const GridPlanner p(g, options(0.0));
  const auto d = distancesOk(p, g.cellCentre(5, 5));
  // Up to (9, 15): 4 diagonal + 6 straight; across to (11, 15): 2 straight (the diagonal past
  // the wall's top corner is not allowed); down to (15, 5) mirrors the way up.
  EXPECT_NEAR(distanceAt(p, d, 15, 5), 0.1 * (14.0 + 8.0 * kSqrt2), 1e-5);
  EXPECT_NEAR(distanceAt(p, d, 9, 5), 0.4, 1e-5);  // the near side is unaffected
  EXPECT_TRUE(std::isinf(distanceAt(p, d, 10, 5)));
}

TEST(GridPlanner, DiagonalGapBetweenObstaclesIsClosed) {
  OccupancyGrid g = openGrid(3, 3, 0.1);
  set(g, 1, 0, CellState::kOccupied);
  set(g, 0, 1, CellState::kOccupied);
  const GridPlanner p(g, options(0.0));
  const auto d = distancesOk(p, g.cellCentre(0, 0));
  EXPECT_TRUE(std::isinf(distanceAt(p, d, 1, 1)));  // only diagonally adjacent
  EXPECT_TRUE(std::isinf(distanceAt(p, d, 2, 2)));
  const auto back = distancesOk(p, g.cellCentre(2, 2));
  EXPECT_NEAR(distanceAt(p, back, 1, 1), 0.1 * kSqrt2, 1e-6);
  EXPECT_TRUE(std::isinf(distanceAt(p, back, 0, 0)));
}

TEST(GridPlanner, EnclosedRegionIsUnreachable) {
  OccupancyGrid g = openGrid(20, 20, 0.1);
  fill(g, 5, 5, 14, 5);
  fill(g, 5, 14, 14, 14);
  fill(g, 5, 5, 5, 14);
  fill(g, 14, 5, 14, 14);
  const GridPlanner p(g, options(0.0));
  const auto d = distancesOk(p, g.cellCentre(1, 1));
  for (int cy = 6; cy <= 13; ++cy) {
    for (int cx = 6; cx <= 13; ++cx) {
      EXPECT_TRUE(std::isinf(distanceAt(p, d, cx, cy))) << cx << "," << cy;
    }
  }
  EXPECT_TRUE(std::isfinite(distanceAt(p, d, 18, 18)));
  const auto inside = distancesOk(p, g.cellCentre(9, 9));
  EXPECT_TRUE(std::isinf(distanceAt(p, inside, 1, 1)));
  EXPECT_NEAR(distanceAt(p, inside, 13, 9), 0.4, 1e-5);
}

TEST(GridPlanner, StartMustBeInsideAndTraversable) {
  OccupancyGrid g = openGrid(10, 10, 0.1);
  set(g, 5, 5, CellState::kOccupied);
  const GridPlanner p(g, options(0.0));
  auto outside = p.distancesFrom(Eigen::Vector2d(-0.5, 0.5));
  ASSERT_FALSE(outside.ok());
  EXPECT_EQ(outside.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(outside.error().message.find("outside"), std::string::npos);
  auto blocked = p.distancesFrom(g.cellCentre(5, 5));
  ASSERT_FALSE(blocked.ok());
  EXPECT_EQ(blocked.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(blocked.error().message.find("blocked"), std::string::npos);
}

TEST(Planner, FootprintDistanceIsTheDistanceToTheRectangle) {
  const Aabb b = box(1.0, 2.0, 3.0, 4.0);
  EXPECT_DOUBLE_EQ(footprintDistance(b, Eigen::Vector2d(2.0, 3.0)), 0.0);
  EXPECT_DOUBLE_EQ(footprintDistance(b, Eigen::Vector2d(1.0, 4.0)), 0.0);
  EXPECT_DOUBLE_EQ(footprintDistance(b, Eigen::Vector2d(0.5, 3.0)), 0.5);
  EXPECT_DOUBLE_EQ(footprintDistance(b, Eigen::Vector2d(2.0, 5.5)), 1.5);
  EXPECT_DOUBLE_EQ(footprintDistance(b, Eigen::Vector2d(6.0, 8.0)), 5.0);  // corner (3, 4)
  EXPECT_TRUE(std::isinf(footprintDistance(Aabb{}, Eigen::Vector2d(0.0, 0.0))));
}

TEST(Planner, PathLengthToObjectStopsAtTheStandoffRing) {
  OccupancyGrid g = openGrid(40, 20, 0.1);
  const Aabb object = box(3.0, 0.8, 3.4, 1.2);
  occupyFootprint(g, object);
  const GridPlanner p(g, options(0.0, 0.5));
  const auto d = distancesOk(p, g.cellCentre(5, 10));
  // Row 10 passes the object; cell 24 (centre x 2.45) is the first within 0.5 + 0.1 m.
  const auto len = pathLengthToObject(p, d, object);
  ASSERT_TRUE(len.has_value());
  EXPECT_NEAR(*len, 1.9, 1e-5);
  EXPECT_FALSE(pathLengthToObject(p, std::vector<float>(3, 0.0f), object).has_value());
}

TEST(Planner, PathLengthToAnEnclosedObjectIsNothing) {
  RoomScene s = roomScene(false);
  const GridPlanner p(s.grid, options(0.1, 0.4));
  const auto d = distancesOk(p, Eigen::Vector2d(0.4, 1.5));
  EXPECT_FALSE(pathLengthToObject(p, d, s.object).has_value());
  RoomScene open = roomScene(true);
  const GridPlanner q(open.grid, options(0.1, 0.4));
  EXPECT_TRUE(
      pathLengthToObject(q, distancesOk(q, Eigen::Vector2d(0.4, 1.5)), open.object).has_value());
}

TEST(GoalNearObject, GoalLiesOnTheRingFacingTheObject) {
  OccupancyGrid g = openGrid(60, 40, 0.05);
  const Aabb object = box(1.4, 0.9, 1.6, 1.1);
  occupyFootprint(g, object);
  const NavOptions o = options(0.1, 0.5);
  const GridPlanner p(g, o);
  const Eigen::Vector2d start(0.3, 1.6);
  const Eigen::Vector3d target = centroid(object);
  auto goal = goalNearObject(&p, object, target, start, o);
  ASSERT_TRUE(goal.ok()) << goal.error().message;
  const Eigen::Vector2d xy = goal->position.head<2>();
  EXPECT_EQ(goal->position.z(), 0.0);
  EXPECT_NEAR(footprintDistance(object, xy), 0.5, 0.05 + 1e-9);
  EXPECT_DOUBLE_EQ(goal->clearance_m, footprintDistance(object, xy));
  const auto cell = g.cellOf(xy);
  ASSERT_TRUE(cell.has_value());
  EXPECT_TRUE(p.traversable(cell->x(), cell->y()));
  const auto d = distancesOk(p, start);
  const float at_goal = distanceAt(p, d, cell->x(), cell->y());
  ASSERT_TRUE(std::isfinite(at_goal));
  EXPECT_NEAR(goal->path_length_m, at_goal, 1e-5);
  // The shortest path from the start ends on the start's side, and no other ring cell is nearer.
  EXPECT_LT(xy.x(), object.min.x());
  for (int cy = 0; cy < g.height; ++cy) {
    for (int cx = 0; cx < g.width; ++cx) {
      const double fd = footprintDistance(object, g.cellCentre(cx, cy));
      if (!p.traversable(cx, cy) || fd < 0.4501 || fd > 0.5499) continue;
      EXPECT_GE(distanceAt(p, d, cx, cy), goal->path_length_m - 1e-6) << cx << "," << cy;
    }
  }
  // The yaw points at the centroid, to within the angle one cell spans at that range.
  const Eigen::Vector2d to_target = target.head<2>() - xy;
  const double cell_angle = std::atan2(g.resolution_m, to_target.norm());
  const double err = std::remainder(goal->yaw - std::atan2(to_target.y(), to_target.x()), 2 * kPi);
  EXPECT_LE(std::abs(err), cell_angle);
  EXPECT_LT(std::abs(goal->yaw), kPi / 2);  // roughly +x, from the west side
}

TEST(GoalNearObject, GoalIsOnTheSideTheDoorOpensTo) {
  const RoomScene s = roomScene(true);
  const NavOptions o = options(0.1, 0.4);
  const GridPlanner p(s.grid, o);
  const Eigen::Vector2d start(0.4, 1.5);  // west of the room; the door faces east
  auto goal = goalNearObject(&p, s.object, centroid(s.object), start, o);
  ASSERT_TRUE(goal.ok()) << goal.error().message;
  EXPECT_GT(goal->position.x(), s.object.max.x());
  EXPECT_NEAR(goal->clearance_m, 0.4, 0.05 + 1e-9);
  EXPECT_GT(goal->path_length_m, 3.0);         // around the room and in through the door
  EXPECT_NEAR(std::abs(goal->yaw), kPi, 0.3);  // facing west, towards the object
  // Without the grid, the straight-line goal lies on the west side, behind the wall.
  auto naive = goalNearObject(nullptr, s.object, centroid(s.object), start, o);
  ASSERT_TRUE(naive.ok()) << naive.error().message;
  EXPECT_LT(naive->position.x(), s.object.min.x());
}

TEST(GoalNearObject, NoReachableGoalIsNotFound) {
  const RoomScene s = roomScene(false);
  const NavOptions o = options(0.1, 0.4);
  const GridPlanner p(s.grid, o);
  auto goal = goalNearObject(&p, s.object, centroid(s.object), Eigen::Vector2d(0.4, 1.5), o);
  ASSERT_FALSE(goal.ok());
  EXPECT_EQ(goal.error().code, ErrorCode::kNotFound);
  EXPECT_NE(goal.error().message.find("0.4 m"), std::string::npos) << goal.error().message;

  // A standoff the map cannot hold: the ring lies beyond the grid.
  OccupancyGrid g = openGrid(20, 20, 0.05);
  const Aabb object = box(0.4, 0.4, 0.6, 0.6);
  const NavOptions far = options(0.0, 5.0);
  const GridPlanner q(g, far);
  auto none = goalNearObject(&q, object, centroid(object), Eigen::Vector2d(0.1, 0.1), far);
  ASSERT_FALSE(none.ok());
  EXPECT_EQ(none.error().code, ErrorCode::kNotFound);
}

TEST(GoalNearObject, WithoutAPlannerTheGoalIsOnTheRayToTheStart) {
  const Aabb object = box(1.8, 0.8, 2.2, 1.2);
  const Eigen::Vector3d target(2.0, 1.0, 0.3);
  const NavOptions o = options(0.2, 0.6);

  auto east = goalNearObject(nullptr, object, target, Eigen::Vector2d(5.0, 1.0), o);
  ASSERT_TRUE(east.ok()) << east.error().message;
  EXPECT_NEAR(east->position.x(), 2.8, 1e-6);
  EXPECT_NEAR(east->position.y(), 1.0, 1e-6);
  EXPECT_EQ(east->position.z(), 0.0);
  EXPECT_NEAR(std::abs(east->yaw), kPi, 1e-9);
  EXPECT_NEAR(east->path_length_m, 2.2, 1e-6);
  EXPECT_NEAR(east->clearance_m, 0.6, 1e-6);

  // Along the diagonal the ray leaves the footprint through its corner (2.2, 1.2).
  auto diagonal = goalNearObject(nullptr, object, target, Eigen::Vector2d(5.0, 4.0), o);
  ASSERT_TRUE(diagonal.ok()) << diagonal.error().message;
  const double off = 0.6 / kSqrt2;
  EXPECT_NEAR(diagonal->position.x(), 2.2 + off, 1e-6);
  EXPECT_NEAR(diagonal->position.y(), 1.2 + off, 1e-6);
  EXPECT_NEAR(diagonal->yaw, -3.0 * kPi / 4.0, 1e-6);
  EXPECT_NEAR(diagonal->clearance_m, 0.6, 1e-6);
  EXPECT_NEAR(diagonal->path_length_m,
              (Eigen::Vector2d(5.0, 4.0) - diagonal->position.head<2>()).norm(), 1e-12);

  auto same = goalNearObject(nullptr, object, target, Eigen::Vector2d(2.0, 1.0), o);
  ASSERT_TRUE(same.ok()) << same.error().message;
  EXPECT_NEAR(same->position.x(), 2.8, 1e-6);  // +x when start is the centroid
  EXPECT_NEAR(same->position.y(), 1.0, 1e-6);
}

TEST(GoalNearObject, BadInputIsRejected) {
  const Aabb object = box(1.8, 0.8, 2.2, 1.2);
  const Eigen::Vector3d target(2.0, 1.0, 0.3);
  const Eigen::Vector2d start(0.5, 0.5);
  auto bad_options = goalNearObject(nullptr, object, target, start, options(0.2, 0.0));
  ASSERT_FALSE(bad_options.ok());
  EXPECT_EQ(bad_options.error().code, ErrorCode::kInvalidArgument);
  auto empty = goalNearObject(nullptr, Aabb{}, target, start, options(0.2));
  ASSERT_FALSE(empty.ok());
  EXPECT_EQ(empty.error().code, ErrorCode::kInvalidArgument);
  auto nan_target =
      goalNearObject(nullptr, object, Eigen::Vector3d(std::nan(""), 0, 0), start, options(0.2));
  ASSERT_FALSE(nan_target.ok());
  EXPECT_EQ(nan_target.error().code, ErrorCode::kInvalidArgument);

  const OccupancyGrid g = openGrid(10, 10, 0.1);
  const GridPlanner p(g, options(0.0));
  auto outside = goalNearObject(&p, object, target, Eigen::Vector2d(-1.0, 0.5), options(0.0));
  ASSERT_FALSE(outside.ok());
  EXPECT_EQ(outside.error().code, ErrorCode::kInvalidArgument);
}
