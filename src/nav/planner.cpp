#include "semmap/nav/planner.h"

#include "semmap/nav/path_search.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <locale>
#include <queue>
#include <sstream>
#include <string>
#include <utility>

namespace semmap {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

Error bad(const std::string& message) { return makeError(ErrorCode::kInvalidArgument, message); }

std::string metres(double v) {
  std::ostringstream ss;
  ss.imbue(std::locale::classic());
  ss.precision(4);
  ss << v;
  return ss.str();
}

std::string pointText(const Eigen::Vector2d& p) {
  return "(" + metres(p.x()) + ", " + metres(p.y()) + ")";
}

// One pass of the Felzenszwalb-Huttenlocher squared Euclidean distance transform over n samples
// of f spaced `stride` apart, in place. v and z are scratch of n and n + 1 entries.
void distanceTransform1d(double* f, std::size_t stride, int n, std::vector<double>& copy,
                         std::vector<int>& v, std::vector<double>& z) {
  for (int q = 0; q < n; ++q) copy[static_cast<std::size_t>(q)] = f[q * stride];
  auto at = [&copy](int q) { return copy[static_cast<std::size_t>(q)]; };
  auto meet = [&](int q, int p) {  // where the parabolas rooted at q and p intersect
    return ((at(q) + static_cast<double>(q) * q) - (at(p) + static_cast<double>(p) * p)) /
           (2.0 * q - 2.0 * p);
  };
  int k = 0;
  v[0] = 0;
  z[0] = -kInf;
  z[1] = kInf;
  for (int q = 1; q < n; ++q) {
    double s = meet(q, v[static_cast<std::size_t>(k)]);
    while (s <= z[static_cast<std::size_t>(k)]) {  // z[0] = -inf stops it
      --k;
      s = meet(q, v[static_cast<std::size_t>(k)]);
    }
    ++k;
    v[static_cast<std::size_t>(k)] = q;
    z[static_cast<std::size_t>(k)] = s;
    z[static_cast<std::size_t>(k) + 1] = kInf;
  }
  k = 0;
  for (int q = 0; q < n; ++q) {
    while (z[static_cast<std::size_t>(k) + 1] < q) ++k;
    const int r = v[static_cast<std::size_t>(k)];
    f[q * stride] = static_cast<double>(q - r) * (q - r) + at(r);
  }
}

}  // namespace

Status validate(const NavOptions& options) {
  if (!(std::isfinite(options.robot_radius_m) && options.robot_radius_m >= 0.0 &&
        options.robot_radius_m <= 10.0)) {
    return bad("robot_radius_m must be in [0, 10] m");
  }
  if (!(std::isfinite(options.standoff_m) && options.standoff_m > 0.0 &&
        options.standoff_m <= 20.0)) {
    return bad("standoff_m must be in (0, 20] m");
  }
  if (options.max_expansions < 1) return bad("max_expansions must be at least 1");
  return {};
}

GridPlanner::GridPlanner(OccupancyGrid grid, NavOptions options)
    : grid_(std::move(grid)), options_(options) {
  const int w = std::max(grid_.width, 0), h = std::max(grid_.height, 0);
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  blocked_.assign(n, 1);
  if (n == 0 || grid_.cells.size() < n) return;  // a malformed grid has no traversable cell

  auto isObstacle = [this](CellState s) {
    return s == CellState::kOccupied || (s == CellState::kUnknown && !options_.unknown_is_free);
  };
  const double radius_cells = grid_.resolution_m > 0.0 && std::isfinite(options_.robot_radius_m)
                                  ? options_.robot_radius_m / grid_.resolution_m
                                  : 0.0;
  // Cells whose centre is strictly closer than the radius (less a hair, so that a radius of
  // exactly k cells leaves the cell k away free) are blocked.
  const double reach = radius_cells - 1e-6;
  if (!(reach > 0.0)) {
    for (std::size_t i = 0; i < n; ++i) blocked_[i] = isObstacle(grid_.cells[i]) ? 1 : 0;
    return;
  }

  // Squared distance (cells) from each cell centre to the nearest obstacle centre.
  constexpr double kFar = 1e20;
  std::vector<double> d2(n);
  for (std::size_t i = 0; i < n; ++i) d2[i] = isObstacle(grid_.cells[i]) ? 0.0 : kFar;
  const int longest = std::max(w, h);
  std::vector<double> copy(static_cast<std::size_t>(longest));
  std::vector<int> v(static_cast<std::size_t>(longest));
  std::vector<double> z(static_cast<std::size_t>(longest) + 1);
  for (int cy = 0; cy < h; ++cy) {
    distanceTransform1d(d2.data() + static_cast<std::size_t>(cy) * static_cast<std::size_t>(w), 1,
                        w, copy, v, z);
  }
  for (int cx = 0; cx < w; ++cx) {
    distanceTransform1d(d2.data() + cx, static_cast<std::size_t>(w), h, copy, v, z);
  }
  const double reach2 = reach * reach;
  for (std::size_t i = 0; i < n; ++i) {
    blocked_[i] = (d2[i] == 0.0 || d2[i] < reach2) ? 1 : 0;
  }
}

