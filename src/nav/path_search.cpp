#include "semmap/nav/path_search.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <locale>
#include <optional>
#include <queue>
#include <sstream>
#include <string>
#include <utility>

namespace semmap {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

Error bad(const std::string& message) { return makeError(ErrorCode::kInvalidArgument, message); }

std::string pointText(const Eigen::Vector2d& p) {
  std::ostringstream ss;
  ss.imbue(std::locale::classic());
  ss.precision(4);
  ss << "(" << p.x() << ", " << p.y() << ")";
  return ss.str();
}

// Path costs (m) of the cells a search has reached, and whether each was expanded, by cell
// index: an open-addressing hash, so that a search holds memory for the cells it touched, not
// for the whole grid.
class CellCosts {
 public:
  struct Entry {
    double cost = kInf;
    bool closed = false;
  };

  /// The cell's entry (cost infinity, open, when it was never reached).
  Entry get(std::size_t cell) const {
    if (keys_.empty()) return {};
    for (std::size_t i = slot(cell);; i = (i + 1) & mask_) {
      if (keys_[i] == cell) return entries_[i];
      if (keys_[i] == kEmpty) return {};
    }
  }
  void set(std::size_t cell, const Entry& entry) {
    if ((used_ + 1) * 2 > keys_.size()) grow();
    for (std::size_t i = slot(cell);; i = (i + 1) & mask_) {
      if (keys_[i] == kEmpty) {
        keys_[i] = cell;
        ++used_;
      }
      if (keys_[i] == cell) {
        entries_[i] = entry;
        return;
      }
    }
  }

 private:
  static constexpr std::size_t kEmpty = std::numeric_limits<std::size_t>::max();
  std::size_t slot(std::size_t cell) const {  // Fibonacci hashing into the table's bits
    return static_cast<std::size_t>((static_cast<std::uint64_t>(cell) * 0x9E3779B97F4A7C15ull) >>
                                    shift_) &
           mask_;
  }
  void grow() {
    std::vector<std::size_t> keys = std::move(keys_);
    std::vector<Entry> entries = std::move(entries_);
    const std::size_t size = keys.empty() ? 4096 : 2 * keys.size();
    keys_.assign(size, kEmpty);
    entries_.assign(size, Entry{});
    mask_ = size - 1;
    shift_ = 64;
    for (std::size_t n = size; n > 1; n >>= 1) --shift_;
    used_ = 0;
    for (std::size_t i = 0; i < keys.size(); ++i) {
      if (keys[i] != kEmpty) set(keys[i], entries[i]);
    }
  }
  std::vector<std::size_t> keys_;
  std::vector<Entry> entries_;
  std::size_t mask_ = 0;
  int shift_ = 64;
  std::size_t used_ = 0;
};

}  // namespace

