// A kd-tree search for PCL's registration that asks FLANN's index directly (private to the
// localization library: it carries PCL types).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <memory>
#include <vector>

#include <flann/algorithms/dist.h>
#include <flann/algorithms/kdtree_single_index.h>
#include <flann/util/result_set.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>

namespace semmap {

// PCL's kd-tree search answers a query of one point through FLANN's batch search, which opens
// an OpenMP parallel region for every query: with one thread still, its set-up and futex calls
// cost about ten times the search itself. ICP, GICP and the normals all ask one point at a
// time, so this search asks FLANN's index directly. It builds the same index as PCL (one
// kd-tree, at most 15 points a leaf) and gives the same answers; every other search (radius,
// by index) stays PCL's.
class DirectKdTree : public pcl::search::KdTree<pcl::PointXYZ> {
 public:
  using Base = pcl::search::KdTree<pcl::PointXYZ>;
  using Ptr = std::shared_ptr<DirectKdTree>;

  void setInputCloud(const PointCloudConstPtr& cloud,
                     const IndicesConstPtr& indices = IndicesConstPtr()) override {
    Base::setInputCloud(cloud, indices);
    xyz_.clear();
    ids_.clear();
    index_.reset();
    auto add = [&](pcl::index_t i) {
      const pcl::PointXYZ& p = (*cloud)[static_cast<std::size_t>(i)];
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) return;
      xyz_.insert(xyz_.end(), {p.x, p.y, p.z});
      ids_.push_back(i);
    };
    if (indices) {
      for (const pcl::index_t i : *indices) add(i);
    } else {
      for (std::size_t i = 0; i < cloud->size(); ++i) add(static_cast<pcl::index_t>(i));
    }
    if (ids_.empty()) return;
    index_ = std::make_unique<Index>(flann::Matrix<float>(xyz_.data(), ids_.size(), 3),
                                     flann::KDTreeSingleIndexParams(15));
    index_->buildIndex();
  }

  int nearestKSearch(const pcl::PointXYZ& point, int k, pcl::Indices& k_indices,
                     std::vector<float>& k_sqr_distances) const override {
    k_indices.clear();
    k_sqr_distances.clear();
    if (!index_ || k <= 0) return 0;
    const std::size_t n = std::min(static_cast<std::size_t>(k), ids_.size());
    flann::KNNSimpleResultSet<float> result(n);
    const float query[3] = {point.x, point.y, point.z};
    index_->findNeighbors(result, query, flann::SearchParams());
    std::vector<std::size_t> found(n);
    k_sqr_distances.resize(n);
    result.copy(found.data(), k_sqr_distances.data(), n);
    const std::size_t count = result.size();
    k_sqr_distances.resize(count);
    k_indices.resize(count);
    for (std::size_t i = 0; i < count; ++i) k_indices[i] = ids_[found[i]];
    return static_cast<int>(count);
  }

 private:
  using Index = flann::KDTreeSingleIndex<flann::L2_Simple<float>>;
  std::vector<float> xyz_;
  std::vector<pcl::index_t> ids_;
  std::unique_ptr<Index> index_;
};

}  // namespace semmap
