// Instance association in the fusion (semantic_map.h) and the objects it gives (objects.h):
// detections fused frame by frame, each with its N noisy poses, then grouped.
#include <cmath>
#include <cstdint>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "mapping_test_util.h"
#include "semmap/mapping/objects.h"
#include "semmap/mapping/semantic_map.h"
#include "test_util.h"

using namespace semmap;

namespace {

constexpr float kVoxel = 0.05f;

// The centres of the cells [lo, hi] (inclusive) of a 5 cm grid, with a second point a quarter
// cell off each, as a detection's segmentation voxels would give.
std::vector<Eigen::Vector3f> boxPoints(VoxelKey lo, VoxelKey hi) {
  std::vector<Eigen::Vector3f> out;
  for (int x = lo.x; x <= hi.x; ++x) {
    for (int y = lo.y; y <= hi.y; ++y) {
      for (int z = lo.z; z <= hi.z; ++z) {
        const Eigen::Vector3f c((x + 0.5f) * kVoxel, (y + 0.5f) * kVoxel, (z + 0.5f) * kVoxel);
        out.push_back(c);
        out.push_back(c + Eigen::Vector3f(0.25f, 0.25f, 0.25f) * kVoxel);
      }
    }
  }
  return out;
}

ObservedDetection detection(const std::string& cls, std::vector<Eigen::Vector3f> points,
                            float score = 0.9f) {
  ObservedDetection d;
  d.class_name = cls;
  d.score = score;
  d.points_S = std::move(points);
  return d;
}

// Ten poses that move everything by up to 3 cm along x and y: the blur of a declared pose noise,
// which carries each detection over the face where two boxes touch.
std::vector<Eigen::Isometry3d> noisyPoses() {
  std::vector<Eigen::Isometry3d> poses;
  const double offsets[][2] = {{0, 0},         {0.03, 0},    {-0.03, 0},    {0, 0.03},
                               {0, -0.03},     {0.02, 0.02}, {-0.02, 0.02}, {0.02, -0.02},
                               {-0.02, -0.02}, {0.01, -0.01}};
  for (const auto& o : offsets) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = Eigen::Vector3d(o[0], o[1], 0.0);
    poses.push_back(T);
  }
  return poses;
}

FrameUpdate frame(std::uint32_t sequence, std::vector<ObservedDetection> detections) {
  FrameUpdate f;
  f.sequence = sequence;
  f.stamp = 0.1 * sequence;
  f.samples_map_sensor = noisyPoses();
  f.detections = std::move(detections);
  return f;
}

Aabb boxOfCells(VoxelKey lo, VoxelKey hi) {
  Aabb b;
  b.extend(Eigen::Vector3f(lo.x, lo.y, lo.z) * kVoxel);
  b.extend(Eigen::Vector3f(hi.x + 1, hi.y + 1, hi.z + 1) * kVoxel);
  return b;
}

bool inside(const Eigen::Vector3f& p, const Aabb& b) {
  return (p.array() >= b.min.array()).all() && (p.array() <= b.max.array()).all();
}

// The objects of class `cls`.
std::vector<SemanticObject> ofClass(const std::vector<SemanticObject>& objects,
                                    const std::string& cls) {
  std::vector<SemanticObject> out;
  for (const SemanticObject& o : objects) {
    if (o.class_name == cls) out.push_back(o);
  }
  return out;
}

// Fuses and regroups one frame.
const std::vector<SemanticObject>& step(SemanticMap& map, ObjectTracker& tracker,
                                        const FrameUpdate& f) {
  auto r = map.integrate(f);
  EXPECT_TRUE(r.ok()) << r.error().message;
  return tracker.update(map, f.sequence, f.stamp);
}

// A camera at the origin looking down +z at a wall 2.05 m away, wide enough (fx = 100) to see
// every box of these tests: cells at z [2.00, 2.05) are at its surface and decay when no
// detection reaches them.
struct WallView {
  static constexpr int kW = 200;
  static constexpr int kH = 150;
  OrganizedCloud cloud = test::makeCloud(kW, kH, [](int, int) { return 2.05f; });
  PinholeIntrinsics K;
  WallView() {
    K.width = kW;
    K.height = kH;
    K.fx = 100.0;
    K.fy = 100.0;
    K.cx = (kW - 1) / 2.0;
    K.cy = (kH - 1) / 2.0;
  }
  FrameUpdate frame(std::uint32_t sequence, std::vector<ObservedDetection> detections) const {
    FrameUpdate f = ::frame(sequence, std::move(detections));
    f.samples_map_sensor.clear();  // the exact pose, so that nothing is blurred off the wall
    f.cloud = &cloud;
    f.intrinsics = K;
    return f;
  }
};

}  // namespace