bool GridPlanner::traversable(int cx, int cy) const {
  if (!grid_.inside(cx, cy)) return false;
  const std::size_t i = static_cast<std::size_t>(cy) * static_cast<std::size_t>(grid_.width) +
                        static_cast<std::size_t>(cx);
  return i < blocked_.size() && blocked_[i] == 0;
}

Result<std::vector<float>> GridPlanner::distancesFrom(const Eigen::Vector2d& start_map) const {
  const auto start = grid_.cellOf(start_map);
  if (!start) return bad("start " + pointText(start_map) + " lies outside the map");
  if (!traversable(start->x(), start->y())) {
    return bad("start " + pointText(start_map) + " lies in a cell blocked by an obstacle" +
               (options_.unknown_is_free ? std::string() : std::string(" or unknown space")));
  }
  const int w = grid_.width, h = grid_.height;
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  auto index = [w](int cx, int cy) {
    return static_cast<std::size_t>(cy) * static_cast<std::size_t>(w) +
           static_cast<std::size_t>(cx);
  };
  const double straight = grid_.resolution_m, diagonal = std::sqrt(2.0) * grid_.resolution_m;

  std::vector<double> dist(n, kInf);
  using Item = std::pair<double, std::size_t>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> open;
  const std::size_t s = index(start->x(), start->y());
  dist[s] = (start_map - grid_.cellCentre(start->x(), start->y())).norm();
  open.emplace(dist[s], s);
  while (!open.empty()) {
    const auto [d, i] = open.top();
    open.pop();
    if (d > dist[i]) continue;
    const int cx = static_cast<int>(i % static_cast<std::size_t>(w));
    const int cy = static_cast<int>(i / static_cast<std::size_t>(w));
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        if (dx == 0 && dy == 0) continue;
        const int nx = cx + dx, ny = cy + dy;
        if (!traversable(nx, ny)) continue;
        const bool diag = dx != 0 && dy != 0;
        // No corner cutting: a diagonal step needs both cells it passes between.
        if (diag && !(traversable(cx + dx, cy) && traversable(cx, cy + dy))) continue;
        const double nd = d + (diag ? diagonal : straight);
        const std::size_t j = index(nx, ny);
        if (nd < dist[j]) {
          dist[j] = nd;
          open.emplace(nd, j);
        }
      }
    }
  }
  std::vector<float> out(n);
  for (std::size_t i = 0; i < n; ++i) out[i] = static_cast<float>(dist[i]);
  return out;
}

double footprintDistance(const Aabb& box, const Eigen::Vector2d& p) {
  if (box.empty()) return kInf;
  const double dx = std::max(
      {static_cast<double>(box.min.x()) - p.x(), 0.0, p.x() - static_cast<double>(box.max.x())});
  const double dy = std::max(
      {static_cast<double>(box.min.y()) - p.y(), 0.0, p.y() - static_cast<double>(box.max.y())});
  return std::hypot(dx, dy);
}

