#include "semmap/mapping/objects.h"

#include <limits>

#include <gtest/gtest.h>

#include "semmap/mapping/semantic_map.h"

using namespace semmap;

namespace {

FusionOptions fiveCm() {
  FusionOptions o;
  o.voxel_m = 0.05;
  return o;
}

// Fills the cells [x0, x1] x [y0, y1] x [z0, z1] with class `c` at probability p.
void fill(SemanticMap& map, ClassId c, float p, VoxelKey lo, VoxelKey hi) {
  for (int x = lo.x; x <= hi.x; ++x) {
    for (int y = lo.y; y <= hi.y; ++y) {
      for (int z = lo.z; z <= hi.z; ++z) map.setProbability({x, y, z}, c, p);
    }
  }
}

}  // namespace

TEST(ObjectTracker, SeparateGroupsOfOneClassAreTwoObjectsAndStayTwoWhenTheyTouch) {
  SemanticMap map(fiveCm());
  const ClassId bottle = map.classId("bottle");
  fill(map, bottle, 0.8f, {0, 0, 0}, {1, 1, 3});
  fill(map, bottle, 0.8f, {3, 0, 0}, {4, 1, 3});  // one empty cell in between
  ObjectTracker tracker;
  ASSERT_EQ(tracker.update(map, 1, 0.0).size(), 2u);
  // A bridge makes them 26-connected: objects that touch stay apart (before instances they
  // merged); the bridge joins the one it touches most, the first on a tie.
  fill(map, bottle, 0.8f, {2, 0, 3}, {2, 0, 3});
  ASSERT_EQ(tracker.update(map, 2, 0.1).size(), 2u);
  EXPECT_EQ(tracker.objects()[0].voxels, 2u * 2 * 4 + 1);
  EXPECT_EQ(tracker.objects()[1].voxels, 2u * 2 * 4);
  EXPECT_EQ(map.find({2, 0, 3})->object, tracker.objects()[0].id);
}

TEST(ObjectTracker, ClassesDoNotMerge) {
  SemanticMap map(fiveCm());
  fill(map, map.classId("cup"), 0.8f, {0, 0, 0}, {1, 1, 1});
  fill(map, map.classId("bottle"), 0.8f, {2, 0, 0}, {3, 1, 1});
  ObjectTracker tracker;
  const auto& objects = tracker.update(map, 1, 0.0);
  ASSERT_EQ(objects.size(), 2u);
  EXPECT_NE(objects[0].class_name, objects[1].class_name);
}

TEST(ObjectTracker, WeakGroupsAndTinyGroupsAreNoObjects) {
  SemanticMap map(fiveCm());  // min_probability 0.15, core 0.3, min_object_voxels 3
  const ClassId cup = map.classId("cup");
  fill(map, cup, 0.25f, {0, 0, 0}, {3, 3, 3});   // never reaches the core probability
  fill(map, cup, 0.9f, {10, 0, 0}, {10, 0, 1});  // two cells only
  fill(map, cup, 0.1f, {20, 0, 0}, {22, 2, 2});  // below min_probability
  ObjectTracker tracker;
  EXPECT_TRUE(tracker.update(map, 1, 0.0).empty());
  // One strong cell makes the weak group an object, all of it.
  map.setProbability({1, 1, 1}, cup, 0.35f);
  const auto& objects = tracker.update(map, 2, 0.0);
  ASSERT_EQ(objects.size(), 1u);
  EXPECT_EQ(objects[0].voxels, 64u);
  EXPECT_EQ(map.find({1, 1, 1})->object, objects[0].id);
  EXPECT_EQ(map.find({10, 0, 0})->object, 0u);
}

TEST(ObjectTracker, CentroidIsProbabilityWeightedAndBoxIgnoresTheFringe) {
  SemanticMap map(fiveCm());
  const ClassId oven = map.classId("oven");
  fill(map, oven, 0.8f, {0, 0, 0}, {4, 4, 4});  // 125 cells, mass 100
  map.setProbability({5, 2, 2}, oven, 0.2f);    // fringe cell: 0.2 % of the mass
  ObjectTracker tracker;
  const auto& objects = tracker.update(map, 1, 0.0);
  ASSERT_EQ(objects.size(), 1u);
  const SemanticObject& o = objects[0];
  EXPECT_EQ(o.voxels, 126u);
  EXPECT_NEAR(o.box.min.x(), 0.0f, 1e-5);
  EXPECT_NEAR(o.box.max.x(), 0.25f, 1e-5);  // the fringe cell at x = [0.25, 0.30) is left out
  EXPECT_NEAR(o.box.max.z(), 0.25f, 1e-5);
  const float expected_x = (100.0f * 0.125f + 0.2f * 0.275f) / 100.2f;
  EXPECT_NEAR(o.centroid.x(), expected_x, 1e-4);
  EXPECT_NEAR(o.centroid.y(), 0.125f, 1e-4);
  EXPECT_NEAR(o.confidence, 100.2f / 126.0f, 1e-4);
}

