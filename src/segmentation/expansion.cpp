// `expansion`, the production method: the paper's growth through occupied voxels of edge kr,
// done on a voxel hash. All of the detection's points are binned once; the 26-connected
// components of the occupied voxels are labelled by breadth-first search; the component of the
// seed is kept with every point inside it. The seed is robust: by default the component holding
// most of the mask's points, so a seed pixel without depth or in a hole of the object (paper
// section 5) cannot lose the detection.
#include <algorithm>
#include <cmath>

#include "segmentation/methods.h"
#include "segmentation/voxel_hash.h"

namespace semmap {

namespace {

class ExpansionSegmenter final : public Segmenter {
 public:
  explicit ExpansionSegmenter(const SegmenterOptions& o) : options_(o) {}
  std::string_view name() const override { return "expansion"; }
  const SegmenterOptions& options() const override { return options_; }

  Detection3D segment(const OrganizedCloud& cloud, const Detection2D& det,
                      const PointFilter& filter) const override {
    Detection3D out;
    out.instance = det.instance;

    // 1. The detection's usable points and the voxel of each.
    const float inv_voxel = static_cast<float>(1.0 / options_.voxel_m);
    std::vector<std::int32_t> pixels;
    std::vector<std::uint64_t> point_key;
    pixels.reserve(det.pixels.size());
    point_key.reserve(det.pixels.size());
    for (std::int32_t i : det.pixels) {
      if (!filter.usable(i)) continue;
      const Eigen::Vector3f& p = cloud.points_C[static_cast<std::size_t>(i)];
      pixels.push_back(i);
      point_key.push_back(packVoxelKey(VoxelKey{static_cast<std::int32_t>(std::floor(p.x() * inv_voxel)),
                                                static_cast<std::int32_t>(std::floor(p.y() * inv_voxel)),
                                                static_cast<std::int32_t>(std::floor(p.z() * inv_voxel))}));
    }
    if (pixels.empty()) {
      out.dropped_reason = "no usable 3D point in the mask";
      finishDetection(out, options_.voxel_m);
      return out;
    }

    // 2. Bin the points: dense voxel indices with their point counts.
    VoxelIndexMap index(pixels.size());
    std::vector<std::uint64_t> voxel_key;
    std::vector<std::int32_t> voxel_count;
    std::vector<std::int32_t> point_voxel(pixels.size());
    for (std::size_t k = 0; k < pixels.size(); ++k) {
      bool inserted = false;
      const auto v = index.findOrInsert(point_key[k], static_cast<std::int32_t>(voxel_key.size()),
                                        inserted);
      if (inserted) {
        voxel_key.push_back(point_key[k]);
        voxel_count.push_back(0);
      }
      ++voxel_count[static_cast<std::size_t>(v)];
      point_voxel[k] = v;
    }

    // 3. Label the 26-connected components of the occupied voxels.
    const std::int32_t min_points = options_.expansion.min_points_per_voxel;
    const std::size_t nv = voxel_key.size();
    std::vector<std::int32_t> component(nv, -1);
    std::vector<std::int64_t> component_points;
    std::vector<std::int32_t> queue;
    queue.reserve(nv);
    for (std::size_t start = 0; start < nv; ++start) {
      if (component[start] >= 0 || voxel_count[start] < min_points) continue;
      const auto label = static_cast<std::int32_t>(component_points.size());
      component_points.push_back(0);
      component[start] = label;
      queue.clear();
      queue.push_back(static_cast<std::int32_t>(start));
      for (std::size_t head = 0; head < queue.size(); ++head) {
        const auto v = static_cast<std::size_t>(queue[head]);
        component_points.back() += voxel_count[v];
        const VoxelKey c = unpackVoxelKey(voxel_key[v]);
        for (int dx = -1; dx <= 1; ++dx) {
          for (int dy = -1; dy <= 1; ++dy) {
            for (int dz = -1; dz <= 1; ++dz) {
              if (dx == 0 && dy == 0 && dz == 0) continue;
              const std::int32_t n = index.find(packVoxelKey({c.x + dx, c.y + dy, c.z + dz}));
              if (n == VoxelIndexMap::kMissing) continue;
              const auto nu = static_cast<std::size_t>(n);
              if (component[nu] >= 0 || voxel_count[nu] < min_points) continue;
              component[nu] = label;
              queue.push_back(n);
            }
          }
        }
      }
    }
    if (component_points.empty()) {
      out.dropped_reason = "no voxel holds min_points_per_voxel points";
      finishDetection(out, options_.voxel_m);
      return out;
    }

    // 4. The seed's component.
    std::int32_t chosen = static_cast<std::int32_t>(
        std::max_element(component_points.begin(), component_points.end()) -
        component_points.begin());
    if (options_.expansion.seed == ExpansionOptions::Seed::kCentrePixel) {
      const int u = (det.box.u_min + det.box.u_max) / 2;
      const int v = (det.box.v_min + det.box.v_max) / 2;
      const std::int32_t centre = v * cloud.width + u;
      if (filter.usable(centre)) {
        const Eigen::Vector3f& p = cloud.points_C[static_cast<std::size_t>(centre)];
        const std::int32_t cv =
            index.find(packVoxelKey(voxelKeyOf(p, static_cast<float>(options_.voxel_m))));
        if (cv != VoxelIndexMap::kMissing && component[static_cast<std::size_t>(cv)] >= 0) {
          chosen = component[static_cast<std::size_t>(cv)];
        }
      }
    }

    // 5. Sparse voxels touching the chosen component join it as leaves: they hold points of the
    //    object's rim, but growth does not continue through them.
    if (min_points > 1) {
      const std::int32_t kLeaf = -2;
      for (std::size_t v = 0; v < nv; ++v) {
        if (voxel_count[v] >= min_points) continue;
        const VoxelKey c = unpackVoxelKey(voxel_key[v]);
        bool touches = false;
        for (int dx = -1; dx <= 1 && !touches; ++dx) {
          for (int dy = -1; dy <= 1 && !touches; ++dy) {
            for (int dz = -1; dz <= 1 && !touches; ++dz) {
              const std::int32_t n = index.find(packVoxelKey({c.x + dx, c.y + dy, c.z + dz}));
              touches = n != VoxelIndexMap::kMissing && component[static_cast<std::size_t>(n)] == chosen;
            }
          }
        }
        if (touches) component[v] = kLeaf;
      }
      for (std::size_t v = 0; v < nv; ++v) {
        if (component[v] == kLeaf) component[v] = chosen;
      }
    }

    // 6. Keep the points of the chosen component, and its voxels.
    out.pixels.reserve(pixels.size());
    out.points_C.reserve(pixels.size());
    for (std::size_t k = 0; k < pixels.size(); ++k) {
      if (component[static_cast<std::size_t>(point_voxel[k])] != chosen) continue;
      out.pixels.push_back(pixels[k]);
      out.points_C.push_back(cloud.points_C[static_cast<std::size_t>(pixels[k])]);
    }
    for (std::size_t v = 0; v < nv; ++v) {
      if (component[v] == chosen) out.voxels.push_back(unpackVoxelKey(voxel_key[v]));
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