namespace {

// Whether the straight segment from p to the nearest point of the box's footprint crosses no
// occupied cell, apart from cells within one cell of the footprint (the object itself is often
// in the grid): a robot at p sees the object, and is not behind a wall from it.
bool seesFootprint(const OccupancyGrid& g, const Aabb& box, const Eigen::Vector2d& p) {
  const Eigen::Vector2d q(
      std::clamp(p.x(), static_cast<double>(box.min.x()), static_cast<double>(box.max.x())),
      std::clamp(p.y(), static_cast<double>(box.min.y()), static_cast<double>(box.max.y())));
  const double length = (q - p).norm();
  const auto steps = static_cast<int>(std::ceil(length / (0.25 * g.resolution_m)));
  for (int i = 0; i < steps; ++i) {
    const Eigen::Vector2d x = p + (q - p) * (static_cast<double>(i) / steps);
    if (footprintDistance(box, x) <= g.resolution_m) break;
    const auto cell = g.cellOf(x);
    if (cell && g.at(cell->x(), cell->y()) == CellState::kOccupied) return false;
  }
  return true;
}

// Path lengths within this of the shortest count as equally short when a goal is chosen.
constexpr double kGoalTie_m = 1e-6;

Error noGoal(const Eigen::Vector2d& start, double standoff) {
  return makeError(ErrorCode::kNotFound,
                   "no cell reachable from start " + pointText(start) + " lies " +
                       metres(standoff) +
                       " m (within one cell) from the object's footprint in line of sight");
}

// The cells (x, y) whose centre may lie within `reach` of the box's footprint, as a range of
// cell indices clamped to the grid (the grid may be rotated: the range bounds the footprint's
// rectangle grown by reach, seen in the grid's own axes). False when there is none.
bool cellRange(const OccupancyGrid& g, const Aabb& box, double reach, Eigen::Vector2i& lo,
               Eigen::Vector2i& hi) {
  if (box.empty() || !box.min.allFinite() || !box.max.allFinite() || !(g.resolution_m > 0.0) ||
      g.width <= 0 || g.height <= 0) {
    return false;
  }
  const double c = std::cos(g.origin.z()), s = std::sin(g.origin.z());
  double x0 = kInf, y0 = kInf, x1 = -kInf, y1 = -kInf;
  for (const double x : {box.min.x() - reach, box.max.x() + reach}) {
    for (const double y : {box.min.y() - reach, box.max.y() + reach}) {
      const double dx = x - g.origin.x(), dy = y - g.origin.y();
      const double lx = (c * dx + s * dy) / g.resolution_m,
                   ly = (-s * dx + c * dy) / g.resolution_m;
      x0 = std::min(x0, lx);
      x1 = std::max(x1, lx);
      y0 = std::min(y0, ly);
      y1 = std::max(y1, ly);
    }
  }
  // One cell of margin for rounding; clamped in double, so that far boxes cast safely.
  auto clampTo = [](double v, int n) {
    return static_cast<int>(std::clamp(v, -1.0, static_cast<double>(n)));
  };
  lo = Eigen::Vector2i(std::max(clampTo(std::floor(x0) - 1.0, g.width), 0),
                       std::max(clampTo(std::floor(y0) - 1.0, g.height), 0));
  hi = Eigen::Vector2i(std::min(clampTo(std::ceil(x1) + 1.0, g.width), g.width - 1),
                       std::min(clampTo(std::ceil(y1) + 1.0, g.height), g.height - 1));
  return lo.x() <= hi.x() && lo.y() <= hi.y();
}

// The traversable cells of the box's neighbourhood, in sight of its footprint, whose centre's
// footprint distance lies in [min_m, max_m]. The cells are not stored, so that a box as large
// as the grid costs no memory: one pass finds the range they span (a tight range keeps the
// search's estimate tight), and the search checks each cell it reaches again.
PathTarget cellsAround(const GridPlanner& planner, const Aabb& box, double min_m, double max_m) {
  const GridPlanner* p = &planner;
  auto accepts = [p, box, min_m, max_m](int cx, int cy) {
    if (!p->traversable(cx, cy)) return false;
    const Eigen::Vector2d c = p->grid().cellCentre(cx, cy);
    const double fd = footprintDistance(box, c);
    return fd >= min_m && fd <= max_m && seesFootprint(p->grid(), box, c);
  };
  Eigen::Vector2i lo, hi;
  PathTarget t;
  if (!cellRange(planner.grid(), box, max_m + planner.grid().resolution_m, lo, hi)) return t;
  t.lo = Eigen::Vector2i(hi.x() + 1, hi.y() + 1);
  t.hi = Eigen::Vector2i(lo.x() - 1, lo.y() - 1);
  for (int cy = lo.y(); cy <= hi.y(); ++cy) {
    for (int cx = lo.x(); cx <= hi.x(); ++cx) {
      if (!accepts(cx, cy)) continue;
      t.lo = t.lo.cwiseMin(Eigen::Vector2i(cx, cy));
      t.hi = t.hi.cwiseMax(Eigen::Vector2i(cx, cy));
    }
  }
  t.accepts = accepts;
  return t;
}

}  // namespace

