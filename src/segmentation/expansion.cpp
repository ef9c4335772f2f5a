// `expansion`, the production method: the paper's growth through occupied voxels of edge kr,
// done on a voxel hash. All of the detection's points are binned once; the 26-connected
// components of the occupied voxels are labelled by breadth-first search; the component of the
// seed is kept with every point inside it. The seed is robust: by default the component holding
// most of the mask's points, so a seed pixel without depth or in a hole of the object (paper
// section 5) cannot lose the detection.
#include <algorithm>
#include <cmath>

#include "segmentation/methods.h"
#include "semmap/core/voxel_index_map.h"

namespace semmap {

namespace {

// The detection's voxels by an id of each: on a dense grid over the box of the detection's own
// voxels (padded by the farthest neighbour looked up), the id is the voxel's grid cell and a
// look-up reads one array entry; when that box is too large for a grid, the id is the packed
// key in a hash table. Ids of neighbours are the id plus offset(dx, dy, dz) either way. The
// grid is kept per thread between detections, all -1 but for the cells of the one in hand.
class VoxelLookup {
 public:
  static constexpr std::int32_t kMissing = VoxelIndexMap::kMissing;

  VoxelLookup(const std::vector<VoxelKey>& keys, int pad) : hash_(1) {
    if (keys.empty()) return;
    Eigen::Vector3i lo(keys[0].x, keys[0].y, keys[0].z);
    Eigen::Vector3i hi = lo;
    for (const VoxelKey& k : keys) {
      const Eigen::Vector3i v(k.x, k.y, k.z);
      lo = lo.cwiseMin(v);
      hi = hi.cwiseMax(v);
    }
    lo_ = lo - Eigen::Vector3i::Constant(pad);
    const Eigen::Vector3i dims = hi - lo + Eigen::Vector3i::Constant(2 * pad + 1);
    const double cells = static_cast<double>(dims.x()) * dims.y() * dims.z();
    if (cells > kMaxGridCells) {
      hash_ = VoxelIndexMap(keys.size() / 8);
      return;
    }
    dense_ = true;
    dims_ = dims;
    sz_ = dims.z();
    syz_ = static_cast<std::int64_t>(dims.y()) * dims.z();
    std::vector<std::int32_t>& grid = grid_();
    if (grid.size() < static_cast<std::size_t>(cells)) {
      grid.resize(static_cast<std::size_t>(cells), kMissing);
    }
    cells_ = grid.data();
  }
  VoxelLookup(const VoxelLookup&) = delete;
  VoxelLookup& operator=(const VoxelLookup&) = delete;
  ~VoxelLookup() {
    for (std::uint64_t id : touched_) cells_[id] = kMissing;
  }

  std::uint64_t id(const VoxelKey& k) const {
    if (!dense_) return packVoxelKey(k);
    return static_cast<std::uint64_t>(
        (k.x - lo_.x()) * syz_ + static_cast<std::int64_t>(k.y - lo_.y()) * sz_ + (k.z - lo_.z()));
  }
  std::uint64_t offset(int dx, int dy, int dz) const {
    if (!dense_) return packedOffset(dx, dy, dz);
    return static_cast<std::uint64_t>(dx * syz_ + static_cast<std::int64_t>(dy) * sz_ + dz);
  }

  std::int32_t findOrInsert(std::uint64_t id, std::int32_t next, bool& inserted) {
    if (!dense_) return hash_.findOrInsert(id, next, inserted);
    std::int32_t& cell = cells_[id];
    inserted = cell == kMissing;
    if (inserted) {
      cell = next;
      touched_.push_back(id);
    }
    return cell;
  }
  /// For the id of an inserted voxel or of a neighbour within the padding.
  std::int32_t find(std::uint64_t id) const { return dense_ ? cells_[id] : hash_.find(id); }
  /// For any key.
  std::int32_t findKey(const VoxelKey& k) const {
    if (!dense_) return hash_.find(packVoxelKey(k));
    const Eigen::Vector3i c = Eigen::Vector3i(k.x, k.y, k.z) - lo_;
    if ((c.array() < 0).any() || (c.array() >= dims_.array()).any()) return kMissing;
    return cells_[id(k)];
  }

 private:
  static constexpr double kMaxGridCells = 1 << 21;
  static std::vector<std::int32_t>& grid_() {
    thread_local std::vector<std::int32_t> grid;
    return grid;
  }