TEST(ObjectTracker, IdsStayStableWhileObjectsGrowAppearAndVanish) {
  SemanticMap map(fiveCm());
  const ClassId chair = map.classId("chair");
  fill(map, chair, 0.8f, {0, 0, 0}, {2, 2, 2});
  fill(map, chair, 0.8f, {10, 0, 0}, {12, 2, 2});
  ObjectTracker tracker;
  tracker.update(map, 1, 1.0);
  const std::uint32_t a = map.find({0, 0, 0})->object;
  const std::uint32_t b = map.find({10, 0, 0})->object;
  ASSERT_NE(a, 0u);
  ASSERT_NE(b, 0u);
  ASSERT_NE(a, b);

  // A grows, a third one appears: A and B keep their ids, the new one gets a fresh id.
  fill(map, chair, 0.8f, {3, 0, 0}, {4, 2, 2});
  fill(map, chair, 0.8f, {20, 0, 0}, {21, 1, 1});
  tracker.update(map, 2, 2.0);
  EXPECT_EQ(map.find({4, 0, 0})->object, a);
  EXPECT_EQ(map.find({10, 0, 0})->object, b);
  const std::uint32_t c = map.find({20, 0, 0})->object;
  EXPECT_NE(c, 0u);
  EXPECT_NE(c, a);
  EXPECT_NE(c, b);
  ASSERT_NE(tracker.find(a), nullptr);
  EXPECT_EQ(tracker.find(a)->first_seen, 1.0);
  EXPECT_EQ(tracker.find(c)->first_seen, 2.0);

  // A bridge between A and B joins one of them (A, on the tie of their contacts); both keep
  // their ids (before instances they merged into A).
  fill(map, chair, 0.8f, {5, 1, 1}, {9, 1, 1});
  tracker.update(map, 3, 3.0);
  EXPECT_EQ(map.find({10, 0, 0})->object, b);
  EXPECT_EQ(map.find({7, 1, 1})->object, a);
  ASSERT_NE(tracker.find(b), nullptr);
  EXPECT_EQ(tracker.find(a)->voxels, 45u + 5u);
  EXPECT_EQ(tracker.objects().size(), 3u);
}

TEST(ObjectTracker, RestoredObjectsKeepTheirIds) {
  SemanticMap map(fiveCm());
  fill(map, map.classId("tv"), 0.9f, {0, 0, 0}, {2, 0, 2});
  ObjectTracker first;
  first.update(map, 1, 0.0);
  ASSERT_EQ(first.objects().size(), 1u);
  SemanticObject saved = first.objects()[0];
  saved.id = 41;
  saved.observations = 7;
  map.forEach([&](const VoxelKey& k, const MapCell&) { map.setObject(k, 41); });
  ObjectTracker second;
  second.restore({saved}, 42);
  const auto& objects = second.update(map, 2, 1.0);
  ASSERT_EQ(objects.size(), 1u);
  EXPECT_EQ(objects[0].id, 41u);
  EXPECT_EQ(objects[0].observations, 7u);  // no cell was observed in frame 2
  EXPECT_EQ(second.nextId(), 42u);
}

TEST(ObjectQueries, FilterByClassRegionAndConfidence) {
  std::vector<SemanticObject> objects(3);
  objects[0].id = 1;
  objects[0].class_name = "cup";
  objects[0].confidence = 0.9f;
  objects[0].box.extend({0, 0, 0});
  objects[0].box.extend({0.1f, 0.1f, 0.1f});
  objects[1] = objects[0];
  objects[1].id = 2;
  objects[1].box = Aabb{};
  objects[1].box.extend({5, 5, 0});
  objects[1].box.extend({5.1f, 5.1f, 0.1f});
  objects[2] = objects[0];
  objects[2].id = 3;
  objects[2].class_name = "bottle";
  objects[2].confidence = 0.3f;

  ObjectFilter f;
  f.class_name = "Cup";  // normalized
  EXPECT_EQ(filterObjects(objects, f).size(), 2u);
  Aabb region;
  region.extend({4, 4, -1});
  region.extend({6, 6, 1});
  f.region = region;
  const auto in_region = filterObjects(objects, f);
  ASSERT_EQ(in_region.size(), 1u);
  EXPECT_EQ(in_region[0].id, 2u);
  ObjectFilter confident;
  confident.min_confidence = 0.5f;
  EXPECT_EQ(filterObjects(objects, confident).size(), 2u);
}