std::optional<double> pathLengthToObject(const GridPlanner& planner,
                                         const std::vector<float>& distances, const Aabb& box) {
  const OccupancyGrid& g = planner.grid();
  const std::size_t n = static_cast<std::size_t>(std::max(g.width, 0)) *
                        static_cast<std::size_t>(std::max(g.height, 0));
  if (distances.size() != n || box.empty()) return std::nullopt;
  const double reach = planner.options().standoff_m + g.resolution_m;
  double best = kInf;
  for (int cy = 0; cy < g.height; ++cy) {
    for (int cx = 0; cx < g.width; ++cx) {
      const float d = distances[static_cast<std::size_t>(cy) * static_cast<std::size_t>(g.width) +
                                static_cast<std::size_t>(cx)];
      if (!(d < best) || !planner.traversable(cx, cy)) continue;
      const Eigen::Vector2d c = g.cellCentre(cx, cy);
      if (footprintDistance(box, c) <= reach && seesFootprint(g, box, c)) best = d;
    }
  }
  if (!std::isfinite(best)) return std::nullopt;
  return best;
}

PathTarget approachTarget(const GridPlanner& planner, const Aabb& box) {
  return cellsAround(planner, box, -kInf,
                     planner.options().standoff_m + planner.grid().resolution_m);
}

PathTarget goalRingTarget(const GridPlanner& planner, const Aabb& box, double standoff_m) {
  const double res = planner.grid().resolution_m;
  return cellsAround(planner, box, standoff_m - res, standoff_m + res);
}

Result<GoalPose> goalNearObject(const GridPlanner* planner, const Aabb& box,
                                const Eigen::Vector3d& target, const Eigen::Vector2d& start,
                                const NavOptions& options) {
  if (Status st = validate(options); !st) return st.error();
  if (box.empty() || !box.min.allFinite() || !box.max.allFinite()) {
    return bad("the object's box is empty or not finite");
  }
  if (!target.allFinite()) return bad("the object's centroid is not finite");
  if (!start.allFinite()) return bad("start is not finite");
  const double standoff = options.standoff_m;
  const Eigen::Vector2d t = target.head<2>();
  auto facing = [&t](const Eigen::Vector2d& p) { return std::atan2(t.y() - p.y(), t.x() - p.x()); };

  if (planner != nullptr) {
    const std::vector<PathTarget> ring{goalRingTarget(*planner, box, standoff)};
    auto hits = shortestPathsToTargets(*planner, start, ring, kGoalTie_m, options.max_expansions);
    if (!hits) return hits.error();
    if (hits->empty()) return noGoal(start, standoff);
    // Of the cells as short as the shortest (within the tie), the one nearest the ring's middle;
    // then the shorter, then the first in row-major order, so that the answer is one cell.
    const OccupancyGrid& g = planner->grid();
    const PathHit* best = nullptr;
    double best_off = kInf;
    for (const PathHit& h : *hits) {
      const double off =
          std::abs(footprintDistance(box, g.cellCentre(h.cell.x(), h.cell.y())) - standoff);
      const bool better =
          best == nullptr || off < best_off ||
          (off == best_off && (h.path_length_m < best->path_length_m ||
                               (h.path_length_m == best->path_length_m &&
                                std::make_pair(h.cell.y(), h.cell.x()) <
                                    std::make_pair(best->cell.y(), best->cell.x()))));
      if (better) {
        best = &h;
        best_off = off;
      }
    }
    const Eigen::Vector2d p = g.cellCentre(best->cell.x(), best->cell.y());
    GoalPose goal;
    goal.position = Eigen::Vector3d(p.x(), p.y(), 0.0);
    goal.yaw = facing(p);
    goal.path_length_m = best->path_length_m;
    goal.clearance_m = footprintDistance(box, p);
    return goal;
  }

  // Without a grid: walk from the centroid (or, when the centroid lies farther than the standoff
  // from the footprint, from the footprint point nearest it) towards the start until the
  // footprint is standoff away. The distance is convex along the ray, so bisection finds it.
  Eigen::Vector2d o = t;
  if (footprintDistance(box, t) > standoff) {
    o = Eigen::Vector2d(
        std::clamp(t.x(), static_cast<double>(box.min.x()), static_cast<double>(box.max.x())),
        std::clamp(t.y(), static_cast<double>(box.min.y()), static_cast<double>(box.max.y())));
  }
  Eigen::Vector2d dir = start - o;
  const double norm = dir.norm();
  dir = norm > 1e-12 ? Eigen::Vector2d(dir / norm) : Eigen::Vector2d(1.0, 0.0);
  double far = 0.0;  // from o to the farthest footprint corner
  for (const double x : {box.min.x(), box.max.x()}) {
    for (const double y : {box.min.y(), box.max.y()}) {
      far = std::max(far, (Eigen::Vector2d(x, y) - o).norm());
    }
  }
  double lo = 0.0, hi = far + standoff + 1.0;  // footprintDistance(o + hi * dir) > standoff
  for (int i = 0; i < 200 && hi - lo > 1e-12 * (1.0 + hi); ++i) {
    const double mid = 0.5 * (lo + hi);
    if (footprintDistance(box, o + mid * dir) <= standoff) {
      lo = mid;
    } else {
      hi = mid;
    }
  }
  const Eigen::Vector2d p = o + 0.5 * (lo + hi) * dir;
  GoalPose goal;
  goal.position = Eigen::Vector3d(p.x(), p.y(), 0.0);
  goal.yaw = facing(p);
  goal.path_length_m = (start - p).norm();
  goal.clearance_m = footprintDistance(box, p);
  return goal;
}

