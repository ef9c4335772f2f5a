#include "semmap/mapping/objects.h"

#include <algorithm>
#include <array>
#include <limits>
#include <unordered_map>
#include <unordered_set>

#include "semmap/core/voxel_index_map.h"

namespace semmap {
namespace {

// A cell that can belong to an object.
struct Candidate {
  VoxelKey key;
  ClassId cls = kNoClass;
  float p = 0.0f;
  std::uint32_t previous_object = 0;
  bool observed_now = false;
  std::uint16_t observations = 0;
};

// The object's box leaves out the outermost 1 % of its probability mass on each side of each
// axis: the fringe that pose noise spreads around a surface would otherwise set the box.
constexpr double kBoxTailMass = 0.01;

// The [tail, 1 - tail] quantiles of coordinates weighted by probability.
std::pair<float, float> massQuantiles(std::vector<std::pair<float, float>>& coord_p) {
  std::sort(coord_p.begin(), coord_p.end());
  double total = 0.0;
  for (const auto& [c, p] : coord_p) total += p;
  float low = coord_p.front().first, high = coord_p.back().first;
  double cumulative = 0.0;
  bool low_set = false;
  for (const auto& [c, p] : coord_p) {
    cumulative += p;
    if (!low_set && cumulative > kBoxTailMass * total) {
      low = c;
      low_set = true;
    }
    if (cumulative >= (1.0 - kBoxTailMass) * total) {
      high = c;
      break;
    }
  }
  return {low, high};
}

}  // namespace

const std::vector<SemanticObject>& ObjectTracker::update(SemanticMap& map, std::uint32_t sequence,
                                                         double stamp) {
  const auto threshold = static_cast<float>(map.options().min_probability);
  const MapChanges changes = map.takeChanges();
  const bool full = !synced_ || changes.all;
  synced_ = true;

  // The objects to regroup, and the cells to start from: everything after a restore or a large
  // change; else the changed cells and every cell of an object one of them belonged to.
  std::unordered_set<std::uint32_t> affected;
  std::vector<std::uint64_t> starts;
  auto affect = [&](std::uint32_t id) {
    if (id == 0 || !affected.insert(id).second) return;
    const auto it = members_.find(id);
    if (it != members_.end()) starts.insert(starts.end(), it->second.begin(), it->second.end());
  };
  if (full) {
    for (const SemanticObject& o : objects_) affected.insert(o.id);
    map.forEach([&](const VoxelKey& k, const MapCell&) { starts.push_back(packVoxelKey(k)); });
  } else {
    for (const auto& [key, object] : changes.cells) {
      starts.push_back(key);
      affect(object);
    }
  }

  // 26-connected components of candidate cells of one class, grown from the starts. A grown
  // component that reaches a cell of an unaffected object makes that object affected too.
  auto candidate = [&](std::uint64_t key, Candidate& out) {
    const MapCell* cell = map.find(unpackVoxelKey(key));
    if (cell == nullptr) return false;
    const int top = cell->topSlot();
    if (top < 0 || cell->p[top] < threshold) return false;
    out = {unpackVoxelKey(key),
           cell->classes[top],
           cell->p[top],
           cell->object,
           cell->last_observed == sequence,
           cell->observations};
    return true;
  };
  VoxelIndexMap visited(starts.size() + 16);
  std::vector<Candidate> cells;
  std::vector<std::vector<std::uint32_t>> groups;
  for (std::size_t s = 0; s < starts.size(); ++s) {
    Candidate first;
    bool inserted = false;
    if (!candidate(starts[s], first)) continue;
    visited.findOrInsert(starts[s], 0, inserted);
    if (!inserted) continue;
    std::vector<std::uint32_t> members{static_cast<std::uint32_t>(cells.size())};
    cells.push_back(first);
    affect(first.previous_object);
    for (std::size_t q = 0; q < members.size(); ++q) {
      const VoxelKey k = cells[members[q]].key;
      const ClassId cls = cells[members[q]].cls;
      for (int dx = -1; dx <= 1; ++dx) {
        for (int dy = -1; dy <= 1; ++dy) {
          for (int dz = -1; dz <= 1; ++dz) {
            if (dx == 0 && dy == 0 && dz == 0) continue;
            const std::uint64_t n = packVoxelKey(VoxelKey{k.x + dx, k.y + dy, k.z + dz});
            Candidate c;
            if (visited.find(n) != VoxelIndexMap::kMissing || !candidate(n, c) || c.cls != cls) {
              continue;
            }
            visited.findOrInsert(n, 0, inserted);
            members.push_back(static_cast<std::uint32_t>(cells.size()));
            cells.push_back(c);
            affect(c.previous_object);
          }
        }
      }
    }
    groups.push_back(std::move(members));
  }

  std::vector<std::vector<std::uint32_t>> components;
  std::vector<VoxelKey> others;  // grouped cells that belong to no object
  const auto core = static_cast<float>(map.options().core_probability);
  for (auto& members : groups) {
    float peak = 0.0f;
    for (std::uint32_t m : members) peak = std::max(peak, cells[m].p);
    if (static_cast<int>(members.size()) >= map.options().min_object_voxels && peak >= core) {
      components.push_back(std::move(members));
    } else {
      for (std::uint32_t m : members) others.push_back(cells[m].key);
    }
  }
  // Larger components first; ties by the smallest key of their first cell.
  std::sort(components.begin(), components.end(), [&](const auto& a, const auto& b) {
    if (a.size() != b.size()) return a.size() > b.size();
    return cells[a.front()].key < cells[b.front()].key;
  });

  std::unordered_map<std::uint32_t, const SemanticObject*> previous;
  for (const SemanticObject& o : objects_) {
    if (affected.count(o.id) != 0) previous[o.id] = &o;
  }
  // Each previous id goes to the component (of its class) holding most of its cells; larger
  // components win ties. A component that wins several ids keeps the one with most cells; the
  // others have merged into it and end.
  std::unordered_map<std::uint32_t, std::pair<std::size_t, std::size_t>> winner;  // id -> comp, n
  for (std::size_t k = 0; k < components.size(); ++k) {
    std::unordered_map<std::uint32_t, std::size_t> votes;
    for (std::uint32_t m : components[k]) {
      if (cells[m].previous_object != 0) ++votes[cells[m].previous_object];
    }
    const std::string& cls = map.className(cells[components[k].front()].cls);
    for (const auto& [id, n] : votes) {
      const auto it = previous.find(id);
      if (it == previous.end() || it->second->class_name != cls) continue;
      auto w = winner.find(id);
      // Components are sorted by size, so an equal count from a later one never wins.
      if (w == winner.end() || n > w->second.second) winner[id] = {k, n};
    }
  }
  std::vector<std::uint32_t> id_of(components.size(), 0);
  std::vector<std::size_t> id_votes(components.size(), 0);
  for (const auto& [id, w] : winner) {
    const auto [k, n] = w;
    if (n > id_votes[k] || (n == id_votes[k] && id < id_of[k])) {
      id_of[k] = id;
      id_votes[k] = n;
    }
  }

  // Cells of affected objects that no component holds any more leave their object.
  for (std::uint32_t id : affected) {
    const auto it = members_.find(id);
    if (it == members_.end()) continue;
    for (std::uint64_t key : it->second) {
      if (visited.find(key) == VoxelIndexMap::kMissing) map.setObject(unpackVoxelKey(key), 0);
    }
    members_.erase(it);
  }
  std::vector<SemanticObject> next;
  for (const SemanticObject& o : objects_) {
    if (affected.count(o.id) == 0) next.push_back(o);
  }
  const float voxel = static_cast<float>(map.options().voxel_m);
  for (std::size_t k = 0; k < components.size(); ++k) {
    const auto& members = components[k];
    const ClassId cls = cells[members.front()].cls;
    std::uint32_t id = id_of[k];
    SemanticObject o;
    const SemanticObject* before = nullptr;
    if (id != 0) {
      before = previous[id];
    } else {
      id = next_id_++;
    }
    o.id = id;
    o.class_name = map.className(cls);
    double weight = 0.0;
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    bool observed = false;
    std::uint32_t most_observed = 0;
    std::array<std::vector<std::pair<float, float>>, 3> axes;
    std::vector<std::uint64_t>& keys = members_[id];
    for (std::uint32_t m : members) {
      const Eigen::Vector3f c = map.centreOf(cells[m].key);
      centroid += cells[m].p * c.cast<double>();
      weight += cells[m].p;
      for (int a = 0; a < 3; ++a) axes[a].emplace_back(c[a], cells[m].p);
      observed = observed || cells[m].observed_now;
      most_observed = std::max<std::uint32_t>(most_observed, cells[m].observations);
      map.setObject(cells[m].key, id);
      keys.push_back(packVoxelKey(cells[m].key));
    }
    for (int a = 0; a < 3; ++a) {
      const auto [low, high] = massQuantiles(axes[a]);
      o.box.min[a] = low - 0.5f * voxel;
      o.box.max[a] = high + 0.5f * voxel;
    }
    o.centroid = (centroid / weight).cast<float>();
    o.voxels = members.size();
    o.confidence = static_cast<float>(weight / static_cast<double>(members.size()));
    // A new object has been observed as often as its most observed cell.
    o.observations = before != nullptr ? before->observations + (observed ? 1 : 0) : most_observed;
    o.first_seen = before != nullptr ? before->first_seen : stamp;
    o.last_seen = observed ? stamp : (before != nullptr ? before->last_seen : stamp);
    next.push_back(std::move(o));
  }
  for (const VoxelKey& key : others) map.setObject(key, 0);
  std::sort(next.begin(), next.end(),
            [](const SemanticObject& a, const SemanticObject& b) { return a.id < b.id; });
  objects_ = std::move(next);
  return objects_;
}

const SemanticObject* ObjectTracker::find(std::uint32_t id) const {
  for (const SemanticObject& o : objects_) {
    if (o.id == id) return &o;
  }
  return nullptr;
}

void ObjectTracker::restore(std::vector<SemanticObject> objects, std::uint32_t next_id) {
  objects_ = std::move(objects);
  members_.clear();
  synced_ = false;  // the next update regroups the whole map
  next_id_ = next_id;
  for (const SemanticObject& o : objects_) next_id_ = std::max(next_id_, o.id + 1);
}

std::vector<SemanticObject> filterObjects(const std::vector<SemanticObject>& objects,
                                          const ObjectFilter& filter) {
  std::vector<SemanticObject> out;
  const std::string wanted = filter.class_name ? normalizeClassName(*filter.class_name) : "";
  for (const SemanticObject& o : objects) {
    if (filter.class_name && o.class_name != wanted) continue;
    if (o.confidence < filter.min_confidence) continue;
    if (filter.region && ((o.box.max.array() < filter.region->min.array()).any() ||
                          (o.box.min.array() > filter.region->max.array()).any())) {
      continue;
    }
    out.push_back(o);
  }
  return out;
}

std::optional<std::pair<SemanticObject, double>> nearestObject(
    const std::vector<SemanticObject>& objects, const std::string& class_name,
    const Eigen::Vector3f& from, float min_confidence) {
  const std::string wanted = normalizeClassName(class_name);
  const SemanticObject* best = nullptr;
  double best_d = std::numeric_limits<double>::infinity();
  for (const SemanticObject& o : objects) {
    if (o.class_name != wanted || o.confidence < min_confidence) continue;
    const double d = (o.centroid - from).cast<double>().norm();
    if (d < best_d) {
      best_d = d;
      best = &o;
    }
  }
  if (best == nullptr) return std::nullopt;
  return std::make_pair(*best, best_d);
}

PointQuery queryPoint(const SemanticMap& map, const Eigen::Vector3f& p_map) {
  PointQuery q;
  if (!map.inRange(p_map)) return q;
  q.key = map.keyOf(p_map);
  const MapCell* cell = map.find(q.key);
  if (cell == nullptr) return q;
  q.occupied = true;
  q.object = cell->object;
  for (int s = 0; s < MapCell::kSlots; ++s) {
    if (cell->classes[s] != kNoClass)
      q.classes.emplace_back(map.className(cell->classes[s]), cell->p[s]);
  }
  std::sort(q.classes.begin(), q.classes.end(),
            [](const auto& a, const auto& b) { return a.second > b.second; });
  return q;
}

}  // namespace semmap
