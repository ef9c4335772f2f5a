#include "semmap/mapping/objects.h"

#include <algorithm>
#include <array>
#include <limits>
#include <unordered_map>
#include <unordered_set>

#include "semmap/core/voxel_index_map.h"

namespace semmap {
namespace {

// A cell of an instance that can be part of an object: its top class reaches min_probability.
struct Member {
  std::uint64_t key = 0;
  ClassId cls = kNoClass;
  float p = 0.0f;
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

template <class F>
void forNeighbours(std::uint64_t packed, F&& f) {
  const VoxelKey k = unpackVoxelKey(packed);
  for (int dx = -1; dx <= 1; ++dx) {
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dz = -1; dz <= 1; ++dz) {
        if (dx != 0 || dy != 0 || dz != 0) f(packVoxelKey(VoxelKey{k.x + dx, k.y + dy, k.z + dz}));
      }
    }
  }
}

// The 26-connected groups of one class among `cells` (sorted by key), as indices; each group
// starts with its smallest key. Larger groups first, ties by that key.
std::vector<std::vector<std::uint32_t>> connectedGroups(const std::vector<Member>& cells) {
  VoxelIndexMap index(cells.size() + 16);
  bool inserted = false;
  for (std::size_t i = 0; i < cells.size(); ++i) {
    index.findOrInsert(cells[i].key, static_cast<std::int32_t>(i), inserted);
  }
  std::vector<char> seen(cells.size(), 0);
  std::vector<std::vector<std::uint32_t>> groups;
  for (std::size_t s = 0; s < cells.size(); ++s) {
    if (seen[s] != 0) continue;
    seen[s] = 1;
    std::vector<std::uint32_t> members{static_cast<std::uint32_t>(s)};
    for (std::size_t q = 0; q < members.size(); ++q) {
      const Member& m = cells[members[q]];
      forNeighbours(m.key, [&](std::uint64_t n) {
        const std::int32_t j = index.find(n);
        if (j == VoxelIndexMap::kMissing || seen[static_cast<std::size_t>(j)] != 0 ||
            cells[static_cast<std::size_t>(j)].cls != m.cls) {
          return;
        }
        seen[static_cast<std::size_t>(j)] = 1;
        members.push_back(static_cast<std::uint32_t>(j));
      });
    }
    groups.push_back(std::move(members));
  }
  std::stable_sort(groups.begin(), groups.end(),
                   [](const auto& a, const auto& b) { return a.size() > b.size(); });
  return groups;
}

}  // namespace