Result<GoalPose> goalFromDistances(const GridPlanner& planner, const std::vector<float>& distances,
                                   const Aabb& box, const Eigen::Vector3d& target,
                                   const Eigen::Vector2d& start, const NavOptions& options) {
  if (Status st = validate(options); !st) return st.error();
  if (box.empty() || !box.min.allFinite() || !box.max.allFinite()) {
    return bad("the object's box is empty or not finite");
  }
  if (!target.allFinite()) return bad("the object's centroid is not finite");
  const double standoff = options.standoff_m;
  const Eigen::Vector2d t = target.head<2>();
  auto facing = [&t](const Eigen::Vector2d& p) { return std::atan2(t.y() - p.y(), t.x() - p.x()); };
  {
    const OccupancyGrid& g = planner.grid();
    if (distances.size() != static_cast<std::size_t>(std::max(g.width, 0)) *
                                static_cast<std::size_t>(std::max(g.height, 0))) {
      return bad("the distances are not of this planner's grid");
    }
    const double res = g.resolution_m;
    const double tie = kGoalTie_m;
    bool found = false;
    double best_length = kInf, best_off = kInf;
    Eigen::Vector2d best_p = Eigen::Vector2d::Zero();
    for (int cy = 0; cy < g.height; ++cy) {
      for (int cx = 0; cx < g.width; ++cx) {
        const double d =
            distances[static_cast<std::size_t>(cy) * static_cast<std::size_t>(g.width) +
                      static_cast<std::size_t>(cx)];
        if (!std::isfinite(d) || d > best_length + tie || !planner.traversable(cx, cy)) continue;
        const Eigen::Vector2d p = g.cellCentre(cx, cy);
        const double fd = footprintDistance(box, p);
        if (fd < standoff - res || fd > standoff + res || !seesFootprint(g, box, p)) continue;
        const double off = std::abs(fd - standoff);
        if (d < best_length - tie || off < best_off) {
          found = true;
          best_length = d;
          best_off = off;
          best_p = p;
        }
      }
    }
    if (!found) return noGoal(start, standoff);
    GoalPose goal;
    goal.position = Eigen::Vector3d(best_p.x(), best_p.y(), 0.0);
    goal.yaw = facing(best_p);
    goal.path_length_m = best_length;
    goal.clearance_m = footprintDistance(box, best_p);
    return goal;
  }
}

}  // namespace semmap