TEST(Instances, TwoTouchingBoxesSeenAsTwoDetectionsStayTwo) {
  SemanticMap map(test::testOptions());
  ObjectTracker tracker;
  const VoxelKey a_lo{0, 0, 20}, a_hi{3, 3, 23};
  const VoxelKey b_lo{4, 0, 20}, b_hi{7, 3, 23};  // face to face with a at x = 0.20
  for (std::uint32_t s = 1; s <= 12; ++s) {
    step(map, tracker,
         frame(s, {detection("chair", boxPoints(a_lo, a_hi)),
                   detection("chair", boxPoints(b_lo, b_hi))}));
  }
  const auto chairs = ofClass(tracker.objects(), "chair");
  ASSERT_EQ(chairs.size(), 2u);
  const Aabb a = boxOfCells(a_lo, a_hi), b = boxOfCells(b_lo, b_hi);
  const bool a_first = chairs[0].centroid.x() < chairs[1].centroid.x();
  const SemanticObject& oa = chairs[a_first ? 0 : 1];
  const SemanticObject& ob = chairs[a_first ? 1 : 0];
  EXPECT_TRUE(inside(oa.centroid, a)) << oa.centroid.transpose();
  EXPECT_TRUE(inside(ob.centroid, b)) << ob.centroid.transpose();
  // The cells along the touching faces belong to their own box's object.
  EXPECT_EQ(map.find(VoxelKey{3, 1, 21})->object, oa.id);
  EXPECT_EQ(map.find(VoxelKey{4, 1, 21})->object, ob.id);
  // Ids stay as they were once both were objects.
  const std::uint32_t ida = oa.id, idb = ob.id;
  for (std::uint32_t s = 13; s <= 16; ++s) {
    step(map, tracker,
         frame(s, {detection("chair", boxPoints(a_lo, a_hi)),
                   detection("chair", boxPoints(b_lo, b_hi))}));
  }
  ASSERT_EQ(tracker.objects().size(), 2u);
  EXPECT_NE(tracker.find(ida), nullptr);
  EXPECT_NE(tracker.find(idb), nullptr);
}

TEST(Instances, OneDetectionThatSpansBothMakesOneObject) {
  // The same two boxes seen as one detection: one object, as before instances.
  SemanticMap map(test::testOptions());
  ObjectTracker tracker;
  for (std::uint32_t s = 1; s <= 8; ++s) {
    step(map, tracker, frame(s, {detection("chair", boxPoints({0, 0, 20}, {7, 3, 23}))}));
  }
  ASSERT_EQ(tracker.objects().size(), 1u);
  EXPECT_TRUE(inside(tracker.objects()[0].centroid, boxOfCells({0, 0, 20}, {7, 3, 23})));
}

TEST(Instances, OneBoxSeenInHalvesOverSeveralFramesBecomesOne) {
  SemanticMap map(test::testOptions());
  ObjectTracker tracker;
  const VoxelKey lo{0, 0, 20}, mid_lo{4, 0, 20}, mid_hi{3, 3, 23}, hi{7, 3, 23};
  std::uint32_t s = 0;
  // First its left half, then its right half, each for a few frames: two objects so far, since
  // nothing has shown that they are one.
  for (int i = 0; i < 5; ++i) {
    ++s;
    step(map, tracker, frame(s, {detection("table", boxPoints(lo, mid_hi))}));
  }
  for (int i = 0; i < 5; ++i) {
    ++s;
    step(map, tracker, frame(s, {detection("table", boxPoints(mid_lo, hi))}));
  }
  ASSERT_EQ(tracker.objects().size(), 2u);
  const std::set<std::uint32_t> halves{tracker.objects()[0].id, tracker.objects()[1].id};
  // Then whole, frame after frame: the detections that span both merge them into one.
  for (int i = 0; i < 12; ++i) {
    ++s;
    step(map, tracker, frame(s, {detection("table", boxPoints(lo, hi))}));
  }
  ASSERT_EQ(tracker.objects().size(), 1u);
  const SemanticObject& table = tracker.objects()[0];
  EXPECT_EQ(halves.count(table.id), 1u) << "the merged object keeps one of the halves' ids";
  EXPECT_TRUE(inside(table.centroid, boxOfCells({3, 0, 20}, {4, 3, 23})))
      << table.centroid.transpose();
  // Every cell of the box belongs to it.
  for (int x = 0; x <= 7; ++x) EXPECT_EQ(map.find(VoxelKey{x, 1, 21})->object, table.id) << x;
}

