// `expansion-reference`: Algorithm 1 of the paper as its authors run it, for tests and benchmarks.
// A PCL KD-tree holds the detection's points; the growth starts at the 3D point of the pixel in
// the centre of the detection's box (the detection is dropped when that pixel has no depth),
// searches a ball of radius kr/2 around each lattice point, and on success inserts the point into
// a ColorOcTree of resolution kr with the detection score as log-odds and steps by kr in all 26
// directions (dx, dy, dz in {-kr, 0, kr}); a branch stops where the octree already has the cell.
// The only change to the paper is that the recursion runs on an explicit stack, so that a large
// object cannot overflow the call stack. Kept points are those the radius searches found; the
// voxels are the inserted octree cells (the lattice points' cells, O_t of the paper).
#include <algorithm>
#include <cmath>
#include <vector>

#include <octomap/ColorOcTree.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "segmentation/methods.h"

namespace semmap {

namespace {

class ExpansionReferenceSegmenter final : public Segmenter {
 public:
  explicit ExpansionReferenceSegmenter(const SegmenterOptions& o) : options_(o) {}
  std::string_view name() const override { return "expansion-reference"; }
  const SegmenterOptions& options() const override { return options_; }

  Detection3D segment(const OrganizedCloud& cloud, const Detection2D& det,
                      const PointFilter& filter) const override {
    Detection3D out;
    out.instance = det.instance;
    if (det.pixels.empty()) {
      out.dropped_reason = "empty mask";
      finishDetection(out, options_.voxel_m);
      return out;
    }
    const int cu = (det.box.u_min + det.box.u_max) / 2;
    const int cv = (det.box.v_min + det.box.v_max) / 2;
    const std::int32_t centre = cv * cloud.width + cu;
    if (!filter.usable(centre)) {
      out.dropped_reason = "the pixel at the centre of the box has no usable depth";
      finishDetection(out, options_.voxel_m);
      return out;
    }

    auto detection_cloud = pcl::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
    std::vector<std::int32_t> pixels;
    for (std::int32_t i : det.pixels) {
      if (!filter.usable(i)) continue;
      const Eigen::Vector3f& p = cloud.points_C[static_cast<std::size_t>(i)];
      detection_cloud->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
      pixels.push_back(i);
    }
    if (pixels.empty()) {
      out.dropped_reason = "no usable 3D point in the mask";
      finishDetection(out, options_.voxel_m);
      return out;
    }
    pcl::KdTreeFLANN<pcl::PointXYZ> kdtree;
    kdtree.setInputCloud(detection_cloud);

    const double kr = options_.voxel_m;
    octomap::ColorOcTree tree(kr);
    const float log_odds = octomap::logodds(std::clamp(det.instance.score, 0.01f, 0.99f));
    const Eigen::Vector3f seed = cloud.points_C[static_cast<std::size_t>(centre)];

    std::vector<std::uint8_t> found(pixels.size(), 0);
    // Lattice points are kept as integer steps from the seed, so that a point reached along
    // different paths has the same coordinates (accumulated sums would differ in the last bit
    // and, on quantized depths, fall on either side of a cell border).
    const Eigen::Vector3d seed_d = seed.cast<double>();
    std::vector<Eigen::Vector3i> stack{Eigen::Vector3i::Zero()};
    std::vector<int> neighbours;
    std::vector<float> sq_distances;
    while (!stack.empty()) {
      const Eigen::Vector3i step = stack.back();
      stack.pop_back();
      const Eigen::Vector3d p = seed_d + kr * step.cast<double>();
      const octomap::point3d q(static_cast<float>(p.x()), static_cast<float>(p.y()),
                               static_cast<float>(p.z()));
      if (tree.search(q) != nullptr) continue;
      const pcl::PointXYZ query(q.x(), q.y(), q.z());
      if (kdtree.radiusSearch(query, kr / 2.0, neighbours, sq_distances) <= 0) continue;
      for (int n : neighbours) found[static_cast<std::size_t>(n)] = 1;
      octomap::ColorOcTreeNode* node = tree.updateNode(q, log_odds);
      if (node == nullptr) continue;  // outside the octree's range: nothing to grow into
      node->setColor(0, 0, 0);        // the class colour is set where O_t is written
      for (int dx = -1; dx <= 1; ++dx) {
        for (int dy = -1; dy <= 1; ++dy) {
          for (int dz = -1; dz <= 1; ++dz) {
            if (dx == 0 && dy == 0 && dz == 0) continue;
            const Eigen::Vector3i next = step + Eigen::Vector3i(dx, dy, dz);
            const Eigen::Vector3d n = seed_d + kr * next.cast<double>();
            const octomap::point3d nq(static_cast<float>(n.x()), static_cast<float>(n.y()),
                                      static_cast<float>(n.z()));
            if (tree.search(nq) == nullptr) stack.push_back(next);
          }
        }
      }
    }

    for (std::size_t k = 0; k < pixels.size(); ++k) {
      if (!found[k]) continue;
      const auto& p = detection_cloud->points[k];
      out.pixels.push_back(pixels[k]);
      out.points_C.emplace_back(p.x, p.y, p.z);
    }
    // OctoMap prunes eight equal siblings into their parent; expand them back into cells.
    tree.expand();
    for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
      const octomap::OcTreeKey key = it.getKey();
      // OctoMap keys are cell indices offset by 2^15 on the same origin-aligned grid.
      out.voxels.push_back(VoxelKey{static_cast<std::int32_t>(key[0]) - 32768,
                                    static_cast<std::int32_t>(key[1]) - 32768,
                                    static_cast<std::int32_t>(key[2]) - 32768});
    }
    if (out.points_C.empty()) out.dropped_reason = "the growth found no point";
    finishDetection(out, options_.voxel_m);
    return out;
  }

 private:
  SegmenterOptions options_;
};

}  // namespace

std::unique_ptr<Segmenter> makeExpansionReferenceSegmenter(const SegmenterOptions& options) {
  return std::make_unique<ExpansionReferenceSegmenter>(options);
}

}  // namespace semmap
