#include "semmap/nav/path_search.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "semmap/nav/planner.h"
#include "unit/nav/nav_test_util.h"

using namespace semmap;
using test::box;
using test::centroid;
using test::openGrid;
using test::set;

namespace {

// The shared options with a budget of `max_expansions` cells.
NavOptions options(double radius, double standoff, std::size_t max_expansions) {
  NavOptions o = test::options(radius, standoff);
  o.max_expansions = max_expansions;
  return o;
}

// A target of exactly these cells.
PathTarget cells(const std::vector<Eigen::Vector2i>& list) {
  PathTarget t;
  t.lo = t.hi = list.front();
  for (const Eigen::Vector2i& c : list) {
    t.lo = t.lo.cwiseMin(c);
    t.hi = t.hi.cwiseMax(c);
  }
  t.accepts = [list](int cx, int cy) {
    return std::find(list.begin(), list.end(), Eigen::Vector2i(cx, cy)) != list.end();
  };
  return t;
}

// The nearest box by the full distance field: the reference the search must agree with.
std::optional<ObjectPath> referenceNearest(const GridPlanner& p, const Eigen::Vector2d& start,
                                           const std::vector<Aabb>& boxes) {
  auto d = p.distancesFrom(start);
  EXPECT_TRUE(d.ok());
  std::optional<ObjectPath> best;
  for (std::size_t i = 0; i < boxes.size(); ++i) {
    const auto len = pathLengthToObject(p, *d, boxes[i]);
    if (len && (!best || *len < best->path_length_m)) best = ObjectPath{i, *len};
  }
  return best;
}

}  // namespace

TEST(PathSearch, AgreesWithTheFullDistanceFieldOnRandomGrids) {
  std::mt19937 rng(14);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  int reachable = 0, unreachable = 0, goals = 0;
  for (int trial = 0; trial < 150; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    const int w = 20 + static_cast<int>(unit(rng) * 40), h = 20 + static_cast<int>(unit(rng) * 40);
    OccupancyGrid g = openGrid(w, h, 0.05);
    if (trial % 3 == 0) g.origin = Eigen::Vector3d(-0.7, 0.4, unit(rng) * 6.0 - 3.0);
    const double density = 0.05 + 0.3 * unit(rng);
    for (int cy = 0; cy < h; ++cy) {
      for (int cx = 0; cx < w; ++cx) {
        if (unit(rng) < density) set(g, cx, cy, CellState::kOccupied);
        if (unit(rng) < 0.02) set(g, cx, cy, CellState::kUnknown);
      }
    }
    const double radius = trial % 2 == 0 ? 0.0 : 0.05;
    const double standoff = 0.1 + 0.3 * unit(rng);
    const NavOptions o = options(radius, standoff, kDefaultMaxExpansions);
    const GridPlanner p(g, o);
    std::vector<Eigen::Vector2i> free;
    for (int cy = 0; cy < h; ++cy) {
      for (int cx = 0; cx < w; ++cx) {
        if (p.traversable(cx, cy)) free.emplace_back(cx, cy);
      }
    }
    if (free.empty()) continue;
    const Eigen::Vector2i sc = free[static_cast<std::size_t>(unit(rng) * free.size())];
    const Eigen::Vector2d start = g.cellCentre(sc.x(), sc.y()) + Eigen::Vector2d(0.01, -0.005);
    std::vector<Aabb> boxes;
    const int count = 1 + static_cast<int>(unit(rng) * 3);
    for (int i = 0; i < count; ++i) {
      const Eigen::Vector2d c =
          g.cellCentre(static_cast<int>(unit(rng) * w), static_cast<int>(unit(rng) * h));
      const double sx = 0.05 + 0.3 * unit(rng), sy = 0.05 + 0.3 * unit(rng);
      boxes.push_back(box(c.x() - sx, c.y() - sy, c.x() + sx, c.y() + sy));
    }

    const auto want = referenceNearest(p, start, boxes);
    auto got = nearestObjectByPath(p, start, boxes, kDefaultMaxExpansions);
    ASSERT_TRUE(got.ok()) << got.error().message;
    ASSERT_EQ(got->has_value(), want.has_value());
    if (want) {
      ++reachable;
      EXPECT_NEAR((*got)->path_length_m, want->path_length_m, 1e-5);
      // The object found is one of the nearest (another may be exactly as near).
      auto d = p.distancesFrom(start);
      const auto its = pathLengthToObject(p, *d, boxes[(*got)->index]);
      ASSERT_TRUE(its.has_value());
      EXPECT_NEAR(*its, want->path_length_m, 1e-5);
    } else {
      ++unreachable;
    }

    auto d = p.distancesFrom(start);
    const Eigen::Vector3d target = centroid(boxes[0]);
    auto ref = goalFromDistances(p, *d, boxes[0], target, start, o);
    auto goal = goalNearObject(&p, boxes[0], target, start, o);
    ASSERT_EQ(goal.ok(), ref.ok()) << (goal.ok() ? ref.error().message : goal.error().message);
    if (!ref.ok()) {
      EXPECT_EQ(goal.error().code, ErrorCode::kNotFound);
      EXPECT_EQ(ref.error().code, ErrorCode::kNotFound);
      continue;
    }
    ++goals;
    EXPECT_NEAR(goal->path_length_m, ref->path_length_m, 1e-5);
    EXPECT_LE(std::abs(goal->clearance_m - standoff), std::abs(ref->clearance_m - standoff) + 1e-9);
    const auto cell = g.cellOf(goal->position.head<2>());
    ASSERT_TRUE(cell.has_value());
    EXPECT_TRUE(p.traversable(cell->x(), cell->y()));
  }
  // The table holds every kind of case.
  EXPECT_GT(reachable, 30);
  EXPECT_GT(unreachable, 2);
  EXPECT_GT(goals, 30);
}

