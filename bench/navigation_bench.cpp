// Path queries on a huge grid (issue 14, item 6): the nearest object by path and its goal pose on
// a 4096 x 4096 grid of free cells at 5 cm (204.8 m a side), as the full distance field that
// answered them before (distancesFrom over every cell, then every cell looked at) and as the
// goal-directed search (nearestObjectByPath, goalNearObject) that answers them now, side by side
// on the same planner. Counters: the path length found (m) and the grid's cells.
//
//   build/release/bin/semmap_bench_navigation [--benchmark_filter=...]
//   Arg = the object's distance from the start in cells (east and north alike).
#include <benchmark/benchmark.h>

#include <cstddef>
#include <memory>
#include <vector>

#include "semmap/mapping/navigation.h"
#include "semmap/nav/path_search.h"
#include "semmap/nav/planner.h"

namespace {

using namespace semmap;

constexpr int kSide = 4096;
constexpr double kResolutionM = 0.05;
constexpr int kStartCell = 100;

const GridPlanner& hugeFreeGrid() {
  static const std::unique_ptr<GridPlanner> planner = [] {
    OccupancyGrid g;
    g.width = kSide;
    g.height = kSide;
    g.resolution_m = kResolutionM;
    g.cells.assign(static_cast<std::size_t>(kSide) * kSide, CellState::kFree);
    NavOptions o;  // robot radius 0.2 m, standoff 0.6 m, the default budget
    return std::make_unique<GridPlanner>(std::move(g), o);
  }();
  return *planner;
}

Eigen::Vector2d start() { return hugeFreeGrid().grid().cellCentre(kStartCell, kStartCell); }

// A 0.4 m object `cells` east and north of the start.
Aabb objectAt(int cells) {
  const Eigen::Vector2d c =
      hugeFreeGrid().grid().cellCentre(kStartCell + cells, kStartCell + cells);
  Aabb box;
  box.extend(Eigen::Vector3f(static_cast<float>(c.x() - 0.2), static_cast<float>(c.y() - 0.2), 0));
  box.extend(Eigen::Vector3f(static_cast<float>(c.x() + 0.2), static_cast<float>(c.y() + 0.2), 1));
  return box;
}

void setCounters(benchmark::State& state, double length_m) {
  state.counters["path_m"] = length_m;
  state.counters["grid_cells"] = static_cast<double>(kSide) * kSide;
}

void BM_NearestFullField(benchmark::State& state) {
  const GridPlanner& p = hugeFreeGrid();
  const Aabb box = objectAt(static_cast<int>(state.range(0)));
  double length = 0.0;
  for (auto _ : state) {
    auto d = p.distancesFrom(start());
    if (!d.ok()) state.SkipWithError(d.error().message.c_str());
    const auto len = pathLengthToObject(p, *d, box);
    if (!len) state.SkipWithError("unreachable");
    length = len.value_or(0.0);
    benchmark::DoNotOptimize(length);
  }
  setCounters(state, length);
}

void BM_NearestSearch(benchmark::State& state) {
  const GridPlanner& p = hugeFreeGrid();
  SemanticObject object;
  object.id = 1;
  object.class_name = "oven";
  object.box = objectAt(static_cast<int>(state.range(0)));
  object.centroid = (object.box.min + object.box.max) / 2.0f;
  object.confidence = 1.0f;
  const std::vector<SemanticObject> objects{object};
  NearestQuery q;
  q.class_name = "oven";
  q.from = Eigen::Vector3f(static_cast<float>(start().x()), static_cast<float>(start().y()), 0);
  q.planner = &p;
  double length = 0.0;
  for (auto _ : state) {
    auto a = nearest(objects, q);
    if (!a.ok() || !a->has_value()) state.SkipWithError("no answer");
    length = (*a)->path_length_m.value_or(0.0);
    benchmark::DoNotOptimize(length);
  }
  setCounters(state, length);
}

void BM_GoalFullField(benchmark::State& state) {
  const GridPlanner& p = hugeFreeGrid();
  const Aabb box = objectAt(static_cast<int>(state.range(0)));
  const Eigen::Vector3d target = ((box.min + box.max) / 2.0f).cast<double>();
  double length = 0.0;
  for (auto _ : state) {
    auto d = p.distancesFrom(start());
    if (!d.ok()) state.SkipWithError(d.error().message.c_str());
    auto goal = goalFromDistances(p, *d, box, target, start(), p.options());
    if (!goal.ok()) state.SkipWithError(goal.error().message.c_str());
    length = goal.ok() ? goal->path_length_m : 0.0;
    benchmark::DoNotOptimize(length);
  }
  setCounters(state, length);
}

void BM_GoalSearch(benchmark::State& state) {
  const GridPlanner& p = hugeFreeGrid();
  const Aabb box = objectAt(static_cast<int>(state.range(0)));
  const Eigen::Vector3d target = ((box.min + box.max) / 2.0f).cast<double>();
  double length = 0.0;
  for (auto _ : state) {
    auto goal = goalNearObject(&p, box, target, start(), p.options());
    if (!goal.ok()) state.SkipWithError(goal.error().message.c_str());
    length = goal.ok() ? goal->path_length_m : 0.0;
    benchmark::DoNotOptimize(length);
  }
  setCounters(state, length);
}

// The worst case the budget allows: the object is enclosed by walls, so no path reaches it and
// the search runs until it has expanded the default max_expansions (2^18) cells, then answers
// kUnavailable. The full field answers "unreachable" after visiting every cell.
const GridPlanner& enclosedObjectGrid() {
  static const std::unique_ptr<GridPlanner> planner = [] {
    OccupancyGrid g = hugeFreeGrid().grid();
    for (int i = 2000; i <= 2100; ++i) {
      for (const int j : {2000, 2100}) {
        g.cells[static_cast<std::size_t>(j) * kSide + static_cast<std::size_t>(i)] =
            CellState::kOccupied;
        g.cells[static_cast<std::size_t>(i) * kSide + static_cast<std::size_t>(j)] =
            CellState::kOccupied;
      }
    }
    return std::make_unique<GridPlanner>(std::move(g), NavOptions{});
  }();
  return *planner;
}

void BM_UnreachableSearch(benchmark::State& state) {
  const GridPlanner& p = enclosedObjectGrid();
  const Eigen::Vector2d c = p.grid().cellCentre(2050, 2050);
  Aabb box;
  box.extend(Eigen::Vector3f(static_cast<float>(c.x() - 0.2), static_cast<float>(c.y() - 0.2), 0));
  box.extend(Eigen::Vector3f(static_cast<float>(c.x() + 0.2), static_cast<float>(c.y() + 0.2), 1));
  for (auto _ : state) {
    auto path = nearestObjectByPath(p, start(), {box}, p.options().max_expansions);
    if (path.ok()) state.SkipWithError("the enclosed object was reached or proved unreachable");
    benchmark::DoNotOptimize(path);
  }
  state.counters["expansions"] = static_cast<double>(p.options().max_expansions);
}

// 40 cells (2 m), 400 cells (20 m), 3900 cells (195 m: across the whole grid, diagonally).
BENCHMARK(BM_NearestFullField)->Arg(40)->Arg(3900)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_NearestSearch)->Arg(40)->Arg(400)->Arg(3900)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_GoalFullField)->Arg(40)->Arg(3900)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_GoalSearch)->Arg(40)->Arg(400)->Arg(3900)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_UnreachableSearch)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