const std::vector<SemanticObject>& ObjectTracker::update(SemanticMap& map, std::uint32_t sequence,
                                                         double stamp) {
  const auto threshold = static_cast<float>(map.options().min_probability);
  const auto core = static_cast<float>(map.options().core_probability);
  const auto min_voxels = static_cast<std::size_t>(map.options().min_object_voxels);
  const MapChanges changes = map.takeChanges();
  const bool full = !synced_ || changes.all;
  synced_ = true;

  auto member = [&](std::uint64_t key, const MapCell& cell, Member& out) {
    const int top = cell.topSlot();
    if (top < 0 || cell.p[top] < threshold) return false;
    out = {key, cell.classes[top], cell.p[top], cell.last_observed == sequence, cell.observations};
    return true;
  };
  auto cellAt = [&](std::uint64_t key) { return map.find(unpackVoxelKey(key)); };

  // The instances to regroup, with cells that may have joined them; and the changed cells that
  // belong to none (set by hand or imported, or stored before cells had owners).
  std::unordered_map<std::uint32_t, std::vector<std::uint64_t>> dirty;
  std::vector<std::uint64_t> loose;
  if (full) {
    members_.clear();
    map.forEach([&](const VoxelKey& k, const MapCell& cell) {
      if (cell.object != 0) {
        members_[cell.object].push_back(packVoxelKey(k));
      } else {
        loose.push_back(packVoxelKey(k));
      }
    });
    for (const auto& [id, keys] : members_) dirty[id];
    for (const SemanticObject& o : objects_) dirty[o.id];
  } else {
    for (const auto& [key, before] : changes.cells) {
      if (before != 0) dirty[before].push_back(key);
      const MapCell* cell = cellAt(key);
      if (cell == nullptr) continue;
      if (cell->object == 0) {
        loose.push_back(key);
      } else if (cell->object != before) {
        dirty[cell->object].push_back(key);
      }
    }
  }

  // Loose cells: a 26-connected group of one class joins the instance of its class it touches
  // most (the smaller id on a tie); one that touches none is a new object when it qualifies.
  std::sort(loose.begin(), loose.end());
  loose.erase(std::unique(loose.begin(), loose.end()), loose.end());
  VoxelIndexMap loose_seen(loose.size() + 16);
  for (std::uint64_t start : loose) {
    const MapCell* first_cell = cellAt(start);
    Member first;
    bool inserted = false;
    if (first_cell == nullptr || first_cell->object != 0 || !member(start, *first_cell, first)) {
      continue;
    }
    loose_seen.findOrInsert(start, 0, inserted);
    if (!inserted) continue;
    std::vector<Member> group{first};
    std::vector<std::pair<std::uint32_t, std::size_t>> contacts;
    float peak = first.p;
    for (std::size_t q = 0; q < group.size(); ++q) {
      const ClassId cls = group[q].cls;
      forNeighbours(group[q].key, [&](std::uint64_t n) {
        const MapCell* cell = cellAt(n);
        Member m;
        if (cell == nullptr || !member(n, *cell, m) || m.cls != cls) return;
        if (cell->object != 0) {
          auto it = std::find_if(contacts.begin(), contacts.end(),
                                 [&](const auto& c) { return c.first == cell->object; });
          if (it == contacts.end()) {
            contacts.emplace_back(cell->object, 1);
          } else {
            ++it->second;
          }
          return;
        }
        bool fresh = false;
        loose_seen.findOrInsert(n, 0, fresh);
        if (!fresh) return;
        group.push_back(m);
        peak = std::max(peak, m.p);
      });
    }
    std::uint32_t owner = 0;
    std::size_t most = 0;
    for (const auto& [id, n] : contacts) {
      if (n > most || (n == most && id < owner)) {
        owner = id;
        most = n;
      }
    }
    if (owner == 0) {
      if (group.size() < min_voxels || peak < core) continue;
      owner = next_id_++;
    }
    std::vector<std::uint64_t>& keys = dirty[owner];
    for (const Member& m : group) {
      map.setObject(unpackVoxelKey(m.key), owner);
      keys.push_back(m.key);
    }
  }

  // Each dirty instance: its cells now, their 26-connected groups of one class, and the groups
  // that qualify (min_object_voxels cells, one at core_probability). An object keeps its id on
  // its largest group of its class; a candidate's largest group takes a new object id and the
  // rest of its cells with it; any other group that qualifies splits off under a new id.
  std::unordered_map<std::uint32_t, const SemanticObject*> previous;
  for (const SemanticObject& o : objects_) previous[o.id] = &o;
  std::vector<std::uint32_t> owners;
  owners.reserve(dirty.size());
  for (const auto& [id, keys] : dirty) owners.push_back(id);
  std::sort(owners.begin(), owners.end());
  const float voxel = static_cast<float>(map.options().voxel_m);
  std::vector<SemanticObject> made;
  for (std::uint32_t x : owners) {
    std::vector<std::uint64_t> keys = dirty[x];
    const auto had = members_.find(x);
    if (had != members_.end()) keys.insert(keys.end(), had->second.begin(), had->second.end());
    std::sort(keys.begin(), keys.end());
    keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
    std::vector<Member> cells;
    std::size_t owned = 0;
    for (std::uint64_t key : keys) {
      const MapCell* cell = cellAt(key);
      if (cell == nullptr || cell->object != x) continue;
      keys[owned++] = key;
      Member m;
      if (member(key, *cell, m)) cells.push_back(m);
    }
    keys.resize(owned);
    if (keys.empty()) {
      members_.erase(x);
      continue;
    }
    std::vector<std::vector<std::uint32_t>> groups = connectedGroups(cells);
    auto qualifies = [&](const std::vector<std::uint32_t>& g) {
      if (g.size() < min_voxels) return false;
      for (std::uint32_t m : g) {
        if (cells[m].p >= core) return true;
      }
      return false;
    };
    groups.erase(
        std::remove_if(groups.begin(), groups.end(), [&](const auto& g) { return !qualifies(g); }),
        groups.end());
    const auto before = previous.find(x);
    ClassId cls = kNoClass;
    if (before != previous.end()) {
      cls = map.findClass(before->second->class_name);
    } else if (!groups.empty()) {
      cls = cells[groups.front().front()].cls;
    }
    bool kept = false;
    std::vector<std::uint64_t> moved;
    for (const auto& g : groups) {
      if (cells[g.front()].cls != cls) continue;  // cells its owner has yet to lose
      std::uint32_t id = x;
      const bool keeper = !kept;
      kept = true;
      if (!keeper || x >= kFirstCandidateId) {
        id = next_id_++;
        if (keeper) {
          // A candidate becomes an object: every cell it owns goes with its largest group.
          for (std::uint64_t key : keys) map.setObject(unpackVoxelKey(key), id);
          members_[id] = keys;
          keys.clear();
        } else {
          std::vector<std::uint64_t>& to = members_[id];
          for (std::uint32_t m : g) {
            map.setObject(unpackVoxelKey(cells[m].key), id);
            to.push_back(cells[m].key);
            moved.push_back(cells[m].key);
          }
        }
      }
      const SemanticObject* was = (id == x && before != previous.end()) ? before->second : nullptr;
      SemanticObject o;
      o.id = id;
      o.class_name = map.className(cls);
      double weight = 0.0;
      Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
      bool observed = false;
      std::uint32_t most_observed = 0;
      std::array<std::vector<std::pair<float, float>>, 3> axes;
      for (std::uint32_t m : g) {
        const Eigen::Vector3f c = map.centreOf(unpackVoxelKey(cells[m].key));
        centroid += cells[m].p * c.cast<double>();
        weight += cells[m].p;
        for (int a = 0; a < 3; ++a) axes[a].emplace_back(c[a], cells[m].p);
        observed = observed || cells[m].observed_now;
        most_observed = std::max<std::uint32_t>(most_observed, cells[m].observations);
      }
      for (int a = 0; a < 3; ++a) {
        const auto [low, high] = massQuantiles(axes[a]);
        o.box.min[a] = low - 0.5f * voxel;
        o.box.max[a] = high + 0.5f * voxel;
      }
      o.centroid = (centroid / weight).cast<float>();
      o.voxels = g.size();
      o.confidence = static_cast<float>(weight / static_cast<double>(g.size()));
      // A new object has been observed as often as its most observed cell.
      o.observations = was != nullptr ? was->observations + (observed ? 1 : 0) : most_observed;
      o.first_seen = was != nullptr ? was->first_seen : stamp;
      o.last_seen = observed ? stamp : (was != nullptr ? was->last_seen : stamp);
      made.push_back(std::move(o));
    }
    if (!moved.empty()) {
      std::sort(moved.begin(), moved.end());
      keys.erase(std::remove_if(keys.begin(), keys.end(),
                                [&](std::uint64_t k) {
                                  return std::binary_search(moved.begin(), moved.end(), k);
                                }),
                 keys.end());
    }
    if (keys.empty()) {
      members_.erase(x);
    } else {
      members_[x] = std::move(keys);
    }
  }

  std::vector<SemanticObject> next;
  for (const SemanticObject& o : objects_) {
    if (dirty.count(o.id) == 0) next.push_back(o);
  }
  for (SemanticObject& o : made) next.push_back(std::move(o));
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
  q.object = map.objectOf(*cell);
  for (int s = 0; s < MapCell::kSlots; ++s) {
    if (cell->classes[s] != kNoClass)
      q.classes.emplace_back(map.className(cell->classes[s]), cell->p[s]);
  }
  std::sort(q.classes.begin(), q.classes.end(),
            [](const auto& a, const auto& b) { return a.second > b.second; });
  return q;
}

}  // namespace semmap