TEST(Instances, OneSpanningDetectionDoesNotMergeTwoObjects) {
  SemanticMap map(test::testOptions());
  ObjectTracker tracker;
  const VoxelKey a_lo{0, 0, 20}, a_hi{3, 3, 23}, b_lo{4, 0, 20}, b_hi{7, 3, 23};
  std::uint32_t s = 0;
  for (; s < 10;) {
    ++s;
    step(map, tracker,
         frame(s, {detection("chair", boxPoints(a_lo, a_hi)),
                   detection("chair", boxPoints(b_lo, b_hi))}));
  }
  ASSERT_EQ(tracker.objects().size(), 2u);
  ++s;
  step(map, tracker, frame(s, {detection("chair", boxPoints(a_lo, b_hi))}));
  EXPECT_EQ(tracker.objects().size(), 2u);
}

TEST(Instances, AMovedObjectLeavesItsOldPlace) {
  // A box on the wall moves a third of its width: the detections where it lands overlap it, so
  // they are associated with it and it keeps its id; the cells it left are seen as bare wall and
  // decay away.
  SemanticMap map(test::testOptions());
  ObjectTracker tracker;
  const WallView view;
  const VoxelKey lo{-6, -3, 40}, hi{-1, 2, 40};
  std::uint32_t s = 0;
  for (int i = 0; i < 10; ++i) {
    ++s;
    step(map, tracker, view.frame(s, {detection("tv", boxPoints(lo, hi))}));
  }
  ASSERT_EQ(tracker.objects().size(), 1u);
  const std::uint32_t id = tracker.objects()[0].id;
  const VoxelKey moved_lo{-4, -3, 40}, moved_hi{1, 2, 40};
  for (int i = 0; i < 40; ++i) {
    ++s;
    step(map, tracker, view.frame(s, {detection("tv", boxPoints(moved_lo, moved_hi))}));
  }
  ASSERT_EQ(tracker.objects().size(), 1u);
  const SemanticObject& tv = tracker.objects()[0];
  EXPECT_EQ(tv.id, id);
  EXPECT_TRUE(inside(tv.centroid, boxOfCells(moved_lo, moved_hi))) << tv.centroid.transpose();
  EXPECT_GE(tv.box.min.x(), moved_lo.x * kVoxel - 1e-4f);
  EXPECT_EQ(map.find(VoxelKey{-6, 0, 40}), nullptr);  // left behind, decayed and pruned
}

TEST(Instances, AnObjectMovedFarIsNewWhereItLandsAndEndsWhereItWas) {
  SemanticMap map(test::testOptions());
  ObjectTracker tracker;
  const WallView view;
  const VoxelKey lo{-12, -3, 40}, hi{-7, 2, 40};
  std::uint32_t s = 0;
  for (int i = 0; i < 10; ++i) {
    ++s;
    step(map, tracker, view.frame(s, {detection("tv", boxPoints(lo, hi))}));
  }
  ASSERT_EQ(tracker.objects().size(), 1u);
  const std::uint32_t old_id = tracker.objects()[0].id;
  const VoxelKey moved_lo{4, -3, 40}, moved_hi{9, 2, 40};
  for (int i = 0; i < 40; ++i) {
    ++s;
    step(map, tracker, view.frame(s, {detection("tv", boxPoints(moved_lo, moved_hi))}));
  }
  ASSERT_EQ(tracker.objects().size(), 1u);
  const SemanticObject& tv = tracker.objects()[0];
  EXPECT_NE(tv.id, old_id);
  EXPECT_TRUE(inside(tv.centroid, boxOfCells(moved_lo, moved_hi))) << tv.centroid.transpose();
  EXPECT_EQ(map.find(VoxelKey{-10, 0, 40}), nullptr);
}