TEST(PathSearch, CostsWhatTheAnswerNeedsOnAHugeOpenGrid) {
  // 2048 x 2048 free cells at 5 cm; an object 1500 cells east of the start. The full distance
  // field would expand all 4.2 M cells; the search needs about one cell per step of the path.
  const OccupancyGrid g = openGrid(2048, 2048, 0.05);
  const GridPlanner p(g, options(0.0, 0.5, kDefaultMaxExpansions));
  const Eigen::Vector2d start = g.cellCentre(100, 1000);
  const Aabb object = box(80.0, 50.0, 80.4, 50.4);  // cells 1600..1608, 1000..1008
  const std::size_t budget = 4 * 1500;
  auto path = nearestObjectByPath(p, start, {object}, budget);
  ASSERT_TRUE(path.ok()) << path.error().message;
  ASSERT_TRUE(path->has_value());
  // To the first cell whose centre is within 0.5 + 0.05 m of the footprint: x centre 79.475.
  EXPECT_NEAR((*path)->path_length_m, 79.475 - 5.025, 1e-6);

  const NavOptions o = options(0.0, 0.5, budget);
  auto goal = goalNearObject(&p, object, centroid(object), start, o);
  ASSERT_TRUE(goal.ok()) << goal.error().message;
  EXPECT_NEAR(goal->clearance_m, 0.5, 0.05 + 1e-9);
  // On the start's row, where the ring's first cell is (x centre 79.475 m, 0.525 m away).
  EXPECT_NEAR(goal->position.y(), start.y(), 1e-9);
  EXPECT_NEAR(goal->path_length_m, 79.475 - 5.025, 1e-6);
}

