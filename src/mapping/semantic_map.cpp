// The semantic map's fusion (paper section 3.2): the cells a frame's detections reach through
// its N poses, the update of their class evidence and owner, and the visibility rule. The cells
// and their indexes are in semantic_map_cells.cpp.
#include "semmap/mapping/semantic_map.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "semmap/core/voxel_index_map.h"

namespace semmap {
namespace {

constexpr std::size_t kMaxPoses = 1000;  // also keeps the per-pose tags inside 16 bits

bool finite(const Eigen::Isometry3d& T) { return T.matrix().allFinite(); }

std::uint64_t packedKeyOf(const Eigen::Vector3f& p, float inv_voxel) {
  return packVoxelKey(VoxelKey{static_cast<std::int32_t>(std::floor(p.x() * inv_voxel)),
                               static_cast<std::int32_t>(std::floor(p.y() * inv_voxel)),
                               static_cast<std::int32_t>(std::floor(p.z() * inv_voxel))});
}

// The map cells one detection reaches and through how many of the frame's poses.
struct CellHits {
  std::uint64_t key;
  std::uint16_t hits;
};

// Working memory of cellsReached, kept between detections.
struct HitGrid {
  struct Cell {
    std::uint16_t last;  // 1 + the pose that reached the cell last, 0 = none
    std::uint16_t hits;
  };
  std::vector<Cell> cells;  // all zero between calls
  std::vector<std::uint32_t> touched;
  std::vector<std::uint16_t> last;  // for the hash fallback
};

// Moves the points through every pose and counts, per map cell, the poses that bring at least
// one point into it. The cells lie in the box the poses move the points' box to, so they are
// counted in a dense grid over that box (no hashing); a box too large for that (points spread
// over many metres) falls back to a hash table.
void cellsReached(const std::vector<Eigen::Vector3f>& points,
                  const std::vector<Eigen::Isometry3f>& poses, float inv_voxel, HitGrid& grid,
                  std::vector<CellHits>& out) {
  out.clear();
  if (points.empty()) return;
  Aabb box;
  for (const Eigen::Vector3f& p : points) box.extend(p);
  Aabb moved;
  for (const Eigen::Isometry3f& T : poses) {
    for (int corner = 0; corner < 8; ++corner) {
      moved.extend(T * Eigen::Vector3f((corner & 1) ? box.max.x() : box.min.x(),
                                       (corner & 2) ? box.max.y() : box.min.y(),
                                       (corner & 4) ? box.max.z() : box.min.z()));
    }
  }
  // One cell of margin on each side absorbs rounding at the box's faces.
  const Eigen::Vector3i lo = (moved.min * inv_voxel).array().floor().cast<int>() - 1;
  const Eigen::Vector3i hi = (moved.max * inv_voxel).array().floor().cast<int>() + 1;
  const Eigen::Vector3i dims = hi - lo + Eigen::Vector3i::Ones();
  const double cells = static_cast<double>(dims.x()) * dims.y() * dims.z();
  constexpr double kMaxDenseCells = 1 << 22;
  if (cells <= kMaxDenseCells) {
    const auto n = static_cast<std::size_t>(cells);
    if (grid.cells.size() < n) grid.cells.resize(n, HitGrid::Cell{0, 0});
    grid.touched.clear();
    for (std::size_t i = 0; i < poses.size(); ++i) {
      // Grid coordinates straight from the sensor point: c = inv_voxel * (R p + t) - lo. They
      // are at least 1 inside the box (one cell of margin), so truncation is the floor.
      const Eigen::Matrix3f A = inv_voxel * poses[i].linear();
      const Eigen::Vector3f b = inv_voxel * poses[i].translation() - lo.cast<float>();
      const auto tag = static_cast<std::uint16_t>(i + 1);
      for (const Eigen::Vector3f& p : points) {
        const Eigen::Vector3f q = A * p + b;
        if (!(q.x() >= 0.0f && q.y() >= 0.0f && q.z() >= 0.0f)) continue;  // NaN-safe
        const auto cx = static_cast<int>(q.x());
        const auto cy = static_cast<int>(q.y());
        const auto cz = static_cast<int>(q.z());
        if (cx >= dims.x() || cy >= dims.y() || cz >= dims.z()) continue;
        const std::size_t idx = (static_cast<std::size_t>(cx) * dims.y() + cy) * dims.z() + cz;
        HitGrid::Cell& cell = grid.cells[idx];
        if (cell.last != tag) {
          if (cell.last == 0) grid.touched.push_back(static_cast<std::uint32_t>(idx));
          cell.last = tag;
          ++cell.hits;
        }
      }
    }
    const auto yz = static_cast<std::uint32_t>(dims.y() * dims.z());
    const auto z_size = static_cast<std::uint32_t>(dims.z());
    for (std::uint32_t idx : grid.touched) {
      const auto x = static_cast<int>(idx / yz);
      const auto y = static_cast<int>((idx % yz) / z_size);
      const auto z = static_cast<int>(idx % z_size);
      out.push_back(
          {packVoxelKey(VoxelKey{lo.x() + x, lo.y() + y, lo.z() + z}), grid.cells[idx].hits});
      grid.cells[idx] = HitGrid::Cell{0, 0};
    }
    return;
  }
  VoxelIndexMap index(points.size() * 2);
  grid.last.clear();
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const auto tag = static_cast<std::uint16_t>(i + 1);
    for (const Eigen::Vector3f& p : points) {
      bool inserted = false;
      const auto next = static_cast<std::int32_t>(out.size());
      const std::int32_t k =
          index.findOrInsert(packedKeyOf(poses[i] * p, inv_voxel), next, inserted);
      if (inserted) {
        out.push_back({packedKeyOf(poses[i] * p, inv_voxel), 0});
        grid.last.push_back(0);
      }
      if (grid.last[static_cast<std::size_t>(k)] != tag) {
        grid.last[static_cast<std::size_t>(k)] = tag;
        ++out[static_cast<std::size_t>(k)].hits;
      }
    }
  }
}

// The id of the candidate instance detection `index` of frame `sequence` starts: drawn from the
// two, so that a replayed session names its candidates as the first run did, without a counter
// to keep. Two live candidates that drew one id would merge, one chance in 2^31 per candidate.
std::uint32_t candidateId(std::uint32_t sequence, std::size_t index) {
  std::uint64_t z = (static_cast<std::uint64_t>(sequence) << 24) ^ index;
  z += 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  return kFirstCandidateId | static_cast<std::uint32_t>(z & 0x7FFFFFFFu);
}

// One cell's observation in a frame: per class, the best score x share of poses; and the
// instance of the detection that gave the best of all, which claims the cell.
struct Observation {
  std::uint64_t key = 0;
  std::array<ClassId, MapCell::kSlots> classes{kNoClass, kNoClass, kNoClass, kNoClass};
  std::array<float, MapCell::kSlots> o{};
  std::uint32_t claim = 0;
  float claim_value = -1.0f;