TEST(Instances, AFalseDetectionInOneFrameNeverMakesAnObject) {
  SemanticMap map(test::testOptions());
  ObjectTracker tracker;
  const VoxelKey lo{0, 0, 20}, hi{3, 3, 23};
  std::uint32_t s = 1;
  // A strong detection, once, alone, then nothing for a while.
  EXPECT_TRUE(step(map, tracker, frame(s, {detection("bottle", boxPoints(lo, hi), 1.0f)})).empty());
  for (int i = 0; i < 5; ++i) {
    ++s;
    EXPECT_TRUE(step(map, tracker, frame(s, {})).empty()) << s;
  }
  // And once next to, and once over, an object of its class seen all along.
  const VoxelKey o_lo{10, 0, 20}, o_hi{13, 3, 23};
  for (int i = 0; i < 8; ++i) {
    ++s;
    step(map, tracker, frame(s, {detection("bottle", boxPoints(o_lo, o_hi))}));
  }
  ASSERT_EQ(tracker.objects().size(), 1u);
  const std::uint32_t id = tracker.objects()[0].id;
  ++s;
  step(map, tracker,
       frame(s, {detection("bottle", boxPoints(o_lo, o_hi)),
                 detection("bottle", boxPoints({14, 0, 20}, {17, 3, 23}), 1.0f),
                 detection("bottle", boxPoints({11, 1, 21}, {12, 2, 22}), 1.0f)}));
  for (int i = 0; i < 5; ++i) {
    ++s;
    ASSERT_EQ(step(map, tracker, frame(s, {detection("bottle", boxPoints(o_lo, o_hi))})).size(), 1u)
        << s;
    EXPECT_EQ(tracker.objects()[0].id, id);
  }
}

TEST(Instances, CellsOfACandidateBecomeTheObjectsAndNoPointSaysCandidate) {
  SemanticMap map(test::testOptions());
  ObjectTracker tracker;
  step(map, tracker, frame(1, {detection("cup", boxPoints({0, 0, 20}, {2, 2, 22}))}));
  const MapCell* cell = map.find(VoxelKey{1, 1, 21});
  ASSERT_NE(cell, nullptr);
  EXPECT_GE(cell->object, kFirstCandidateId);
  EXPECT_EQ(cell->evidence, 1);
  EXPECT_EQ(queryPoint(map, map.centreOf(VoxelKey{1, 1, 21})).object, 0u);
  for (std::uint32_t s = 2; s <= 6; ++s) {
    step(map, tracker, frame(s, {detection("cup", boxPoints({0, 0, 20}, {2, 2, 22}))}));
  }
  ASSERT_EQ(tracker.objects().size(), 1u);
  const std::uint32_t id = tracker.objects()[0].id;
  EXPECT_LT(id, kFirstCandidateId);
  EXPECT_EQ(queryPoint(map, map.centreOf(VoxelKey{1, 1, 21})).object, id);
  map.forEach([&](const VoxelKey& k, const MapCell& c) {
    EXPECT_EQ(c.object, id) << k.x << " " << k.y << " " << k.z;
    EXPECT_GE(c.evidence, 1);
    EXPECT_LE(c.evidence, kMaxEvidence);
  });
  EXPECT_EQ(map.find(VoxelKey{1, 1, 21})->evidence, 6);
}

TEST(Instances, ARestoredTrackerEndsWhereTheFirstOneDoes) {
  // The same frames into one map, with the tracker restored from its objects halfway (as after
  // a restart): the same objects, ids and cells.
  const VoxelKey a_lo{0, 0, 20}, a_hi{3, 3, 23}, b_lo{4, 0, 20}, b_hi{7, 3, 23};
  auto frames = [&](std::uint32_t s) {
    std::vector<ObservedDetection> d{detection("chair", boxPoints(a_lo, a_hi))};
    if (s % 3 != 0) d.push_back(detection("chair", boxPoints(b_lo, b_hi)));
    if (s % 4 == 0) d.push_back(detection("chair", boxPoints(a_lo, b_hi)));
    return frame(s, d);
  };
  SemanticMap one(test::testOptions());
  ObjectTracker first;
  SemanticMap two(test::testOptions());
  ObjectTracker second;
  for (std::uint32_t s = 1; s <= 20; ++s) {
    step(one, first, frames(s));
    step(two, second, frames(s));
    if (s == 4 || s == 9) {
      ObjectTracker restarted;
      restarted.restore(second.objects(), second.nextId());
      second = std::move(restarted);
    }
  }
  ASSERT_EQ(first.objects().size(), second.objects().size());
  for (std::size_t i = 0; i < first.objects().size(); ++i) {
    EXPECT_EQ(first.objects()[i].id, second.objects()[i].id);
    EXPECT_EQ(first.objects()[i].voxels, second.objects()[i].voxels);
    EXPECT_EQ(first.objects()[i].observations, second.objects()[i].observations);
  }
  one.forEach([&](const VoxelKey& k, const MapCell& c) {
    const MapCell* d = two.find(k);
    ASSERT_NE(d, nullptr);
    EXPECT_EQ(c.object, d->object);
    EXPECT_EQ(c.evidence, d->evidence);
  });
}