TEST(PathSearch, ABudgetBeyondWhichTheAnswerIsUnavailable) {
  // An object walled in on a 400 x 400 open grid: proving it unreachable takes the whole grid.
  OccupancyGrid g = openGrid(400, 400, 0.05);
  for (int i = 290; i <= 310; ++i) {
    set(g, i, 290, CellState::kOccupied);
    set(g, i, 310, CellState::kOccupied);
    set(g, 290, i, CellState::kOccupied);
    set(g, 310, i, CellState::kOccupied);
  }
  const GridPlanner p(g, options(0.0, 0.2, kDefaultMaxExpansions));
  const Aabb object = box(14.9, 14.9, 15.1, 15.1);
  const Eigen::Vector2d start = g.cellCentre(20, 20);
  auto capped = nearestObjectByPath(p, start, {object}, 10000);
  ASSERT_FALSE(capped.ok());
  EXPECT_EQ(capped.error().code, ErrorCode::kUnavailable);
  EXPECT_NE(capped.error().message.find("10000 cells"), std::string::npos);
  auto full = nearestObjectByPath(p, start, {object}, 400 * 400);
  ASSERT_TRUE(full.ok()) << full.error().message;
  EXPECT_FALSE(full->has_value());

  const NavOptions small = options(0.0, 0.2, 10000);
  auto goal = goalNearObject(&p, object, centroid(object), start, small);
  ASSERT_FALSE(goal.ok());
  EXPECT_EQ(goal.error().code, ErrorCode::kUnavailable);
  EXPECT_EQ(goalNearObject(&p, object, centroid(object), start, options(0.0, 0.2, 400 * 400))
                .error()
                .code,
            ErrorCode::kNotFound);

  NavOptions zero = small;
  zero.max_expansions = 0;
  EXPECT_FALSE(validate(zero).ok());
}

TEST(PathSearch, StartOutsideOrBlockedFailsAndNoTargetsIsNoPath) {
  OccupancyGrid g = openGrid(10, 10, 0.1);
  set(g, 5, 5, CellState::kOccupied);
  const GridPlanner p(g, options(0.0, 0.3, 100));
  auto outside = shortestPathsToTargets(p, Eigen::Vector2d(-1.0, 0.5), {}, 0.0, 100);
  ASSERT_FALSE(outside.ok());
  EXPECT_EQ(outside.error().code, ErrorCode::kInvalidArgument);
  auto blocked = shortestPathsToTargets(p, g.cellCentre(5, 5), {}, 0.0, 100);
  ASSERT_FALSE(blocked.ok());
  EXPECT_NE(blocked.error().message.find("blocked"), std::string::npos);
  auto none = shortestPathsToTargets(p, g.cellCentre(1, 1), {PathTarget{}, PathTarget{}}, 0.0, 100);
  ASSERT_TRUE(none.ok());
  EXPECT_TRUE(none->empty());
  // Two targets: the nearer wins, and ties within tie_m are all returned.
  auto two =
      shortestPathsToTargets(p, g.cellCentre(1, 1), {cells({{8, 1}}), cells({{1, 4}})}, 0.0, 100);
  ASSERT_TRUE(two.ok());
  ASSERT_EQ(two->size(), 1u);
  EXPECT_EQ((*two)[0].target, 1u);
  EXPECT_NEAR((*two)[0].path_length_m, 0.3, 1e-12);
  auto tied = shortestPathsToTargets(p, g.cellCentre(1, 1), {cells({{4, 1}, {1, 4}})}, 1e-6, 100);
  ASSERT_TRUE(tied.ok());
  EXPECT_EQ(tied->size(), 2u);
}

TEST(PathSearch, AnObjectAsLargeAsTheGridNeedsNoSearchOfItsSize) {
  // A flat object over most of a 2048 x 2048 grid: its approach cells are millions, none of
  // them stored, and the search expands only the few hundred cells around its short path to
  // the object's corner (22 diagonal steps).
  OccupancyGrid g = openGrid(2048, 2048, 0.05);
  const Aabb floor_wide = box(2.0, 2.0, 100.0, 100.0);
  const GridPlanner p(g, options(0.0, 0.5, kDefaultMaxExpansions));
  auto path = nearestObjectByPath(p, g.cellCentre(10, 10), {floor_wide}, 2000);
  ASSERT_TRUE(path.ok()) << path.error().message;
  ASSERT_TRUE(path->has_value());
  EXPECT_NEAR((*path)->path_length_m, 22 * std::sqrt(2.0) * 0.05, 1e-9);
}