  void claimFor(std::uint32_t instance, float value) {
    if (value > claim_value) {
      claim = instance;
      claim_value = value;
    }
  }

  void add(ClassId c, float value) {
    for (int s = 0; s < MapCell::kSlots; ++s) {
      if (classes[s] == c) {
        o[s] = std::max(o[s], value);
        return;
      }
      if (classes[s] == kNoClass) {
        classes[s] = c;
        o[s] = value;
        return;
      }
    }
    // A fifth class in one cell within one frame: the least likely of the five is dropped.
    int weakest = 0;
    for (int s = 1; s < MapCell::kSlots; ++s) {
      if (o[s] < o[weakest]) weakest = s;
    }
    if (value > o[weakest]) {
      classes[weakest] = c;
      o[weakest] = value;
    }
  }
};

// Applies p <- K p + (1 - K) o to every class of the cell; o lists the observed classes.
void blend(MapCell& cell, float k, const std::array<ClassId, MapCell::kSlots>& obs_classes,
           const std::array<float, MapCell::kSlots>& obs, float prune_below) {
  for (int s = 0; s < MapCell::kSlots; ++s) {
    if (cell.classes[s] != kNoClass) cell.p[s] *= k;
  }
  for (int o = 0; o < MapCell::kSlots; ++o) {
    if (obs_classes[o] == kNoClass) continue;
    const float add = (1.0f - k) * obs[o];
    int slot = -1;
    for (int s = 0; s < MapCell::kSlots; ++s) {
      if (cell.classes[s] == obs_classes[o]) slot = s;
    }
    if (slot >= 0) {
      cell.p[slot] += add;
      continue;
    }
    int weakest = 0;
    for (int s = 0; s < MapCell::kSlots; ++s) {
      if (cell.classes[s] == kNoClass) {
        weakest = s;
        break;
      }
      if (cell.p[s] < cell.p[weakest]) weakest = s;
    }
    if (cell.classes[weakest] == kNoClass || cell.p[weakest] < add) {
      cell.classes[weakest] = obs_classes[o];
      cell.p[weakest] = add;
    }
  }
  for (int s = 0; s < MapCell::kSlots; ++s) {
    if (cell.classes[s] != kNoClass && cell.p[s] < prune_below) {
      cell.classes[s] = kNoClass;
      cell.p[s] = 0.0f;
    }
  }
}

bool empty(const MapCell& cell) {
  return std::all_of(cell.classes.begin(), cell.classes.end(),
                     [](ClassId c) { return c == kNoClass; });
}

enum class Visibility { kUnseen, kFree, kSurface, kOccluded };

// Whether the camera saw the cell centred at c_M (map frame; p_S is the same point in the
// sensor frame, o_M the camera's position). The ray through the cell's centre enters the cell's
// cube at optical depth z_in and leaves it at z_out. Of the depths measured at the centre's
// pixel and at eight pixels half a voxel around it (the cell's footprint):
//   one ends in [z_in - band, z_out + band]   seen as a surface inside the cell;
//   else the centre's ends beyond z_out + band seen empty;
//   else                                      occluded (every ray stopped in front of it).
// `band` absorbs the depth noise. Judging by the cube and its footprint, not just the centre,
// keeps floor-level cells, which rays cross at a grazing angle, from passing for occluded.
Visibility visibility(const Eigen::Vector3f& c_M, const Eigen::Vector3f& o_M,
                      const Eigen::Vector3f& p_S, const OrganizedCloud& cloud,
                      const PinholeIntrinsics& K, float voxel_m, float band_m, float max_depth_m) {
  const float z = p_S.z();
  if (!(z > 0.05f) || z > max_depth_m) return Visibility::kUnseen;
  const double u = K.fx * p_S.x() / z + K.cx;
  const double v = K.fy * p_S.y() / z + K.cy;
  if (!(u >= 0.0 && v >= 0.0 && u < K.width && v < K.height)) return Visibility::kUnseen;
  const auto cu = std::min(K.width - 1, static_cast<int>(std::lround(u)));
  const auto cv = std::min(K.height - 1, static_cast<int>(std::lround(v)));
  const float at_centre = cloud.points_C[static_cast<std::size_t>(cv) * cloud.width + cu].z();
  if (!std::isfinite(at_centre)) return Visibility::kUnseen;

  // Entry and exit of the ray o + t w (|w| = 1) through the axis-aligned cube (slab method).
  const Eigen::Vector3f ray = c_M - o_M;
  const float range = ray.norm();
  const Eigen::Vector3f w = ray / range;
  const float half = 0.5f * voxel_m;
  float t_in = 0.0f, t_out = std::numeric_limits<float>::infinity();
  for (int a = 0; a < 3; ++a) {
    if (std::fabs(w[a]) < 1e-9f) continue;  // parallel to the slab, and inside it (the centre is)
    float t0 = (c_M[a] - half - o_M[a]) / w[a];
    float t1 = (c_M[a] + half - o_M[a]) / w[a];
    if (t0 > t1) std::swap(t0, t1);
    t_in = std::max(t_in, t0);
    t_out = std::min(t_out, t1);
  }
  const float depth_per_range = z / range;  // optical depth per metre along the ray
  const float z_in = t_in * depth_per_range;
  const float z_out = t_out * depth_per_range;
  auto inside = [&](float d) { return d >= z_in - band_m && d <= z_out + band_m; };
  if (inside(at_centre)) return Visibility::kSurface;
  const double r = std::min(6.0, K.fx * half / z);
  for (int dv = -1; dv <= 1; ++dv) {
    for (int du = -1; du <= 1; ++du) {
      const auto pu = static_cast<int>(std::lround(u + du * r));
      const auto pv = static_cast<int>(std::lround(v + dv * r));
      if (pu < 0 || pv < 0 || pu >= cloud.width || pv >= cloud.height) continue;
      const float d = cloud.points_C[static_cast<std::size_t>(pv) * cloud.width + pu].z();
      if (std::isfinite(d) && inside(d)) return Visibility::kSurface;
    }
  }
  return at_centre > z_out + band_m ? Visibility::kFree : Visibility::kOccluded;
}

}  // namespace