TEST(ObjectQueries, NearestOfAClass) {
  std::vector<SemanticObject> objects(3);
  objects[0] = {1, "oven", {2, 0, 0.3f}, {}, 0.9f, 10, 3, 0, 0};
  objects[1] = {2, "oven", {-1, 0, 0.3f}, {}, 0.4f, 10, 3, 0, 0};
  objects[2] = {3, "tv", {0.1f, 0, 0.3f}, {}, 0.9f, 10, 3, 0, 0};
  auto near = nearestObject(objects, "oven", Eigen::Vector3f(0, 0, 0.3f));
  ASSERT_TRUE(near.has_value());
  EXPECT_EQ(near->first.id, 2u);
  EXPECT_NEAR(near->second, 1.0, 1e-6);
  near = nearestObject(objects, "oven", Eigen::Vector3f(0, 0, 0.3f), 0.5f);
  ASSERT_TRUE(near.has_value());
  EXPECT_EQ(near->first.id, 1u);
  EXPECT_FALSE(nearestObject(objects, "sink", Eigen::Vector3f::Zero()).has_value());
}

TEST(ObjectQueries, WhatIsAtAPoint) {
  SemanticMap map(fiveCm());
  const ClassId cup = map.classId("cup");
  const ClassId bowl = map.classId("bowl");
  fill(map, cup, 0.7f, {0, 0, 0}, {2, 2, 2});
  map.setProbability({1, 1, 1}, bowl, 0.2f);
  ObjectTracker tracker;
  tracker.update(map, 1, 0.0);
  const PointQuery q = queryPoint(map, Eigen::Vector3f(0.07f, 0.06f, 0.08f));
  EXPECT_EQ(q.key, (VoxelKey{1, 1, 1}));
  ASSERT_TRUE(q.occupied);
  ASSERT_EQ(q.classes.size(), 2u);
  EXPECT_EQ(q.classes[0].first, "cup");
  EXPECT_FLOAT_EQ(q.classes[0].second, 0.7f);
  EXPECT_EQ(q.classes[1].first, "bowl");
  EXPECT_EQ(q.object, tracker.objects().at(0).id);
  EXPECT_FALSE(queryPoint(map, Eigen::Vector3f(1, 1, 1)).occupied);
}

TEST(ObjectTracker, AnIdGoesToTheGroupHoldingMostOfItsCells) {
  SemanticMap map(fiveCm());
  const ClassId chair = map.classId("chair");
  fill(map, chair, 0.8f, {0, 0, 0}, {5, 4, 4});    // C1: 150 cells that were object 1
  fill(map, chair, 0.8f, {10, 0, 0}, {13, 4, 4});  // C2: 100 cells of object 1 ...
  fill(map, chair, 0.8f, {14, 0, 0}, {14, 0, 0});  // ... and one of object 2
  fill(map, chair, 0.8f, {20, 0, 0}, {21, 1, 1});  // C3: 8 cells of object 2
  map.forEach([&](const VoxelKey& k, const MapCell&) { map.setObject(k, k.x >= 14 ? 2u : 1u); });
  SemanticObject one, two;
  one.id = 1;
  one.class_name = "chair";
  two.id = 2;
  two.class_name = "chair";
  ObjectTracker tracker;
  tracker.restore({one, two}, 3);
  tracker.update(map, 1, 0.0);
  EXPECT_EQ(map.find({0, 0, 0})->object, 1u);
  EXPECT_EQ(map.find({20, 0, 0})->object, 2u);  // not taken by C2 through its one cell
  EXPECT_EQ(map.find({10, 0, 0})->object, 3u);  // the split-off part is a new object
}

TEST(ObjectQueries, PointsOutsideTheMapsRangeHoldNothing) {
  SemanticMap map(fiveCm());
  map.setProbability({0, 0, 0}, map.classId("cup"), 0.7f);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  EXPECT_FALSE(queryPoint(map, Eigen::Vector3f(nan, 0, 0)).occupied);
  EXPECT_FALSE(queryPoint(map, Eigen::Vector3f(1e9f, 0, 0)).occupied);
  EXPECT_EQ(map.at(Eigen::Vector3f(0, nan, 0)), nullptr);
  EXPECT_NE(map.at(Eigen::Vector3f(0.01f, 0.01f, 0.01f)), nullptr);
}
