// The localization's kd-tree search gives PCL's answers: the same neighbours, in the same
// order, at the same squared distances, with and without an index list, and for k beyond the
// cloud's size.
#include "direct_kdtree.h"

#include <random>

#include <gtest/gtest.h>
#include <pcl/point_cloud.h>

using namespace semmap;

namespace {

pcl::PointCloud<pcl::PointXYZ>::Ptr randomCloud(std::size_t n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-2.0f, 2.0f);
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  for (std::size_t i = 0; i < n; ++i) cloud->push_back(pcl::PointXYZ(u(rng), u(rng), u(rng)));
  return cloud;
}

void expectSameAnswers(const pcl::search::KdTree<pcl::PointXYZ>& pcl_tree,
                       const DirectKdTree& direct, int k) {
  const auto queries = randomCloud(200, 99);
  for (const pcl::PointXYZ& q : *queries) {
    pcl::Indices a, b;
    std::vector<float> da, db;
    const int na = pcl_tree.nearestKSearch(q, k, a, da);
    const int nb = direct.nearestKSearch(q, k, b, db);
    ASSERT_EQ(na, nb);
    ASSERT_EQ(a, b);
    ASSERT_EQ(da, db);
  }
}

}  // namespace

TEST(DirectKdTree, GivesPclsNeighboursInOrder) {
  const auto cloud = randomCloud(3000, 7);
  pcl::search::KdTree<pcl::PointXYZ> pcl_tree;
  pcl_tree.setInputCloud(cloud);
  DirectKdTree direct;
  direct.setInputCloud(cloud);
  for (const int k : {1, 5, 20}) expectSameAnswers(pcl_tree, direct, k);
}

TEST(DirectKdTree, KeepsTheIndicesOfAnIndexListAndClampsK) {
  const auto cloud = randomCloud(400, 3);
  (*cloud)[4].x = std::nanf("");  // in the list, skipped by both
  pcl::IndicesPtr indices(new pcl::Indices);
  for (int i = 1; i < 400; i += 3) indices->push_back(i);
  pcl::search::KdTree<pcl::PointXYZ> pcl_tree;
  pcl_tree.setInputCloud(cloud, indices);
  DirectKdTree direct;
  direct.setInputCloud(cloud, indices);
  expectSameAnswers(pcl_tree, direct, 4);
  // More neighbours asked than there are points: all of them, nearest first.
  pcl::Indices got;
  std::vector<float> d2;
  EXPECT_EQ(direct.nearestKSearch(pcl::PointXYZ(0, 0, 0), 1000, got, d2),
            static_cast<int>(indices->size()) - 1);
  EXPECT_TRUE(std::is_sorted(d2.begin(), d2.end()));
}