  bool dense_ = false;
  Eigen::Vector3i lo_ = Eigen::Vector3i::Zero();
  Eigen::Vector3i dims_ = Eigen::Vector3i::Zero();
  std::int64_t sz_ = 0;
  std::int64_t syz_ = 0;
  std::int32_t* cells_ = nullptr;
  std::vector<std::uint64_t> touched_;
  VoxelIndexMap hash_;
};

class ExpansionSegmenter final : public Segmenter {
 public:
  explicit ExpansionSegmenter(const SegmenterOptions& o) : options_(o) {}
  std::string_view name() const override { return "expansion"; }
  const SegmenterOptions& options() const override { return options_; }

  Detection3D segment(const OrganizedCloud& cloud, const Detection2D& det,
                      const PointFilter& filter) const override {
    Detection3D out;
    out.instance = det.instance;

    // 1. The detection's points with depth and the voxel of each. On the paper's lattice the
    //    cells are centred on the seed point and only points within kr/2 of a centre count.
    const bool paper = options_.expansion.lattice == ExpansionOptions::Lattice::kPaper;
    const int cu = (det.box.u_min + det.box.u_max) / 2;
    const int cv = (det.box.v_min + det.box.v_max) / 2;
    const std::int32_t centre_pixel = cv * cloud.width + cu;
    Eigen::Vector3f anchor = Eigen::Vector3f::Zero();
    Eigen::Vector3d seed_d = Eigen::Vector3d::Zero();
    if (paper) {
      if (det.pixels.empty() || !filter.usable(centre_pixel)) {
        out.dropped_reason = "the pixel at the centre of the box has no usable depth";
        finishDetection(out, options_.voxel_m);
        return out;
      }
      // Cell k spans anchor + [k, k + 1) kr with anchor = seed - kr/2: its centre is the
      // lattice point seed + k kr.
      seed_d = cloud.points_C[static_cast<std::size_t>(centre_pixel)].cast<double>();
      anchor = cloud.points_C[static_cast<std::size_t>(centre_pixel)] -
               Eigen::Vector3f::Constant(static_cast<float>(options_.voxel_m / 2.0));
    }
    const float kr = static_cast<float>(options_.voxel_m);
    const float ball_r2 = static_cast<float>((options_.voxel_m / 2.0) * (options_.voxel_m / 2.0));
    std::vector<std::int32_t> pixels;
    std::vector<VoxelKey> point_key;
    pixels.reserve(det.pixels.size());
    point_key.reserve(det.pixels.size());
    std::vector<std::uint8_t> point_conducts;
    point_conducts.reserve(det.pixels.size());
    for (std::int32_t i : det.pixels) {
      if (!filter.hasDepth(i)) continue;
      const Eigen::Vector3f p = cloud.points_C[static_cast<std::size_t>(i)] - anchor;
      const VoxelKey key = voxelKeyOf(p, kr);  // the same rounding as every other method
      bool conducts = !filter.onSupport(i);
      if (paper) {
        if (!conducts) continue;  // the paper's method drops the plane's points
        // The ball test as PCL's KD-tree does it: the query point in float, the squared
        // distance summed in float axis by axis, strictly below (kr/2)^2.
        const Eigen::Vector3f q =
            (seed_d + options_.voxel_m * Eigen::Vector3d(key.x, key.y, key.z)).cast<float>();
        const Eigen::Vector3f& x = cloud.points_C[static_cast<std::size_t>(i)];
        float d2 = 0.0f;
        for (int a = 0; a < 3; ++a) d2 += (x[a] - q[a]) * (x[a] - q[a]);
        conducts = d2 < ball_r2;
      }
      pixels.push_back(i);
      point_conducts.push_back(conducts ? 1 : 0);
      point_key.push_back(key);
    }
    // 2. Bin the points: dense voxel indices with their counts of conducting points (those off
    //    the support plane).
    //    Looked up by their ids on a grid padded by the farthest neighbour step 5 visits.
    const int reach = std::max(1, options_.expansion.contact_voxels);
    VoxelLookup index(point_key, reach);
    std::vector<std::uint64_t> voxel_key;
    std::vector<std::uint64_t> voxel_id;
    std::vector<std::int32_t> voxel_count;
    std::vector<std::uint8_t> voxel_support;  // holds at least one point on the support plane
    std::vector<std::int32_t> point_voxel(pixels.size());
    // Neighbouring pixels mostly fall in the same voxel: the previous point's answer saves
    // most of the hash probes.
    std::uint64_t last_key = ~std::uint64_t{0};
    std::int32_t last_voxel = VoxelIndexMap::kMissing;
    for (std::size_t k = 0; k < pixels.size(); ++k) {
      bool inserted = false;
      const std::uint64_t id = index.id(point_key[k]);
      const auto v =
          id == last_key
              ? last_voxel
              : index.findOrInsert(id, static_cast<std::int32_t>(voxel_key.size()), inserted);
      last_key = id;
      last_voxel = v;
      if (inserted) {
        voxel_key.push_back(packVoxelKey(point_key[k]));
        voxel_id.push_back(id);
        voxel_count.push_back(0);
        voxel_support.push_back(0);
      }
      voxel_count[static_cast<std::size_t>(v)] += point_conducts[k];
      voxel_support[static_cast<std::size_t>(v)] |= point_conducts[k] == 0 ? 1 : 0;
      point_voxel[k] = v;
    }

    // 3. Label the 26-connected components of the conducting voxels with union-find; each pair
    //    of neighbours is visited once, through the 13 offsets that come first in (dx, dy, dz).
    const std::int32_t min_points = options_.expansion.min_points_per_voxel;
    const std::size_t nv = voxel_key.size();
    std::vector<std::int32_t> parent(nv);
    for (std::size_t v = 0; v < nv; ++v) parent[v] = static_cast<std::int32_t>(v);
    auto root = [&parent](std::int32_t v) {
      while (parent[static_cast<std::size_t>(v)] != v) {
        const std::int32_t up =
            parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(v)])];
        parent[static_cast<std::size_t>(v)] = up;  // path halving
        v = up;
      }
      return v;
    };
    std::vector<std::uint64_t> forward;
    for (int dx = -1; dx <= 1; ++dx) {
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dz = -1; dz <= 1; ++dz) {
          if (dx > 0 || (dx == 0 && (dy > 0 || (dy == 0 && dz > 0))))
            forward.push_back(index.offset(dx, dy, dz));
        }
      }
    }
    bool any_conducting = false;
    for (std::size_t v = 0; v < nv; ++v) {
      if (voxel_count[v] < min_points) continue;
      any_conducting = true;
      for (std::uint64_t off : forward) {
        const std::int32_t n = index.find(voxel_id[v] + off);
        if (n == VoxelIndexMap::kMissing || voxel_count[static_cast<std::size_t>(n)] < min_points)
          continue;
        const std::int32_t a = root(static_cast<std::int32_t>(v));
        const std::int32_t b = root(n);
        if (a != b) parent[static_cast<std::size_t>(std::max(a, b))] = std::min(a, b);
      }
    }
    if (!any_conducting) {
      out.dropped_reason = "no voxel holds min_points_per_voxel points off the support plane";
      finishDetection(out, options_.voxel_m);
      return out;
    }
    // component[v]: the root of a conducting voxel, -1 for the others.
    std::vector<std::int32_t> component(nv, -1);
    std::vector<std::int64_t> component_points(nv, 0);
    for (std::size_t v = 0; v < nv; ++v) {
      if (voxel_count[v] < min_points) continue;
      component[v] = root(static_cast<std::int32_t>(v));
      component_points[static_cast<std::size_t>(component[v])] += voxel_count[v];
    }

    // 4. The seed's component.
    std::int32_t chosen = static_cast<std::int32_t>(
        std::max_element(component_points.begin(), component_points.end()) -
        component_points.begin());
    if (det.box_only && !paper) {
      // A box holds the background around the object too, often more of it than of the object
      // (a chair, a cup before a wall): the growth starts from the box's centre, as the paper's
      // does, but from the component holding most points of the box's central third rather than
      // from one pixel, which may have no depth or fall in a hole of the object.
      const int bw = det.box.u_max - det.box.u_min + 1;
      const int bh = det.box.v_max - det.box.v_min + 1;
      const int u0 = det.box.u_min + bw / 3, u1 = det.box.u_max - bw / 3;
      const int v0 = det.box.v_min + bh / 3, v1 = det.box.v_max - bh / 3;
      std::vector<std::int64_t> central(nv, 0);
      for (std::size_t k = 0; k < pixels.size(); ++k) {
        const int u = pixels[k] % cloud.width;
        const int v = pixels[k] / cloud.width;
        const std::int32_t c = component[static_cast<std::size_t>(point_voxel[k])];
        if (c >= 0 && point_conducts[k] && u >= u0 && u <= u1 && v >= v0 && v <= v1) {
          ++central[static_cast<std::size_t>(c)];
        }
      }
      const auto best = std::max_element(central.begin(), central.end());
      if (*best > 0) chosen = static_cast<std::int32_t>(best - central.begin());
    }
    if (options_.expansion.seed == ExpansionOptions::Seed::kCentrePixel &&
        filter.usable(centre_pixel)) {
      const Eigen::Vector3f p = cloud.points_C[static_cast<std::size_t>(centre_pixel)] - anchor;
      const std::int32_t seed_voxel = index.findKey(voxelKeyOf(p, kr));
      if (seed_voxel != VoxelIndexMap::kMissing &&
          component[static_cast<std::size_t>(seed_voxel)] >= 0) {
        chosen = component[static_cast<std::size_t>(seed_voxel)];
      } else if (paper) {
        out.dropped_reason = "the growth found no point";
        finishDetection(out, options_.voxel_m);
        return out;
      }
    }

    // 5. Voxels that do not conduct (too few points, or all on the support plane) but lie near
    //    the chosen component join it as leaves: they hold points of the object's rim and of its
    //    contact with the floor, but growth does not continue through them. Rim voxels must touch
    //    the component; floor voxels may lie up to contact_voxels away, the depth noise band in
    //    which the floor and the object's base cannot be told apart.
    if (!paper) {
      const std::int32_t kLeaf = -2;
      for (std::size_t v = 0; v < nv; ++v) {
        if (component[v] != -1) continue;
        const int r = voxel_support[v] ? reach : 1;
        bool near = false;
        for (int dx = -r; dx <= r && !near; ++dx) {
          for (int dy = -r; dy <= r && !near; ++dy) {
            for (int dz = -r; dz <= r && !near; ++dz) {
              const std::int32_t n = index.find(voxel_id[v] + index.offset(dx, dy, dz));
              near =
                  n != VoxelIndexMap::kMissing && component[static_cast<std::size_t>(n)] == chosen;
            }
          }
        }
        if (near) component[v] = kLeaf;
      }
      for (std::size_t v = 0; v < nv; ++v) {
        if (component[v] == kLeaf) component[v] = chosen;
      }
    }

    // 6. Keep the points of the chosen component (on the paper's lattice, those within kr/2 of
    //    a centre), and its voxels (on the paper's lattice, the map-grid cells of its centres).
    out.pixels.reserve(pixels.size());
    out.points_C.reserve(pixels.size());
    for (std::size_t k = 0; k < pixels.size(); ++k) {
      if (component[static_cast<std::size_t>(point_voxel[k])] != chosen) continue;
      if (paper && !point_conducts[k]) continue;
      out.pixels.push_back(pixels[k]);
      out.points_C.push_back(cloud.points_C[static_cast<std::size_t>(pixels[k])]);
    }
    for (std::size_t v = 0; v < nv; ++v) {
      if (component[v] != chosen) continue;
      const VoxelKey k = unpackVoxelKey(voxel_key[v]);
      if (!paper) {
        out.voxels.push_back(k);
        continue;
      }
      // The map-grid cell of lattice point k, computed as expansion-reference and OctoMap do
      // (double, through float), so that points on a cell border fall the same way.
      const Eigen::Vector3f c =
          (seed_d + options_.voxel_m * Eigen::Vector3d(k.x, k.y, k.z)).cast<float>();
      const double inv = 1.0 / options_.voxel_m;
      out.voxels.push_back(VoxelKey{static_cast<std::int32_t>(std::floor(inv * c.x())),
                                    static_cast<std::int32_t>(std::floor(inv * c.y())),
                                    static_cast<std::int32_t>(std::floor(inv * c.z()))});
    }
    finishDetection(out, options_.voxel_m);
    return out;
  }

 private:
  SegmenterOptions options_;
};

}  // namespace

std::unique_ptr<Segmenter> makeExpansionSegmenter(const SegmenterOptions& options) {
  return std::make_unique<ExpansionSegmenter>(options);
}

}  // namespace semmap