Status validate(const FusionOptions& o) {
  auto bad = [](const char* what) { return makeError(ErrorCode::kOutOfRange, what); };
  if (!(o.voxel_m >= 0.005 && o.voxel_m <= 1.0)) return bad("voxel_m must be in [0.005, 1] m");
  if (!(o.k >= 0.0 && o.k < 1.0)) return bad("k must be in [0, 1)");
  if (!(o.min_probability > 0.0 && o.min_probability <= 1.0)) {
    return bad("min_probability must be in (0, 1]");
  }
  if (!(o.core_probability >= o.min_probability && o.core_probability <= 1.0)) {
    return bad("core_probability must be in [min_probability, 1]");
  }
  if (!(o.prune_below >= 0.0 && o.prune_below < o.min_probability)) {
    return bad("prune_below must be in [0, min_probability)");
  }
  if (!(o.surface_band_m >= 0.0 && o.surface_band_m <= 1.0)) {
    return bad("surface_band_m must be in [0, 1] m");
  }
  if (!(o.max_view_depth_m > 0.1 && o.max_view_depth_m <= 100.0)) {
    return bad("max_view_depth_m must be in (0.1, 100] m");
  }
  if (o.min_object_voxels < 1 || o.min_object_voxels > 1000000) {
    return bad("min_object_voxels must be in [1, 1000000]");
  }
  return {};
}