Result<std::vector<PathHit>> shortestPathsToTargets(const GridPlanner& planner,
                                                    const Eigen::Vector2d& start_map,
                                                    const std::vector<PathTarget>& targets,
                                                    double tie_m, std::size_t max_expansions) {
  const OccupancyGrid& g = planner.grid();
  const auto start = g.cellOf(start_map);
  if (!start) return bad("start " + pointText(start_map) + " lies outside the map");
  if (!planner.traversable(start->x(), start->y())) {
    return bad(
        "start " + pointText(start_map) + " lies in a cell blocked by an obstacle" +
        (planner.options().unknown_is_free ? std::string() : std::string(" or unknown space")));
  }
  const int w = g.width;
  auto index = [w](int cx, int cy) {
    return static_cast<std::size_t>(cy) * static_cast<std::size_t>(w) +
           static_cast<std::size_t>(cx);
  };
  // The targets that can be reached at all; the octile distance to a target's range is a lower
  // bound of any path's length to it.
  std::vector<std::size_t> live;
  for (std::size_t t = 0; t < targets.size(); ++t) {
    if (!targets[t].empty()) live.push_back(t);
  }
  std::vector<PathHit> hits;
  if (live.empty()) return hits;
  auto targetOf = [&](int cx, int cy) -> std::optional<std::size_t> {
    for (const std::size_t t : live) {
      const PathTarget& target = targets[t];
      if (cx >= target.lo.x() && cx <= target.hi.x() && cy >= target.lo.y() &&
          cy <= target.hi.y() && target.accepts(cx, cy)) {
        return t;
      }
    }
    return std::nullopt;
  };

  const double res = g.resolution_m, straight = res, diagonal = std::sqrt(2.0) * res;
  auto heuristic = [&](int cx, int cy) {
    double h = kInf;
    for (const std::size_t t : live) {
      const PathTarget& b = targets[t];
      const double dx = std::max({b.lo.x() - cx, 0, cx - b.hi.x()});
      const double dy = std::max({b.lo.y() - cy, 0, cy - b.hi.y()});
      h = std::min(h, (std::max(dx, dy) + (std::sqrt(2.0) - 1.0) * std::min(dx, dy)) * res);
    }
    return h;
  };
  // Open cells by f = g + h quantized to 1e-7 cells, so that rounding cannot split equal
  // estimates, then by the smaller h: of equally promising cells the one nearer a target goes
  // first, which keeps the search on one line across open space.
  struct Item {
    std::int64_t f;
    double h;
    std::size_t cell;
    bool operator>(const Item& o) const { return f != o.f ? f > o.f : h > o.h; }
  };
  const double quantum = 1e-7 * res;
  auto quantize = [quantum](double f) {
    return static_cast<std::int64_t>(std::llround(f / quantum));
  };
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> open;
  CellCosts cost;
  const std::size_t s = index(start->x(), start->y());
  const double g0 = (start_map - g.cellCentre(start->x(), start->y())).norm();
  cost.set(s, {g0, false});
  const double h0 = heuristic(start->x(), start->y());
  open.push({quantize(g0 + h0), h0, s});
  std::size_t expansions = 0;
  double shortest = kInf;
  while (!open.empty()) {
    const Item top = open.top();
    open.pop();
    const CellCosts::Entry here = cost.get(top.cell);
    const double gi = here.cost;
    if (std::isfinite(shortest) && gi + top.h > shortest + tie_m + quantum) break;
    const int cx = static_cast<int>(top.cell % static_cast<std::size_t>(w));
    const int cy = static_cast<int>(top.cell / static_cast<std::size_t>(w));
    // A stale entry (a shorter path came later), or a cell expanded already: with a consistent
    // estimate its first expansion had its shortest cost.
    if (here.closed || quantize(gi + top.h) != top.f) continue;
    cost.set(top.cell, {gi, true});
    if (const auto t = targetOf(cx, cy)) {
      if (!std::isfinite(shortest)) shortest = gi;
      if (gi <= shortest + tie_m) hits.push_back({*t, Eigen::Vector2i(cx, cy), gi});
      continue;  // a path through a target is never the shortest to another
    }
    if (expansions == max_expansions) {
      if (!hits.empty()) break;  // the shortest is known; only its ties were being looked for
      return makeError(ErrorCode::kUnavailable,
                       "the path search from " + pointText(start_map) + " expanded " +
                           std::to_string(max_expansions) +
                           " cells of the grid without reaching the object (max_expansions)");
    }
    ++expansions;
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        if (dx == 0 && dy == 0) continue;
        const int nx = cx + dx, ny = cy + dy;
        if (!planner.traversable(nx, ny)) continue;
        const bool diag = dx != 0 && dy != 0;
        // No corner cutting, as in distancesFrom.
        if (diag && !(planner.traversable(cx + dx, cy) && planner.traversable(cx, cy + dy))) {
          continue;
        }
        const double nd = gi + (diag ? diagonal : straight);
        const std::size_t j = index(nx, ny);
        const CellCosts::Entry there = cost.get(j);
        if (!there.closed && nd < there.cost) {
          cost.set(j, {nd, false});
          const double h = heuristic(nx, ny);
          open.push({quantize(nd + h), h, j});
        }
      }
    }
  }
  return hits;
}

Result<std::optional<ObjectPath>> nearestObjectByPath(const GridPlanner& planner,
                                                      const Eigen::Vector2d& start_map,
                                                      const std::vector<Aabb>& boxes,
                                                      std::size_t max_expansions) {
  std::vector<PathTarget> targets;
  targets.reserve(boxes.size());
  for (const Aabb& box : boxes) targets.push_back(approachTarget(planner, box));
  auto hits = shortestPathsToTargets(planner, start_map, targets, 0.0, max_expansions);
  if (!hits) return hits.error();
  std::optional<ObjectPath> best;
  for (const PathHit& h : *hits) {
    if (!best || h.path_length_m < best->path_length_m ||
        (h.path_length_m == best->path_length_m && h.target < best->index)) {
      best = ObjectPath{h.target, h.path_length_m};
    }
  }
  return best;
}

}  // namespace semmap