int MapCell::topSlot() const {
  int best = -1;
  for (int s = 0; s < kSlots; ++s) {
    if (classes[s] != kNoClass && (best < 0 || p[s] > p[best])) best = s;
  }
  return best;
}

float MapCell::probabilityOf(ClassId c) const {
  for (int s = 0; s < kSlots; ++s) {
    if (classes[s] == c) return p[s];
  }
  return 0.0f;
}

SemanticMap::SemanticMap(FusionOptions options, ClassRegistry classes)
    : options_(options), registry_(std::move(classes)) {
  rehash(1024);
}

ClassId SemanticMap::findClass(std::string_view name) const {
  const std::string n = normalizeClassName(name);
  for (std::size_t i = 0; i < class_names_.size(); ++i) {
    if (class_names_[i] == n) return static_cast<ClassId>(i);
  }
  return kNoClass;
}

ClassId SemanticMap::classId(std::string_view name) {
  const ClassId found = findClass(name);
  if (found != kNoClass) return found;
  if (class_names_.size() >= kNoClass) return kNoClass;
  class_names_.push_back(normalizeClassName(name));
  return static_cast<ClassId>(class_names_.size() - 1);
}

Result<FusionStats> SemanticMap::integrate(const FrameUpdate& frame) {
  // Everything is checked before anything changes.
  if (frame.sequence <= last_sequence_) {
    return makeError(ErrorCode::kInvalidArgument, "frame sequence " +
                                                      std::to_string(frame.sequence) +
                                                      " is not above the last fused one (" +
                                                      std::to_string(last_sequence_) + ")");
  }
  if (!std::isfinite(frame.stamp))
    return makeError(ErrorCode::kInvalidArgument, "stamp is not finite");
  if (!finite(frame.T_map_sensor)) {
    return makeError(ErrorCode::kInvalidArgument, "sensor pose has a NaN or infinite entry");
  }
  for (const Eigen::Isometry3d& T : frame.samples_map_sensor) {
    if (!finite(T)) return makeError(ErrorCode::kInvalidArgument, "a noisy pose is not finite");
  }
  if (frame.samples_map_sensor.size() > kMaxPoses) {
    return makeError(ErrorCode::kOutOfRange, "more than 1000 noisy poses in one frame");
  }
  // Every moved point must stay inside the packed keys' 2^20 cells on each side of the origin:
  // |T p| <= |t| + |p| on every axis, so the farthest pose leaves the rest for the points.
  const double key_range = static_cast<double>((1 << 20) - 2) * options_.voxel_m;
  double farthest = frame.T_map_sensor.translation().cwiseAbs().maxCoeff();
  for (const Eigen::Isometry3d& T : frame.samples_map_sensor) {
    farthest = std::max(farthest, T.translation().cwiseAbs().maxCoeff());
  }
  if (farthest > 0.5 * key_range) {
    return makeError(ErrorCode::kOutOfRange, "sensor pose lies too far from the map's origin");
  }
  const double limit = key_range - farthest;
  for (const ObservedDetection& d : frame.detections) {
    if (!(d.score >= 0.0f && d.score <= 1.0f)) {
      return makeError(ErrorCode::kInvalidArgument, "detection score must be in [0, 1]");
    }
    if (normalizeClassName(d.class_name).empty()) {
      return makeError(ErrorCode::kInvalidArgument, "detection without a class name");
    }
    for (const Eigen::Vector3f& p : d.points_S) {
      if (!p.allFinite()) {
        return makeError(ErrorCode::kInvalidArgument, "detection point is not finite");
      }
      if (p.cast<double>().norm() > limit) {
        return makeError(ErrorCode::kOutOfRange, "detection point lies too far from the sensor");
      }
    }
  }
  const bool judge_view = options_.decay && frame.cloud != nullptr && frame.intrinsics;
  if (frame.cloud != nullptr && frame.intrinsics) {
    const Status s = frame.intrinsics->validate();
    if (!s.ok()) return s.error();
    if (frame.cloud->width != frame.intrinsics->width ||
        frame.cloud->height != frame.intrinsics->height ||
        frame.cloud->points_C.size() !=
            static_cast<std::size_t>(frame.cloud->width) * frame.cloud->height) {
      return makeError(ErrorCode::kInvalidArgument, "depth image does not fit the intrinsics");
    }
  }

  FusionStats stats;
  const auto voxel = static_cast<float>(options_.voxel_m);
  const float inv_voxel = 1.0f / voxel;
  const auto k = static_cast<float>(options_.k);
  const auto prune = static_cast<float>(options_.prune_below);

  // Equation 5's sum over the N poses: observations accumulated per cell.
  std::vector<Eigen::Isometry3f> poses;
  if (frame.samples_map_sensor.empty()) {
    poses.push_back(frame.T_map_sensor.cast<float>());
  } else {
    for (const auto& T : frame.samples_map_sensor) poses.push_back(T.cast<float>());
  }
  const float inv_n = 1.0f / static_cast<float>(poses.size());
  VoxelIndexMap obs_index(1024);
  std::vector<Observation> observations;
  HitGrid grid;
  std::vector<CellHits> reached;
  std::vector<std::pair<std::uint32_t, std::uint32_t>> overlap;  // instance, pose hits
  for (std::size_t j = 0; j < frame.detections.size(); ++j) {
    const ObservedDetection& d = frame.detections[j];
    const ClassId c = classId(d.class_name);
    if (c == kNoClass) continue;  // past 65534 classes
    cellsReached(d.points_S, poses, inv_voxel, grid, reached);
    stats.observation_points += d.points_S.size() * poses.size();
    // Association: the instance of class c holding most of the detection's pose hits.
    overlap.clear();
    std::uint32_t total_hits = 0;
    for (const CellHits& h : reached) {
      total_hits += h.hits;
      const std::int64_t at = findIndex(h.key);
      if (at < 0) continue;
      const MapCell& cell = entries_[static_cast<std::size_t>(at)].cell;
      if (cell.object == 0 || cell.topClass() != c) continue;
      auto it = std::find_if(overlap.begin(), overlap.end(),
                             [&](const auto& e) { return e.first == cell.object; });
      if (it == overlap.end()) {
        overlap.emplace_back(cell.object, h.hits);
      } else {
        it->second += h.hits;
      }
    }
    std::uint32_t instance = 0, best = 0;
    for (const auto& [id, hits] : overlap) {
      if (hits > best || (hits == best && id < instance)) {
        instance = id;
        best = hits;
      }
    }
    if (instance == 0 || static_cast<float>(best) < kInstanceOverlap * total_hits) {
      instance = candidateId(frame.sequence, j);
    }
    for (const CellHits& h : reached) {
      bool inserted = false;
      const auto next = static_cast<std::int32_t>(observations.size());
      const std::int32_t i = obs_index.findOrInsert(h.key, next, inserted);
      if (inserted) {
        observations.emplace_back();
        observations.back().key = h.key;
      }
      const float value = d.score * h.hits * inv_n;
      Observation& obs = observations[static_cast<std::size_t>(i)];
      obs.add(c, value);
      obs.claimFor(instance, value);
    }
  }
  for (Observation& a : observations) {
    float total = 0.0f;
    for (float o : a.o) total += o;
    if (total > 1.0f) {
      for (float& o : a.o) o /= total;
    }
    const std::uint32_t i = findOrInsert(a.key);
    MapCell& cell = entries_[i].cell;
    noteChange(a.key, cell.object);
    blend(cell, k, a.classes, a.o, prune);
    if (a.claim == cell.object) {
      if (cell.evidence < kMaxEvidence) ++cell.evidence;
    } else if (cell.object == 0 || cell.evidence <= 1) {
      cell.object = a.claim;
      cell.evidence = 1;
    } else {
      --cell.evidence;
    }
    cell.last_observed = frame.sequence;
    if (cell.observations < 0xFFFF) ++cell.observations;
    // A weak first observation may stay below prune_below.
    if (empty(cell)) {
      eraseAt(i);
      ++stats.pruned_cells;
    }
  }
  stats.observed_cells = observations.size();

  // Cells the camera saw without an observation decay; backwards, so that removing a cell
  // (the last one moves into its place) never skips one.
  if (judge_view) {
    const Eigen::Isometry3f T_S_M = frame.T_map_sensor.inverse().cast<float>();
    const Eigen::Vector3f o_M = frame.T_map_sensor.translation().cast<float>();
    const auto band = static_cast<float>(options_.surface_band_m);
    const auto max_depth = static_cast<float>(options_.max_view_depth_m);
    const std::array<ClassId, MapCell::kSlots> none{kNoClass, kNoClass, kNoClass, kNoClass};
    const std::array<float, MapCell::kSlots> zero{};
    // Of the cells in the blocks that may be in view (or every cell), in decreasing index
    // order either way: a cell removed is replaced by the last one, which was judged already.
    std::vector<std::uint32_t> candidates;
    if (block_visibility_) {
      viewCandidates(frame.T_map_sensor, *frame.intrinsics, candidates);
    } else {
      candidates.resize(entries_.size());
      for (std::size_t i = 0; i < candidates.size(); ++i) {
        candidates[i] = static_cast<std::uint32_t>(candidates.size() - 1 - i);
      }
    }
    for (const std::uint32_t i : candidates) {
      MapCell& cell = entries_[i].cell;
      if (cell.last_observed == frame.sequence) continue;
      const Eigen::Vector3f c_M = voxelCentre(unpackVoxelKey(entries_[i].key), voxel);
      const Visibility seen = visibility(c_M, o_M, T_S_M * c_M, *frame.cloud, *frame.intrinsics,
                                         voxel, band, max_depth);
      if (seen != Visibility::kFree && seen != Visibility::kSurface) continue;
      noteChange(entries_[i].key, cell.object);
      blend(cell, k, none, zero, prune);
      ++stats.decayed_cells;
      if (empty(cell)) {
        eraseAt(i);
        ++stats.pruned_cells;
      }
    }
  }
  last_sequence_ = frame.sequence;
  stats.cells = entries_.size();
  return stats;
}

}  // namespace semmap
