#include "semmap/mapping/semantic_map.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <map>
#include <random>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "test_util.h"
#include "unit/mapping/mapping_test_util.h"

using namespace semmap;

namespace {

constexpr float kNan = std::numeric_limits<float>::quiet_NaN();
constexpr double kPi = 3.14159265358979323846;

using test::testOptions;

/// Intrinsics matching test::makeCloud: fx = fy = 500, principal point at the image centre.
PinholeIntrinsics intrinsicsFor(int width, int height) {
  PinholeIntrinsics K;
  K.width = width;
  K.height = height;
  K.fx = 500.0;
  K.fy = 500.0;
  K.cx = (width - 1) / 2.0;
  K.cy = (height - 1) / 2.0;
  return K;
}

ObservedDetection detection(const std::string& cls, float score,
                            std::vector<Eigen::Vector3f> points) {
  ObservedDetection d;
  d.class_name = cls;
  d.score = score;
  d.points_S = std::move(points);
  return d;
}

FrameUpdate frameWith(std::uint32_t sequence, std::vector<ObservedDetection> detections = {}) {
  FrameUpdate f;
  f.sequence = sequence;
  f.stamp = 0.1 * sequence;
  f.detections = std::move(detections);
  return f;
}

Eigen::Isometry3d translation(double x, double y, double z) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(x, y, z);
  return T;
}

/// The probability of class `cls` in the cell at `key`, or -1 when the cell does not exist.
float probabilityAt(const SemanticMap& map, const VoxelKey& key, const std::string& cls) {
  const MapCell* cell = map.find(key);
  if (cell == nullptr) return -1.0f;
  const ClassId c = map.findClass(cls);
  return c == kNoClass ? 0.0f : cell->probabilityOf(c);
}

int classCount(const MapCell& cell) {
  int n = 0;
  for (ClassId c : cell.classes) n += c != kNoClass ? 1 : 0;
  return n;
}

float probabilitySum(const MapCell& cell) {
  float sum = 0.0f;
  for (int s = 0; s < MapCell::kSlots; ++s) {
    if (cell.classes[s] != kNoClass) sum += cell.p[s];
  }
  return sum;
}

/// Every cell's full content, keyed by voxel, for before/after comparisons.
struct CellSnapshot {
  std::array<ClassId, MapCell::kSlots> classes;
  std::array<float, MapCell::kSlots> p;
  std::uint32_t object;
  std::uint32_t last_observed;
  std::uint16_t observations;
  friend bool operator==(const CellSnapshot& a, const CellSnapshot& b) {
    return a.classes == b.classes && a.p == b.p && a.object == b.object &&
           a.last_observed == b.last_observed && a.observations == b.observations;
  }
};

std::map<VoxelKey, CellSnapshot> snapshot(const SemanticMap& map) {
  std::map<VoxelKey, CellSnapshot> out;
  map.forEach([&](const VoxelKey& key, const MapCell& cell) {
    out[key] =
        CellSnapshot{cell.classes, cell.p, cell.object, cell.last_observed, cell.observations};
  });
  return out;
}

constexpr double kK = 0.85;  // testOptions().k

// ------------------------------------------------------------------------------------------
// validate(FusionOptions)

bool messageNames(const Status& s, const std::string& field) {
  return !s.ok() && s.error().message.find(field) != std::string::npos;
}

TEST(SemanticMapOptions, DefaultsAreValid) { EXPECT_TRUE(validate(FusionOptions{}).ok()); }

TEST(SemanticMapOptions, AcceptsEveryRangeBoundary) {
  FusionOptions o = testOptions();
  o.voxel_m = 0.005;
  o.k = 0.0;
  o.min_probability = 1.0;
  o.core_probability = 1.0;
  o.prune_below = 0.0;
  o.surface_band_m = 1.0;
  o.max_view_depth_m = 100.0;
  o.min_object_voxels = 1000000;
  EXPECT_TRUE(validate(o).ok());
  o.voxel_m = 1.0;
  o.surface_band_m = 0.0;
  o.min_object_voxels = 1;
  EXPECT_TRUE(validate(o).ok());
}

TEST(SemanticMapOptions, RejectsVoxelOutOfRange) {
  for (double v : {0.0049, 1.001, 0.0, -0.05, std::nan("")}) {
    FusionOptions o = testOptions();
    o.voxel_m = v;
    const Status s = validate(o);
    EXPECT_TRUE(messageNames(s, "voxel_m")) << v;
    if (!s.ok()) {
      EXPECT_EQ(s.error().code, ErrorCode::kOutOfRange);
    }
  }
}

TEST(SemanticMapOptions, RejectsKOutOfRange) {
  for (double v : {-0.01, 1.0, 1.5, std::nan("")}) {
    FusionOptions o = testOptions();
    o.k = v;
    EXPECT_TRUE(messageNames(validate(o), "k ")) << v;
  }
}

TEST(SemanticMapOptions, RejectsMinProbabilityOutOfRange) {
  for (double v : {0.0, -0.1, 1.01, std::nan("")}) {
    FusionOptions o = testOptions();
    o.min_probability = v;
    o.prune_below = 0.0;  // stays below any valid min_probability
    EXPECT_TRUE(messageNames(validate(o), "min_probability")) << v;
  }
}

TEST(SemanticMapOptions, RejectsCoreProbabilityOutOfRange) {
  for (double v : {0.19, 1.01, std::nan("")}) {  // min_probability is 0.2
    FusionOptions o = testOptions();
    o.core_probability = v;
    EXPECT_TRUE(messageNames(validate(o), "core_probability")) << v;
  }
}

TEST(SemanticMapOptions, RejectsPruneBelowOutOfRange) {
  for (double v : {-0.01, 0.2, 0.3, std::nan("")}) {  // min_probability is 0.2
    FusionOptions o = testOptions();
    o.prune_below = v;
    EXPECT_TRUE(messageNames(validate(o), "prune_below")) << v;
  }
}

TEST(SemanticMapOptions, RejectsSurfaceBandOutOfRange) {
  for (double v : {-0.001, 1.001, std::nan("")}) {
    FusionOptions o = testOptions();
    o.surface_band_m = v;
    EXPECT_TRUE(messageNames(validate(o), "surface_band_m")) << v;
  }
}

TEST(SemanticMapOptions, RejectsMaxViewDepthOutOfRange) {
  for (double v : {0.1, 0.0, 100.01, std::nan("")}) {
    FusionOptions o = testOptions();
    o.max_view_depth_m = v;
    EXPECT_TRUE(messageNames(validate(o), "max_view_depth_m")) << v;
  }
}

TEST(SemanticMapOptions, RejectsMinObjectVoxelsOutOfRange) {
  for (int v : {0, -1, 1000001}) {
    FusionOptions o = testOptions();
    o.min_object_voxels = v;
    EXPECT_TRUE(messageNames(validate(o), "min_object_voxels")) << v;
  }
}

// ------------------------------------------------------------------------------------------
// Small accessors

TEST(SemanticMapCell, EmptyCellHasNoTopClass) {
  const MapCell cell;
  EXPECT_EQ(cell.topSlot(), -1);
  EXPECT_EQ(cell.topClass(), kNoClass);
  EXPECT_EQ(cell.topProbability(), 0.0f);
  EXPECT_EQ(cell.probabilityOf(0), 0.0f);
}

TEST(SemanticMapCell, TopSlotIsTheMostLikelyHeldClass) {
  MapCell cell;
  cell.classes = {kNoClass, 3, 7, kNoClass};
  cell.p = {0.9f, 0.2f, 0.5f, 0.0f};  // slot 0's value is ignored: it holds no class
  EXPECT_EQ(cell.topSlot(), 2);
  EXPECT_EQ(cell.topClass(), 7);
  EXPECT_FLOAT_EQ(cell.topProbability(), 0.5f);
  EXPECT_FLOAT_EQ(cell.probabilityOf(3), 0.2f);
  EXPECT_EQ(cell.probabilityOf(4), 0.0f);
}

TEST(SemanticMapClasses, ClassIdNormalizesAndIsStable) {
  SemanticMap map(testOptions());
  EXPECT_EQ(map.findClass("cup"), kNoClass);
  const ClassId cup = map.classId("cup");
  const ClassId table = map.classId("  Dining_Table ");
  EXPECT_EQ(cup, 0);
  EXPECT_EQ(table, 1);
  EXPECT_EQ(map.classId("CUP"), cup);
  EXPECT_EQ(map.findClass("dining   table"), table);
  EXPECT_EQ(map.className(table), "dining table");
  ASSERT_EQ(map.classNames().size(), 2u);
  EXPECT_EQ(map.classNames()[0], "cup");
  EXPECT_EQ(map.findClass("chair"), kNoClass);
  EXPECT_EQ(map.classNames().size(), 2u);  // findClass adds nothing
}

TEST(SemanticMapClasses, ClassColourComesFromTheRegistry) {
  ClassRegistry registry;
  ASSERT_TRUE(registry.setColour("widget", Rgb{1, 2, 3}).ok());
  SemanticMap map(testOptions(), registry);
  const ClassId cup = map.classId("cup");
  const ClassId widget = map.classId("widget");
  EXPECT_EQ(map.classColour(cup), (Rgb{0xFF, 0x00, 0x00}));  // paper table 2
  EXPECT_EQ(map.classColour(widget), (Rgb{1, 2, 3}));
}

TEST(SemanticMapGrid, KeyOfAndCentreOfAgree) {
  FusionOptions o = testOptions();
  o.voxel_m = 0.05;
  SemanticMap map(o);
  for (const VoxelKey& k : {VoxelKey{0, 0, 0}, VoxelKey{-1, -1, -1}, VoxelKey{17, -300, 4}}) {
    const Eigen::Vector3f c = map.centreOf(k);
    EXPECT_EQ(map.keyOf(c), k);
    EXPECT_NEAR(c.x(), (k.x + 0.5) * 0.05, 1e-5);
  }
  EXPECT_EQ(map.keyOf(Eigen::Vector3f(-0.001f, 0.049f, 0.051f)), (VoxelKey{-1, 0, 1}));
}

TEST(SemanticMapEdit, SetProbabilityCreatesAndClamps) {
  SemanticMap map(testOptions());
  const ClassId cup = map.classId("cup");
  const ClassId chair = map.classId("chair");
  const VoxelKey k{1, 2, 3};
  map.setProbability(k, cup, 0.4f);
  ASSERT_NE(map.find(k), nullptr);
  EXPECT_EQ(map.size(), 1u);
  EXPECT_FLOAT_EQ(map.find(k)->probabilityOf(cup), 0.4f);
  map.setProbability(k, cup, 1.7f);  // same class: replaced, clamped to 1
  EXPECT_FLOAT_EQ(map.find(k)->probabilityOf(cup), 1.0f);
  map.setProbability(k, chair, -0.5f);  // clamped to 0
  EXPECT_EQ(classCount(*map.find(k)), 2);
  EXPECT_EQ(map.find(k)->probabilityOf(chair), 0.0f);
  EXPECT_EQ(map.size(), 1u);
  EXPECT_EQ(map.at(map.centreOf(k)), map.find(k));
}

TEST(SemanticMapEdit, SetProbabilityFifthClassReplacesWeakest) {
  SemanticMap map(testOptions());
  const VoxelKey k{0, 0, 0};
  const float ps[] = {0.3f, 0.1f, 0.4f, 0.2f};
  for (int i = 0; i < 4; ++i) map.setProbability(k, map.classId("c" + std::to_string(i)), ps[i]);
  map.setProbability(k, map.classId("c4"), 0.05f);
  const MapCell& cell = *map.find(k);
  EXPECT_EQ(classCount(cell), 4);
  EXPECT_EQ(cell.probabilityOf(map.findClass("c1")), 0.0f);  // the weakest went
  EXPECT_FLOAT_EQ(cell.probabilityOf(map.findClass("c4")), 0.05f);
  EXPECT_FLOAT_EQ(cell.probabilityOf(map.findClass("c2")), 0.4f);
}

TEST(SemanticMapEdit, SetObjectTouchesOnlyExistingCells) {
  SemanticMap map(testOptions());
  const VoxelKey k{4, 4, 4};
  map.setProbability(k, map.classId("cup"), 0.5f);
  map.setObject(k, 42);
  EXPECT_EQ(map.find(k)->object, 42u);
  map.setObject(VoxelKey{9, 9, 9}, 7);
  EXPECT_EQ(map.size(), 1u);
  EXPECT_EQ(map.find(VoxelKey{9, 9, 9}), nullptr);
}

TEST(SemanticMapEdit, ClearRemovesEveryCell) {
  SemanticMap map(testOptions());
  const ClassId cup = map.classId("cup");
  for (int i = 0; i < 3000; ++i) map.setProbability(VoxelKey{i, -i, i % 7}, cup, 0.5f);
  ASSERT_EQ(map.size(), 3000u);
  map.clear();
  EXPECT_EQ(map.size(), 0u);
  EXPECT_EQ(map.find(VoxelKey{5, -5, 5}), nullptr);
  std::size_t visited = 0;
  map.forEach([&](const VoxelKey&, const MapCell&) { ++visited; });
  EXPECT_EQ(visited, 0u);
  map.setProbability(VoxelKey{5, -5, 5}, cup, 0.25f);
  EXPECT_EQ(map.size(), 1u);
  EXPECT_FLOAT_EQ(map.find(VoxelKey{5, -5, 5})->probabilityOf(cup), 0.25f);
}

// ------------------------------------------------------------------------------------------
// Equation 5: observations

TEST(SemanticMapFusion, OneFrameGivesOneMinusKTimesScore) {
  SemanticMap map(testOptions());
  const VoxelKey key{2, 3, 20};
  auto r = map.integrate(frameWith(1, {detection("cup", 0.8f, {map.centreOf(key)})}));
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(map.size(), 1u);
  EXPECT_EQ(map.lastSequence(), 1u);
  EXPECT_NEAR(probabilityAt(map, key, "cup"), (1 - kK) * 0.8, 1e-6);
  EXPECT_EQ(r->observed_cells, 1u);
  EXPECT_EQ(r->observation_points, 1u);
  EXPECT_EQ(r->decayed_cells, 0u);
  EXPECT_EQ(r->pruned_cells, 0u);
  EXPECT_EQ(r->cells, 1u);
  const MapCell& cell = *map.find(key);
  EXPECT_EQ(cell.last_observed, 1u);
  EXPECT_EQ(cell.observations, 1u);
  // Owned by the candidate instance the detection started, until ObjectTracker makes it one.
  EXPECT_GE(cell.object, kFirstCandidateId);
  EXPECT_EQ(cell.evidence, 1u);
}

TEST(SemanticMapFusion, TwoFramesFollowTheRecursion) {
  SemanticMap map(testOptions());
  const VoxelKey key{-4, 0, 31};
  const float s = 0.8f;
  ASSERT_TRUE(map.integrate(frameWith(1, {detection("cup", s, {map.centreOf(key)})})).ok());
  ASSERT_TRUE(map.integrate(frameWith(2, {detection("cup", s, {map.centreOf(key)})})).ok());
  EXPECT_NEAR(probabilityAt(map, key, "cup"), kK * (1 - kK) * s + (1 - kK) * s, 1e-6);
  EXPECT_EQ(map.find(key)->observations, 2u);
  EXPECT_EQ(map.find(key)->last_observed, 2u);
}

TEST(SemanticMapFusion, RepeatedObservationConvergesToScore) {
  SemanticMap map(testOptions());
  const VoxelKey key{0, 0, 10};
  for (std::uint32_t seq = 1; seq <= 200; ++seq) {
    ASSERT_TRUE(map.integrate(frameWith(seq, {detection("cup", 0.7f, {map.centreOf(key)})})).ok());
  }
  EXPECT_NEAR(probabilityAt(map, key, "cup"), 0.7, 1e-4);
}

TEST(SemanticMapFusion, ZeroKTakesTheObservationAsIs) {
  FusionOptions o = testOptions();
  o.k = 0.0;
  SemanticMap map(o);
  const VoxelKey key{1, 1, 1};
  ASSERT_TRUE(map.integrate(frameWith(1, {detection("cup", 0.6f, {map.centreOf(key)})})).ok());
  EXPECT_NEAR(probabilityAt(map, key, "cup"), 0.6, 1e-6);
  ASSERT_TRUE(map.integrate(frameWith(2, {detection("cup", 0.3f, {map.centreOf(key)})})).ok());
  EXPECT_NEAR(probabilityAt(map, key, "cup"), 0.3, 1e-6);
}

TEST(SemanticMapFusion, SensorPoseMovesPointsIntoTheMap) {
  SemanticMap map(testOptions());
  FrameUpdate f = frameWith(1, {detection("cup", 1.0f, {Eigen::Vector3f(0.01f, 0.01f, 1.01f)})});
  Eigen::Isometry3d T = translation(1.0, -2.0, 0.5);
  T.linear() = Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  f.T_map_sensor = T;
  ASSERT_TRUE(map.integrate(f).ok());
  // Rz(90) (0.01, 0.01, 1.01) = (-0.01, 0.01, 1.01); plus the translation: (0.99, -1.99, 1.51).
  const VoxelKey expected = map.keyOf(Eigen::Vector3f(0.99f, -1.99f, 1.51f));
  EXPECT_EQ(expected, (VoxelKey{19, -40, 30}));
  EXPECT_NEAR(probabilityAt(map, expected, "cup"), 1 - kK, 1e-6);
  EXPECT_EQ(map.size(), 1u);
}

TEST(SemanticMapFusion, SamplePosesSpreadTheScoreByHitFraction) {
  SemanticMap map(testOptions());
  const VoxelKey a{2, 3, 20};
  const VoxelKey b{22, 3, 20};  // a moved by 1 m along x
  FrameUpdate f = frameWith(1, {detection("cup", 1.0f, {map.centreOf(a)})});
  f.samples_map_sensor = {Eigen::Isometry3d::Identity(), translation(1.0, 0, 0),
                          Eigen::Isometry3d::Identity(), Eigen::Isometry3d::Identity()};
  f.T_map_sensor = translation(5.0, 5.0, 5.0);  // the mean pose is not used for observations
  auto r = map.integrate(f);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(map.size(), 2u);
  EXPECT_NEAR(probabilityAt(map, a, "cup"), (1 - kK) * 0.75 * 1.0, 1e-6);
  EXPECT_NEAR(probabilityAt(map, b, "cup"), (1 - kK) * 0.25 * 1.0, 1e-6);
  EXPECT_EQ(r->observation_points, 4u);  // one point times N = 4
  EXPECT_EQ(r->observed_cells, 2u);
}

TEST(SemanticMapFusion, MaxOverDetectionsOfScoreTimesPoseShare) {
  SemanticMap map(testOptions());
  const VoxelKey a{2, 3, 20};
  const VoxelKey below{-18, 3, 20};  // a - 1 m in x
  const VoxelKey above{22, 3, 20};   // a + 1 m in x
  const Eigen::Vector3f pa = map.centreOf(a);
  const Eigen::Vector3f shifted = pa - Eigen::Vector3f(1.0f, 0.0f, 0.0f);
  // Pose 0 is the identity, poses 1 and 2 move 1 m along x.
  //  - d1 (0.9) at a: a through pose 0 (0.9 * 1/3), above through poses 1, 2 (0.9 * 2/3);
  //  - d2 (0.6) at a - 1 m: below through pose 0 (0.6 * 1/3), a through poses 1, 2 (0.6 * 2/3);
  //  - d3 (0.3) at a: like d1, weaker (0.3 * 1/3 and 0.3 * 2/3).
  FrameUpdate f = frameWith(1, {detection("cup", 0.9f, {pa}), detection("cup", 0.6f, {shifted}),
                                detection("cup", 0.3f, {pa})});
  f.samples_map_sensor = {Eigen::Isometry3d::Identity(), translation(1.0, 0, 0),
                          translation(1.0, 0, 0)};
  auto r = map.integrate(f);
  ASSERT_TRUE(r.ok());
  // a: max(0.3, 0.4, 0.1) = 0.4 (a sum over poses or detections would give 0.7 or more).
  EXPECT_NEAR(probabilityAt(map, a, "cup"), (1 - kK) * 0.6 * 2 / 3, 1e-6);
  EXPECT_NEAR(probabilityAt(map, below, "cup"), (1 - kK) * 0.6 / 3, 1e-6);
  EXPECT_NEAR(probabilityAt(map, above, "cup"), (1 - kK) * 0.9 * 2 / 3, 1e-6);
  EXPECT_EQ(map.size(), 3u);
  EXPECT_EQ(r->observation_points, 9u);  // 3 points times N = 3
  EXPECT_EQ(r->observed_cells, 3u);
}

TEST(SemanticMapFusion, PosesReachingACellThroughSeveralPointsCountOnce) {
  SemanticMap map(testOptions());
  const VoxelKey a{0, 0, 20};
  const Eigen::Vector3f c = map.centreOf(a);
  // Three points in cell a; of the four poses, two leave them there, two move them away.
  FrameUpdate f = frameWith(
      1, {detection("cup", 0.8f,
                    {c + Eigen::Vector3f(-0.01f, 0, 0), c, c + Eigen::Vector3f(0.01f, 0.01f, 0)})});
  f.samples_map_sensor = {Eigen::Isometry3d::Identity(), translation(0, 0, 1.0),
                          Eigen::Isometry3d::Identity(), translation(0, 0, 2.0)};
  auto r = map.integrate(f);
  ASSERT_TRUE(r.ok());
  EXPECT_NEAR(probabilityAt(map, a, "cup"), (1 - kK) * 0.8 * 2 / 4, 1e-6);
  EXPECT_NEAR(probabilityAt(map, VoxelKey{0, 0, 40}, "cup"), (1 - kK) * 0.8 / 4, 1e-6);
  EXPECT_NEAR(probabilityAt(map, VoxelKey{0, 0, 60}, "cup"), (1 - kK) * 0.8 / 4, 1e-6);
  EXPECT_EQ(map.size(), 3u);
  EXPECT_EQ(r->observation_points, 12u);
}

TEST(SemanticMapFusion, RotatedSamplePoseMovesThePoint) {
  SemanticMap map(testOptions());
  const VoxelKey key{10, 0, 20};  // centre (0.525, 0.025, 1.025)
  Eigen::Isometry3d R = Eigen::Isometry3d::Identity();
  R.linear() = Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  FrameUpdate f = frameWith(1, {detection("cup", 1.0f, {map.centreOf(key)})});
  f.samples_map_sensor = {Eigen::Isometry3d::Identity(), R};
  ASSERT_TRUE(map.integrate(f).ok());
  // Rz(90) (0.525, 0.025, 1.025) = (-0.025, 0.525, 1.025)
  EXPECT_NEAR(probabilityAt(map, key, "cup"), (1 - kK) / 2, 1e-6);
  EXPECT_NEAR(probabilityAt(map, VoxelKey{-1, 10, 20}, "cup"), (1 - kK) / 2, 1e-6);
  EXPECT_EQ(map.size(), 2u);
}

TEST(SemanticMapFusion, FarApartSamplePosesCountLikeNearOnes) {
  // Poses 10 m apart span a box of 400^3 voxels around the detection.
  SemanticMap map(testOptions());
  const VoxelKey a{1, 2, 3};
  FrameUpdate f = frameWith(1, {detection("cup", 1.0f, {map.centreOf(a)})});
  f.samples_map_sensor = {Eigen::Isometry3d::Identity(), translation(10, 10, 10),
                          Eigen::Isometry3d::Identity(), translation(-10, -10, -10),
                          translation(10, 10, 10)};
  const auto r = map.integrate(f);
  ASSERT_TRUE(r.ok());
  EXPECT_NEAR(probabilityAt(map, a, "cup"), (1 - kK) * 2 / 5, 1e-6);
  EXPECT_NEAR(probabilityAt(map, VoxelKey{201, 202, 203}, "cup"), (1 - kK) * 2 / 5, 1e-6);
  EXPECT_NEAR(probabilityAt(map, VoxelKey{-199, -198, -197}, "cup"), (1 - kK) / 5, 1e-6);
  EXPECT_EQ(map.size(), 3u);
  EXPECT_EQ(r->observed_cells, 3u);
  EXPECT_EQ(r->observation_points, 5u);
}

TEST(SemanticMapFusion, SeveralPointsOfOneDetectionInOneCellCountOnce) {
  SemanticMap map(testOptions());
  const VoxelKey key{2, 0, 20};  // x in [0.10, 0.15)
  const Eigen::Vector3f c = map.centreOf(key);
  // Two points in different half-voxel cubes of the same cell.
  auto r = map.integrate(frameWith(
      1, {detection("cup", 0.8f,
                    {c + Eigen::Vector3f(-0.015f, 0, 0), c + Eigen::Vector3f(0.015f, 0, 0)})}));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->observation_points, 2u);
  EXPECT_EQ(map.size(), 1u);
  EXPECT_NEAR(probabilityAt(map, key, "cup"), (1 - kK) * 0.8, 1e-6);
}

TEST(SemanticMapFusion, ClassNamesAreNormalized) {
  SemanticMap map(testOptions());
  const VoxelKey key{0, 0, 20};
  ASSERT_TRUE(map.integrate(frameWith(1, {detection(" Cup", 1.0f, {map.centreOf(key)})})).ok());
  ASSERT_TRUE(map.integrate(frameWith(2, {detection("cup", 1.0f, {map.centreOf(key)})})).ok());
  EXPECT_EQ(map.classNames().size(), 1u);
  EXPECT_NEAR(probabilityAt(map, key, "cup"), kK * (1 - kK) + (1 - kK), 1e-6);
}

TEST(SemanticMapFusion, TwoClassesInOneCellKeepTheirScores) {
  SemanticMap map(testOptions());
  const VoxelKey key{1, 1, 21};
  const Eigen::Vector3f c = map.centreOf(key);
  ASSERT_TRUE(
      map.integrate(frameWith(1, {detection("cup", 0.5f, {c}), detection("bottle", 0.3f, {c})}))
          .ok());
  const MapCell& cell = *map.find(key);
  EXPECT_EQ(classCount(cell), 2);
  EXPECT_NEAR(probabilityAt(map, key, "cup"), (1 - kK) * 0.5, 1e-6);
  EXPECT_NEAR(probabilityAt(map, key, "bottle"), (1 - kK) * 0.3, 1e-6);
  EXPECT_EQ(cell.topClass(), map.findClass("cup"));
}

TEST(SemanticMapFusion, TwoClassesOverOneAreScaledToSumOne) {
  SemanticMap map(testOptions());
  const VoxelKey key{1, 1, 21};
  const Eigen::Vector3f c = map.centreOf(key);
  ASSERT_TRUE(
      map.integrate(frameWith(1, {detection("cup", 0.9f, {c}), detection("bottle", 0.6f, {c})}))
          .ok());
  // o = (0.9, 0.6) / 1.5 = (0.6, 0.4)
  EXPECT_NEAR(probabilityAt(map, key, "cup"), (1 - kK) * 0.6, 1e-6);
  EXPECT_NEAR(probabilityAt(map, key, "bottle"), (1 - kK) * 0.4, 1e-6);
  for (std::uint32_t seq = 2; seq <= 150; ++seq) {
    ASSERT_TRUE(
        map.integrate(frameWith(seq, {detection("cup", 0.9f, {c}), detection("bottle", 0.6f, {c})}))
            .ok());
    ASSERT_LE(probabilitySum(*map.find(key)), 1.0f + 1e-5f) << seq;
  }
  EXPECT_NEAR(probabilityAt(map, key, "cup"), 0.6, 1e-4);
  EXPECT_NEAR(probabilityAt(map, key, "bottle"), 0.4, 1e-4);
}

TEST(SemanticMapFusion, UnobservedClassOfAnObservedCellDecays) {
  SemanticMap map(testOptions());
  const VoxelKey key{0, 0, 20};
  const ClassId chair = map.classId("chair");
  map.setProbability(key, chair, 0.9f);
  ASSERT_TRUE(map.integrate(frameWith(1, {detection("cup", 1.0f, {map.centreOf(key)})})).ok());
  EXPECT_NEAR(probabilityAt(map, key, "chair"), kK * 0.9, 1e-6);
  EXPECT_NEAR(probabilityAt(map, key, "cup"), 1 - kK, 1e-6);
  EXPECT_LE(probabilitySum(*map.find(key)), 1.0f + 1e-6f);
}

TEST(SemanticMapFusion, FifthClassReplacesTheWeakestSlot) {
  SemanticMap map(testOptions());
  const VoxelKey key{3, 3, 23};
  map.setProbability(key, map.classId("a"), 0.5f);
  map.setProbability(key, map.classId("b"), 0.3f);
  map.setProbability(key, map.classId("c"), 0.1f);
  map.setProbability(key, map.classId("d"), 0.05f);
  ASSERT_TRUE(map.integrate(frameWith(1, {detection("e", 1.0f, {map.centreOf(key)})})).ok());
  const MapCell& cell = *map.find(key);
  EXPECT_EQ(classCount(cell), 4);
  EXPECT_NEAR(probabilityAt(map, key, "a"), kK * 0.5, 1e-6);
  EXPECT_NEAR(probabilityAt(map, key, "b"), kK * 0.3, 1e-6);
  EXPECT_NEAR(probabilityAt(map, key, "c"), kK * 0.1, 1e-6);
  EXPECT_EQ(probabilityAt(map, key, "d"), 0.0f);  // K * 0.05 < (1 - K) * 1: dropped
  EXPECT_NEAR(probabilityAt(map, key, "e"), 1 - kK, 1e-6);
}

TEST(SemanticMapFusion, FifthClassWeakerThanEverySlotIsDropped) {
  SemanticMap map(testOptions());
  const VoxelKey key{3, 3, 23};
  for (const char* n : {"a", "b", "c", "d"}) map.setProbability(key, map.classId(n), 0.24f);
  ASSERT_TRUE(map.integrate(frameWith(1, {detection("e", 0.5f, {map.centreOf(key)})})).ok());
  const MapCell& cell = *map.find(key);
  EXPECT_EQ(classCount(cell), 4);
  EXPECT_EQ(probabilityAt(map, key, "e"), 0.0f);  // (1 - K) 0.5 = 0.075 < K 0.24 = 0.204
  for (const char* n : {"a", "b", "c", "d"}) {
    EXPECT_NEAR(probabilityAt(map, key, n), kK * 0.24, 1e-6) << n;
  }
}

// The header: "When a cell would hold more [than kSlots classes], the least likely class is
// dropped." Five classes observed in one empty cell within one frame: the least likely of the
// five must go, whatever the order of the detections.
TEST(SemanticMapFusion, FiveClassesInOneFrameDropTheLeastLikely) {
  FusionOptions o = testOptions();
  o.k = 0.5;
  SemanticMap map(o);
  const VoxelKey key{0, 0, 20};
  const Eigen::Vector3f c = map.centreOf(key);
  // Total 0.1 * 4 + 0.5 = 0.9 <= 1: no scaling.
  ASSERT_TRUE(map.integrate(frameWith(1, {detection("a", 0.1f, {c}), detection("b", 0.1f, {c}),
                                          detection("c", 0.1f, {c}), detection("d", 0.1f, {c}),
                                          detection("e", 0.5f, {c})}))
                  .ok());
  const MapCell* cell = map.find(key);
  ASSERT_NE(cell, nullptr);
  EXPECT_EQ(classCount(*cell), 4);
  EXPECT_NEAR(probabilityAt(map, key, "e"), 0.5 * 0.5, 1e-6)
      << "the most likely class of the frame was dropped instead of the least likely";
  EXPECT_EQ(cell->topClass(), map.findClass("e"));
}

TEST(SemanticMapFusion, WeakFirstObservationIsPrunedAtOnce) {
  SemanticMap map(testOptions());  // prune_below 0.02
  const VoxelKey key{0, 0, 20};
  auto r = map.integrate(frameWith(1, {detection("cup", 0.1f, {map.centreOf(key)})}));
  ASSERT_TRUE(r.ok());
  // (1 - K) 0.1 = 0.015 < 0.02
  EXPECT_EQ(map.size(), 0u);
  EXPECT_EQ(map.find(key), nullptr);
  EXPECT_EQ(r->observed_cells, 1u);
  EXPECT_EQ(r->pruned_cells, 1u);
  EXPECT_EQ(r->cells, 0u);
  EXPECT_EQ(map.lastSequence(), 1u);
}

TEST(SemanticMapFusion, ClassUnderPruneBelowLeavesTheCell) {
  SemanticMap map(testOptions());
  const VoxelKey key{0, 0, 20};
  map.setProbability(key, map.classId("cup"), 0.021f);
  map.setProbability(key, map.classId("bottle"), 0.5f);
  ASSERT_TRUE(map.integrate(frameWith(1, {detection("bottle", 1.0f, {map.centreOf(key)})})).ok());
  const MapCell& cell = *map.find(key);
  EXPECT_EQ(classCount(cell), 1);  // cup: 0.85 * 0.021 = 0.01785 < 0.02
  EXPECT_EQ(probabilityAt(map, key, "cup"), 0.0f);
  EXPECT_NEAR(probabilityAt(map, key, "bottle"), kK * 0.5 + (1 - kK), 1e-6);
}

TEST(SemanticMapFusion, ZeroScoreObservationDecaysAndPrunes) {
  SemanticMap map(testOptions());
  const VoxelKey key{0, 0, 20};
  map.setProbability(key, map.classId("cup"), 0.03f);
  const Eigen::Vector3f c = map.centreOf(key);
  ASSERT_TRUE(map.integrate(frameWith(1, {detection("cup", 0.0f, {c})})).ok());
  EXPECT_NEAR(probabilityAt(map, key, "cup"), 0.03 * kK, 1e-7);
  ASSERT_TRUE(map.integrate(frameWith(2, {detection("cup", 0.0f, {c})})).ok());
  EXPECT_NEAR(probabilityAt(map, key, "cup"), 0.03 * kK * kK, 1e-7);  // 0.021675
  auto r = map.integrate(frameWith(3, {detection("cup", 0.0f, {c})}));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(map.find(key), nullptr);  // 0.0184 < 0.02
  EXPECT_EQ(r->pruned_cells, 1u);
  EXPECT_EQ(map.size(), 0u);
}

TEST(SemanticMapFusion, ObservationCountSaturates) {
  SemanticMap map(testOptions());
  const VoxelKey key{0, 0, 20};
  const FrameUpdate proto = frameWith(1, {detection("cup", 1.0f, {map.centreOf(key)})});
  for (std::uint32_t seq = 1; seq <= 65540; ++seq) {
    FrameUpdate f = proto;
    f.sequence = seq;
    ASSERT_TRUE(map.integrate(f).ok());
  }
  EXPECT_EQ(map.find(key)->observations, 65535u);
  EXPECT_EQ(map.find(key)->last_observed, 65540u);
}

TEST(SemanticMapFusion, FrameWithoutDetectionsOnlyAdvancesTheSequence) {
  SemanticMap map(testOptions());
  map.setProbability(VoxelKey{0, 0, 0}, map.classId("cup"), 0.5f);
  const auto before = snapshot(map);
  auto r = map.integrate(frameWith(7));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(map.lastSequence(), 7u);
  EXPECT_EQ(r->observed_cells, 0u);
  EXPECT_EQ(r->cells, 1u);
  EXPECT_TRUE(snapshot(map) == before);
}

// ------------------------------------------------------------------------------------------
// The visibility rule

/// A frame looking down the optical axis at a flat wall of depth `wall_m` (NaN = no depth).
struct DepthFixture {
  static constexpr int kW = 40;
  static constexpr int kH = 30;
  OrganizedCloud cloud;
  PinholeIntrinsics K = intrinsicsFor(kW, kH);
  explicit DepthFixture(float wall_m)
      : cloud(test::makeCloud(kW, kH, [wall_m](int, int) { return wall_m; })) {}
  FrameUpdate frame(std::uint32_t sequence) const {
    FrameUpdate f = frameWith(sequence);
    f.cloud = &cloud;
    f.intrinsics = K;
    return f;
  }
};

TEST(SemanticMapVisibility, CellsInFrontOfAndAtTheSurfaceDecayOthersKeep) {
  SemanticMap map(testOptions());  // voxel 0.05, surface band 0.03
  const ClassId cup = map.classId("cup");
  const VoxelKey front{0, 0, 20};     // cube z [1.00, 1.05], wall at 2.0: seen empty
  const VoxelKey surface{0, 0, 40};   // cube z [2.00, 2.05]: the wall is in it
  const VoxelKey occluded{0, 0, 50};  // centre z 2.525: behind the wall
  const VoxelKey outside{40, 0, 20};  // x 2.025 at z 1.025: u ~ 1007, out of the image
  const VoxelKey behind{0, 0, -20};   // behind the camera
  for (const VoxelKey& k : {front, surface, occluded, outside, behind}) {
    map.setProbability(k, cup, 0.5f);
  }
  const DepthFixture view(2.0f);
  auto r = map.integrate(view.frame(1));
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_FLOAT_EQ(map.find(front)->probabilityOf(cup), 0.5f * 0.85f);
  EXPECT_FLOAT_EQ(map.find(surface)->probabilityOf(cup), 0.5f * 0.85f);
  EXPECT_EQ(map.find(occluded)->probabilityOf(cup), 0.5f);
  EXPECT_EQ(map.find(outside)->probabilityOf(cup), 0.5f);
  EXPECT_EQ(map.find(behind)->probabilityOf(cup), 0.5f);
  EXPECT_EQ(r->decayed_cells, 2u);
  EXPECT_EQ(r->observed_cells, 0u);
  EXPECT_EQ(r->pruned_cells, 0u);
  EXPECT_EQ(r->cells, 5u);
}

TEST(SemanticMapVisibility, SurfaceIsTheCellsCubeWidenedByTheBand) {
  // Wall at 2.0. Along the optical axis the cube of cell (0, 0, n) spans z [0.05 n, 0.05 n + 0.05].
  const DepthFixture view(2.0f);
  const VoxelKey free_cell{0, 0, 38};  // [1.90, 1.95]: 2.0 beyond 1.95 + band: seen empty
  const VoxelKey before{0, 0, 39};     // [1.95, 2.00]: the wall at its far face
  const VoxelKey at{0, 0, 40};         // [2.00, 2.05]: the wall at its near face
  const VoxelKey after{0, 0, 41};      // [2.05, 2.10]: 2.0 < 2.05 - 0.03: occluded
  const VoxelKey further{0, 0, 42};    // [2.10, 2.15]: occluded for both bands
  for (const double band : {0.03, 0.06}) {
    FusionOptions o = testOptions();
    o.surface_band_m = band;
    SemanticMap map(o);
    const ClassId cup = map.classId("cup");
    for (const VoxelKey& k : {free_cell, before, at, after, further}) {
      map.setProbability(k, cup, 0.5f);
    }
    ASSERT_TRUE(map.integrate(view.frame(1)).ok());
    EXPECT_FLOAT_EQ(map.find(free_cell)->probabilityOf(cup), 0.5f * 0.85f) << band;
    EXPECT_FLOAT_EQ(map.find(before)->probabilityOf(cup), 0.5f * 0.85f) << band;
    EXPECT_FLOAT_EQ(map.find(at)->probabilityOf(cup), 0.5f * 0.85f) << band;
    // With a band of 0.06 the wall is within [2.05 - 0.06, 2.10 + 0.06]: a surface.
    EXPECT_FLOAT_EQ(map.find(after)->probabilityOf(cup), band > 0.05 ? 0.5f * 0.85f : 0.5f) << band;
    EXPECT_EQ(map.find(further)->probabilityOf(cup), 0.5f) << band;
  }
}

TEST(SemanticMapVisibility, FootprintDepthInsideTheCubeIsASurface) {
  // Cell (0, 0, 40), cube z [2.00, 2.05], centre (0.025, 0.025, 2.025): pixel (25.7, 20.7), and
  // a footprint of +-6 px: columns 20, 26 and 32.
  const VoxelKey cell{0, 0, 40};
  for (const bool wall_in_footprint : {true, false}) {
    // Depth 1.5 (in front of the cell) everywhere, or only right of column 22 with the wall at
    // 2.0 to its left.
    const OrganizedCloud cloud = test::makeCloud(40, 30, [wall_in_footprint](int u, int) {
      return wall_in_footprint && u <= 22 ? 2.0f : 1.5f;
    });
    SemanticMap map(testOptions());
    const ClassId cup = map.classId("cup");
    map.setProbability(cell, cup, 0.5f);
    FrameUpdate f = frameWith(1);
    f.cloud = &cloud;
    f.intrinsics = intrinsicsFor(40, 30);
    ASSERT_TRUE(map.integrate(f).ok());
    // The centre's ray stopped in front of the cell, but a footprint ray ended in it.
    EXPECT_FLOAT_EQ(map.find(cell)->probabilityOf(cup), wall_in_footprint ? 0.5f * 0.85f : 0.5f)
        << wall_in_footprint;
  }
}

TEST(SemanticMapVisibility, DecayIsMultiplicationByKOnEveryClass) {
  SemanticMap map(testOptions());
  const VoxelKey front{-1, 0, 20};  // centre (-0.025, 0.025, 1.025): pixel (7.3, 26.7)
  map.setProbability(front, map.classId("cup"), 0.6f);
  map.setProbability(front, map.classId("chair"), 0.3f);
  const DepthFixture view(2.0f);
  ASSERT_TRUE(map.integrate(view.frame(1)).ok());
  ASSERT_TRUE(map.integrate(view.frame(2)).ok());
  EXPECT_NEAR(probabilityAt(map, front, "cup"), 0.6 * kK * kK, 1e-6);
  EXPECT_NEAR(probabilityAt(map, front, "chair"), 0.3 * kK * kK, 1e-6);
}

TEST(SemanticMapVisibility, DecayedCellsUnderPruneBelowAreRemoved) {
  SemanticMap map(testOptions());
  const ClassId cup = map.classId("cup");
  const VoxelKey front{0, 0, 20};
  const VoxelKey keep{0, 0, 50};
  map.setProbability(front, cup, 0.03f);
  map.setProbability(keep, cup, 0.03f);
  const DepthFixture view(2.0f);
  // 0.03 -> 0.0255 -> 0.021675 -> 0.0184 (< 0.02)
  for (std::uint32_t seq = 1; seq <= 2; ++seq) {
    auto r = map.integrate(view.frame(seq));
    ASSERT_TRUE(r.ok());
    EXPECT_EQ(r->pruned_cells, 0u);
    ASSERT_NE(map.find(front), nullptr);
  }
  EXPECT_NEAR(map.find(front)->probabilityOf(cup), 0.03 * kK * kK, 1e-7);
  auto r = map.integrate(view.frame(3));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->decayed_cells, 1u);
  EXPECT_EQ(r->pruned_cells, 1u);
  EXPECT_EQ(r->cells, 1u);
  EXPECT_EQ(map.find(front), nullptr);
  ASSERT_NE(map.find(keep), nullptr);
  EXPECT_EQ(map.find(keep)->probabilityOf(cup), 0.03f);
}

TEST(SemanticMapVisibility, ObservedCellIsNotDecayedInTheSameFrame) {
  SemanticMap map(testOptions());
  const VoxelKey front{0, 0, 20};
  map.setProbability(front, map.classId("cup"), 0.5f);
  const DepthFixture view(2.0f);
  FrameUpdate f = view.frame(1);
  f.detections.push_back(detection("cup", 1.0f, {map.centreOf(front)}));
  auto r = map.integrate(f);
  ASSERT_TRUE(r.ok());
  EXPECT_NEAR(probabilityAt(map, front, "cup"), kK * 0.5 + (1 - kK), 1e-6);
  EXPECT_EQ(r->decayed_cells, 0u);
  EXPECT_EQ(r->observed_cells, 1u);
}

TEST(SemanticMapVisibility, FrameWithoutIntrinsicsDecaysNothing) {
  SemanticMap map(testOptions());
  const VoxelKey front{0, 0, 20};
  map.setProbability(front, map.classId("cup"), 0.5f);
  const DepthFixture view(2.0f);
  FrameUpdate f = view.frame(1);
  f.intrinsics.reset();
  auto r = map.integrate(f);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->decayed_cells, 0u);
  EXPECT_EQ(probabilityAt(map, front, "cup"), 0.5f);
}

TEST(SemanticMapVisibility, FrameWithoutCloudDecaysNothing) {
  SemanticMap map(testOptions());
  const VoxelKey front{0, 0, 20};
  map.setProbability(front, map.classId("cup"), 0.5f);
  FrameUpdate f = frameWith(1);
  f.intrinsics = intrinsicsFor(40, 30);
  auto r = map.integrate(f);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->decayed_cells, 0u);
  EXPECT_EQ(probabilityAt(map, front, "cup"), 0.5f);
}

TEST(SemanticMapVisibility, DecayOptionOffDecaysNothing) {
  FusionOptions o = testOptions();
  o.decay = false;
  SemanticMap map(o);
  const VoxelKey front{0, 0, 20};
  map.setProbability(front, map.classId("cup"), 0.5f);
  const DepthFixture view(2.0f);
  auto r = map.integrate(view.frame(1));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->decayed_cells, 0u);
  EXPECT_EQ(probabilityAt(map, front, "cup"), 0.5f);
}

TEST(SemanticMapVisibility, PixelsWithoutDepthJudgeNothing) {
  SemanticMap map(testOptions());
  const VoxelKey front{0, 0, 20};
  map.setProbability(front, map.classId("cup"), 0.5f);
  const DepthFixture view(kNan);
  auto r = map.integrate(view.frame(1));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->decayed_cells, 0u);
  EXPECT_EQ(probabilityAt(map, front, "cup"), 0.5f);
}

TEST(SemanticMapVisibility, CellsBeyondMaxViewDepthKeep) {
  SemanticMap map(testOptions());  // max_view_depth_m 6
  const ClassId cup = map.classId("cup");
  const VoxelKey near_cell{0, 0, 100};  // centre 5.025
  const VoxelKey far_cell{0, 0, 140};   // centre 7.025
  map.setProbability(near_cell, cup, 0.5f);
  map.setProbability(far_cell, cup, 0.5f);
  const DepthFixture view(10.0f);
  auto r = map.integrate(view.frame(1));
  ASSERT_TRUE(r.ok());
  EXPECT_FLOAT_EQ(map.find(near_cell)->probabilityOf(cup), 0.5f * 0.85f);
  EXPECT_EQ(map.find(far_cell)->probabilityOf(cup), 0.5f);
  EXPECT_EQ(r->decayed_cells, 1u);
}

TEST(SemanticMapVisibility, OnlyTheImagedPartOfAWallCountsAsSeen) {
  SemanticMap map(testOptions());
  const ClassId cup = map.classId("cup");
  // Depth only in the left half of the image (u < 20); NaN elsewhere.
  const OrganizedCloud cloud =
      test::makeCloud(40, 30, [](int u, int) { return u < 20 ? 2.0f : kNan; });
  // At z = 1.025 the footprint is +-6 px. x = -0.025: u = 500 * -0.025 / 1.025 + 19.5 = 7.3,
  // footprint u in [1.3, 13.3]: depth. x = +0.025: u = 31.7, footprint [25.7, 37.7]: NaN.
  const VoxelKey left{-1, 0, 20};
  const VoxelKey right{0, 0, 20};
  map.setProbability(left, cup, 0.5f);
  map.setProbability(right, cup, 0.5f);
  FrameUpdate f = frameWith(1);
  f.cloud = &cloud;
  f.intrinsics = intrinsicsFor(40, 30);
  ASSERT_TRUE(map.integrate(f).ok());
  EXPECT_FLOAT_EQ(map.find(left)->probabilityOf(cup), 0.5f * 0.85f);
  EXPECT_EQ(map.find(right)->probabilityOf(cup), 0.5f);
}

TEST(SemanticMapVisibility, UsesTheInverseOfTheSensorPose) {
  SemanticMap map(testOptions());
  const ClassId cup = map.classId("cup");
  const VoxelKey front{0, 0, 0};      // map z 0.025 = sensor z 1.025
  const VoxelKey occluded{0, 0, 30};  // map z 1.525 = sensor z 2.525
  map.setProbability(front, cup, 0.5f);
  map.setProbability(occluded, cup, 0.5f);
  const DepthFixture view(2.0f);
  FrameUpdate f = view.frame(1);
  f.T_map_sensor = translation(0, 0, -1.0);
  ASSERT_TRUE(map.integrate(f).ok());
  EXPECT_FLOAT_EQ(map.find(front)->probabilityOf(cup), 0.5f * 0.85f);
  EXPECT_EQ(map.find(occluded)->probabilityOf(cup), 0.5f);
}

TEST(SemanticMapVisibility, UsesTheSensorOrientation) {
  SemanticMap map(testOptions());
  const ClassId cup = map.classId("cup");
  const VoxelKey along_x{20, 0, 0};  // map (1.025, 0.025, 0.025)
  const VoxelKey along_z{0, 0, 20};  // map (0.025, 0.025, 1.025)
  map.setProbability(along_x, cup, 0.5f);
  map.setProbability(along_z, cup, 0.5f);
  const DepthFixture view(2.0f);
  FrameUpdate f = view.frame(1);
  // The camera looks along map +x: sensor x = map -y, sensor y = map -z, sensor z = map +x.
  Eigen::Matrix3d R;
  R << 0, 0, 1,  //
      -1, 0, 0,  //
      0, -1, 0;
  f.T_map_sensor = Eigen::Isometry3d::Identity();
  f.T_map_sensor.linear() = R;
  ASSERT_TRUE(map.integrate(f).ok());
  EXPECT_FLOAT_EQ(map.find(along_x)->probabilityOf(cup), 0.5f * 0.85f);
  EXPECT_EQ(map.find(along_z)->probabilityOf(cup), 0.5f);  // sensor z 0.025: not seen
}

// ------------------------------------------------------------------------------------------
// Rejected frames change nothing

class SemanticMapRejects : public ::testing::Test {
 protected:
  void SetUp() override {
    const FrameUpdate first = frameWith(
        5, {detection("cup", 0.9f,
                      {map_.centreOf(VoxelKey{0, 0, 20}), map_.centreOf(VoxelKey{1, 0, 20})})});
    ASSERT_TRUE(map_.integrate(first).ok());
    map_.setProbability(VoxelKey{0, 0, 21}, map_.classId("chair"), 0.5f);  // decays if judged
    before_ = snapshot(map_);
    classes_ = map_.classNames();
  }

  /// A valid frame 6 that would change the map: a new class, a new cell and a decaying one.
  FrameUpdate validNext() const {
    FrameUpdate f = frameWith(6, {detection("bottle", 0.8f, {map_.centreOf(VoxelKey{3, 3, 30})})});
    f.cloud = &view_.cloud;
    f.intrinsics = view_.K;
    return f;
  }

  void expectRejectedAndUnchanged(const FrameUpdate& f, const char* what) {
    const auto r = map_.integrate(f);
    EXPECT_FALSE(r.ok()) << what;
    if (!r.ok()) {
      EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument) << what;
    }
    EXPECT_EQ(map_.size(), before_.size()) << what;
    EXPECT_EQ(map_.lastSequence(), 5u) << what;
    EXPECT_TRUE(snapshot(map_) == before_) << what;
    EXPECT_EQ(map_.classNames(), classes_) << what;
  }

  SemanticMap map_{testOptions()};
  DepthFixture view_{2.0f};
  std::map<VoxelKey, CellSnapshot> before_;
  std::vector<std::string> classes_;
};

TEST_F(SemanticMapRejects, TheValidFrameDoesChangeTheMap) {
  ASSERT_TRUE(map_.integrate(validNext()).ok());
  EXPECT_EQ(map_.lastSequence(), 6u);
  EXPECT_FALSE(snapshot(map_) == before_);
}

TEST_F(SemanticMapRejects, NonIncreasingSequence) {
  FrameUpdate f = validNext();
  f.sequence = 5;
  expectRejectedAndUnchanged(f, "equal sequence");
  f.sequence = 4;
  expectRejectedAndUnchanged(f, "lower sequence");
  f.sequence = 0;
  expectRejectedAndUnchanged(f, "sequence 0");
  ASSERT_TRUE(map_.integrate(validNext()).ok());  // 6 still accepted afterwards
}

TEST_F(SemanticMapRejects, SequenceZeroOnAFreshMap) {
  SemanticMap fresh(testOptions());
  const auto r =
      fresh.integrate(frameWith(0, {detection("cup", 1.0f, {Eigen::Vector3f(0.0f, 0.0f, 1.0f)})}));
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(fresh.size(), 0u);
  EXPECT_EQ(fresh.lastSequence(), 0u);
}

TEST_F(SemanticMapRejects, NonFinitePose) {
  FrameUpdate f = validNext();
  f.T_map_sensor.translation().x() = std::nan("");
  expectRejectedAndUnchanged(f, "NaN translation");
  f = validNext();
  f.T_map_sensor.linear()(1, 2) = std::numeric_limits<double>::infinity();
  expectRejectedAndUnchanged(f, "infinite rotation entry");
}

TEST_F(SemanticMapRejects, NonFiniteSamplePose) {
  FrameUpdate f = validNext();
  Eigen::Isometry3d bad = Eigen::Isometry3d::Identity();
  bad.translation().z() = std::nan("");
  f.samples_map_sensor = {Eigen::Isometry3d::Identity(), bad, Eigen::Isometry3d::Identity()};
  expectRejectedAndUnchanged(f, "NaN sample pose");
}

TEST_F(SemanticMapRejects, NonFinitePoint) {
  FrameUpdate f = validNext();
  f.detections.push_back(
      detection("cup", 0.5f, {Eigen::Vector3f(0.1f, 0.1f, 1.0f), Eigen::Vector3f(kNan, 0, 1)}));
  expectRejectedAndUnchanged(f, "NaN point");
  f = validNext();
  f.detections[0].points_S.push_back(
      Eigen::Vector3f(0, std::numeric_limits<float>::infinity(), 1.0f));
  expectRejectedAndUnchanged(f, "infinite point");
}

TEST_F(SemanticMapRejects, ScoreOutsideZeroOne) {
  for (float s : {1.01f, -0.01f, kNan, std::numeric_limits<float>::infinity()}) {
    FrameUpdate f = validNext();
    f.detections.push_back(detection("cup", s, {map_.centreOf(VoxelKey{0, 0, 20})}));
    expectRejectedAndUnchanged(f, ("score " + std::to_string(s)).c_str());
  }
}

TEST_F(SemanticMapRejects, BoundaryScoresAreAccepted) {
  FrameUpdate f = validNext();
  f.detections.push_back(detection("cup", 0.0f, {map_.centreOf(VoxelKey{9, 9, 9})}));
  f.detections.push_back(detection("cup", 1.0f, {map_.centreOf(VoxelKey{8, 8, 8})}));
  EXPECT_TRUE(map_.integrate(f).ok());
}

TEST_F(SemanticMapRejects, CloudNotMatchingTheIntrinsics) {
  FrameUpdate f = validNext();
  const OrganizedCloud wider = test::makeCloud(41, 30, [](int, int) { return 2.0f; });
  f.cloud = &wider;
  expectRejectedAndUnchanged(f, "cloud wider than the intrinsics");

  OrganizedCloud short_cloud = view_.cloud;
  short_cloud.points_C.pop_back();
  f.cloud = &short_cloud;
  expectRejectedAndUnchanged(f, "cloud with fewer points than width * height");

  f = validNext();
  PinholeIntrinsics K = view_.K;
  K.height = 31;
  f.intrinsics = K;
  expectRejectedAndUnchanged(f, "intrinsics taller than the cloud");
}

TEST_F(SemanticMapRejects, InvalidIntrinsics) {
  FrameUpdate f = validNext();
  PinholeIntrinsics K = view_.K;
  K.fx = 0.0;
  f.intrinsics = K;
  expectRejectedAndUnchanged(f, "fx = 0");
}

TEST_F(SemanticMapRejects, NonFiniteStamp) {
  FrameUpdate f = validNext();
  f.stamp = std::nan("");
  expectRejectedAndUnchanged(f, "NaN stamp");
}

TEST_F(SemanticMapRejects, DetectionWithoutClassName) {
  FrameUpdate f = validNext();
  f.detections.push_back(detection("  _ ", 0.5f, {map_.centreOf(VoxelKey{0, 0, 20})}));
  expectRejectedAndUnchanged(f, "blank class name");
}

// ------------------------------------------------------------------------------------------
// The hash index under many inserts and removals

/// Checks the map against a model of key -> probability of its single class `cls`.
void expectMatchesModel(const SemanticMap& map, const std::map<VoxelKey, float>& model, ClassId cls,
                        int half_extent) {
  ASSERT_EQ(map.size(), model.size());
  std::set<VoxelKey> seen;
  std::size_t visits = 0;
  map.forEach([&](const VoxelKey& key, const MapCell& cell) {
    ++visits;
    EXPECT_TRUE(seen.insert(key).second)
        << "duplicate key " << key.x << "," << key.y << "," << key.z;
    const auto it = model.find(key);
    ASSERT_NE(it, model.end()) << "unexpected key " << key.x << "," << key.y << "," << key.z;
    EXPECT_NEAR(cell.probabilityOf(cls), it->second, 1e-6);
  });
  EXPECT_EQ(visits, model.size());
  for (const auto& [key, p] : model) {
    const MapCell* cell = map.find(key);
    ASSERT_NE(cell, nullptr) << key.x << "," << key.y << "," << key.z;
    EXPECT_NEAR(cell->probabilityOf(cls), p, 1e-6);
    EXPECT_EQ(classCount(*cell), 1);
  }
  for (int x = -half_extent - 1; x <= half_extent; ++x) {
    for (int y = -half_extent - 1; y <= half_extent; ++y) {
      for (int z = -half_extent - 1; z <= half_extent; ++z) {
        const VoxelKey key{x, y, z};
        if (model.count(key) == 0) {
          ASSERT_EQ(map.find(key), nullptr) << x << "," << y << "," << z;
        }
      }
    }
  }
}

TEST(SemanticMapHashIndex, RandomFusionAndPruningMatchesAModel) {
  SemanticMap map(testOptions());  // K 0.85, prune_below 0.02
  const float k = 0.85f;
  const float prune = 0.02f;
  const ClassId cup = map.classId("cup");
  constexpr int kHalf = 10;  // keys in [-10, 10)^3: 8000 cells
  std::mt19937 rng(20240611u);
  std::uniform_int_distribution<int> coord(-kHalf, kHalf - 1);
  std::uniform_real_distribution<float> strong(0.1f, 1.0f);
  // Growth phases (30% of the observations score 0) alternate with decay phases (97%) of 40
  // frames, so that cells come and go in random order.
  std::bernoulli_distribution zero_in_growth(0.3);
  std::bernoulli_distribution zero_in_decay(0.97);
  std::map<VoxelKey, float> model;
  std::size_t removals = 0;
  std::size_t max_size = 0;
  for (std::uint32_t seq = 1; seq <= 300; ++seq) {
    const bool decaying = ((seq - 1) / 40) % 2 == 1;
    // 4000 distinct cells (half the cube), each its own detection with its own score.
    std::set<VoxelKey> used;
    std::vector<ObservedDetection> dets;
    std::size_t expected_pruned = 0;
    while (dets.size() < 4000) {
      const VoxelKey key{coord(rng), coord(rng), coord(rng)};
      if (!used.insert(key).second) continue;
      const bool zero = decaying ? zero_in_decay(rng) : zero_in_growth(rng);
      const float score = zero ? 0.0f : strong(rng);
      dets.push_back(detection("cup", score, {map.centreOf(key)}));
      // The model, from the documented rule: p <- K p + (1 - K) s, removed under prune.
      const auto it = model.find(key);
      float p = it == model.end() ? 0.0f : it->second * k;
      p += (1.0f - k) * score;
      if (p < prune) {
        if (it != model.end()) {
          model.erase(it);
          ++removals;
        }
        ++expected_pruned;
      } else {
        model[key] = p;
      }
    }
    const auto r = map.integrate(frameWith(seq, std::move(dets)));
    ASSERT_TRUE(r.ok()) << r.error().message;
    ASSERT_EQ(r->pruned_cells, expected_pruned) << seq;
    ASSERT_EQ(map.size(), model.size()) << seq;
    max_size = std::max(max_size, map.size());
    if (seq % 25 == 0) {
      expectMatchesModel(map, model, cup, kHalf);
      if (HasFatalFailure()) return;
    }
  }
  // The test exercised growth past several rehashes and many removals.
  EXPECT_GT(max_size, 2048u);
  EXPECT_GT(removals, 5000u);
}

TEST(SemanticMapHashIndex, SparseKeysInsertFindAndPruneInRandomOrder) {
  SemanticMap map(testOptions());
  const ClassId cup = map.classId("cup");
  std::mt19937 rng(7u);
  std::uniform_int_distribution<int> coord(-(1 << 19), (1 << 19) - 1);
  std::map<VoxelKey, float> model;
  while (model.size() < 20000) {
    const VoxelKey key{coord(rng), coord(rng), coord(rng)};
    const float p = 0.05f + 0.9f * static_cast<float>(model.size() % 97) / 97.0f;
    map.setProbability(key, cup, p);
    model[key] = p;
  }
  ASSERT_EQ(map.size(), model.size());
  // Remove cells by observing them with score 0 until they fall under prune_below, in random
  // order, a batch per frame.
  std::vector<VoxelKey> order;
  for (const auto& entry : model) order.push_back(entry.first);
  std::shuffle(order.begin(), order.end(), rng);
  order.resize(12000);
  std::uint32_t seq = 0;
  for (std::size_t begin = 0; begin < order.size(); begin += 1500) {
    const std::size_t end = std::min(order.size(), begin + 1500);
    // Score 0 until the batch is gone: p K^n < 0.02.
    for (int round = 0; round < 40; ++round) {
      std::vector<ObservedDetection> dets;
      for (std::size_t i = begin; i < end; ++i) {
        if (map.find(order[i]) != nullptr) {
          dets.push_back(detection("cup", 0.0f, {map.centreOf(order[i])}));
        }
      }
      if (dets.empty()) break;
      ASSERT_TRUE(map.integrate(frameWith(++seq, std::move(dets))).ok());
    }
    for (std::size_t i = begin; i < end; ++i) model.erase(order[i]);
    ASSERT_EQ(map.size(), model.size());
    for (const auto& [key, p] : model) {
      const MapCell* cell = map.find(key);
      ASSERT_NE(cell, nullptr);
      ASSERT_FLOAT_EQ(cell->probabilityOf(cup), p);
    }
    for (std::size_t i = begin; i < end; ++i) ASSERT_EQ(map.find(order[i]), nullptr);
  }
  std::set<VoxelKey> seen;
  map.forEach([&](const VoxelKey& key, const MapCell&) { EXPECT_TRUE(seen.insert(key).second); });
  EXPECT_EQ(seen.size(), model.size());
}

// ------------------------------------------------------------------------------------------
// Memory

TEST(SemanticMapMemory, GrowsWithSizeAndStaysCompact) {
  SemanticMap map(testOptions());
  const ClassId cup = map.classId("cup");
  const std::size_t empty_bytes = map.memoryBytes();
  EXPECT_GT(empty_bytes, 0u);
  std::size_t previous = empty_bytes;
  std::size_t at_1k = 0;
  for (int i = 0; i < 100000; ++i) {
    map.setProbability(VoxelKey{i % 50, (i / 50) % 50, i / 2500}, cup, 0.5f);
    const std::size_t bytes = map.memoryBytes();
    ASSERT_GE(bytes, previous) << i;
    previous = bytes;
    if (i + 1 == 1000) at_1k = bytes;
  }
  ASSERT_EQ(map.size(), 100000u);
  const std::size_t bytes = map.memoryBytes();
  EXPECT_GT(at_1k, empty_bytes);
  EXPECT_GT(bytes, 10 * at_1k);
  // At least the cells themselves: key and classes and probabilities.
  EXPECT_GE(bytes, map.size() * (sizeof(std::uint64_t) + sizeof(MapCell)));
  const double per_cell = static_cast<double>(bytes) / static_cast<double>(map.size());
  RecordProperty("bytes_per_cell_100k", std::to_string(per_cell));
  EXPECT_LT(per_cell, 80.0);
}

}  // namespace

TEST_F(SemanticMapRejects, PosesAndPointsBeyondTheKeysRangeOrTooManyPoses) {
  FrameUpdate far_pose = validNext();
  far_pose.T_map_sensor.translation() = Eigen::Vector3d(1e5, 0, 0);  // limit: 26 km at 5 cm
  FrameUpdate far_point = validNext();
  far_point.detections[0].points_S.push_back(Eigen::Vector3f(0, 0, 6e4f));
  FrameUpdate far_sample = validNext();
  Eigen::Isometry3d far = Eigen::Isometry3d::Identity();
  far.translation() = Eigen::Vector3d(0, -1e6, 0);
  far_sample.samples_map_sensor = {Eigen::Isometry3d::Identity(), far};
  FrameUpdate many = validNext();
  many.samples_map_sensor.assign(1001, Eigen::Isometry3d::Identity());
  for (const auto& [f, what] : {std::pair{far_pose, "far pose"},
                                {far_point, "far point"},
                                {far_sample, "far sample"},
                                {many, "1001 poses"}}) {
    const auto r = map_.integrate(f);
    ASSERT_FALSE(r.ok()) << what;
    EXPECT_EQ(r.error().code, ErrorCode::kOutOfRange) << what;
    EXPECT_TRUE(snapshot(map_) == before_) << what;
    EXPECT_EQ(map_.lastSequence(), 5u) << what;
  }
}

namespace {

// Every cell in storage order, with every field: the visibility rule's two paths must leave
// the same map, stored the same way.
std::vector<std::pair<std::uint64_t, MapCell>> storageOf(const SemanticMap& map) {
  std::vector<std::pair<std::uint64_t, MapCell>> out;
  map.forEach([&](const VoxelKey& k, const MapCell& c) { out.emplace_back(packVoxelKey(k), c); });
  return out;
}

bool sameCells(const MapCell& a, const MapCell& b) {
  return a.classes == b.classes && a.p == b.p && a.object == b.object && a.evidence == b.evidence &&
         a.last_observed == b.last_observed && a.observations == b.observations;
}

}  // namespace

TEST(SemanticMapVisibility, BlockTestDecaysExactlyTheCellsThePerCellScanDoes) {
  // A wide camera (about 80 degrees) moving and turning through a map of cells scattered
  // around it, near and far, in front and behind, many at the edges of its view; a wall with
  // holes and slopes; a detection each frame, so that cells are added and pruned on the way.
  FusionOptions o = testOptions();
  o.max_view_depth_m = 3.0;
  SemanticMap blocks(o);
  SemanticMap cells(o);
  cells.setBlockVisibility(false);
  const ClassId cup = blocks.classId("cup");
  ASSERT_EQ(cells.classId("cup"), cup);
  std::mt19937 rng(15);
  std::uniform_int_distribution<int> coordinate(-90, 90);  // +-4.5 m
  std::uniform_real_distribution<float> probability(0.021f, 0.9f);
  std::map<std::uint64_t, float> initial;
  for (int n = 0; n < 20000; ++n) {
    const VoxelKey k{coordinate(rng), coordinate(rng), coordinate(rng) / 3};
    const float p = probability(rng);
    blocks.setProbability(k, cup, p);
    cells.setProbability(k, cup, p);
    initial[packVoxelKey(k)] = p;
  }
  ASSERT_EQ(storageOf(blocks).size(), storageOf(cells).size());
  constexpr int kW = 64;
  constexpr int kH = 48;
  PinholeIntrinsics K;
  K.width = kW;
  K.height = kH;
  K.fx = 40.0;
  K.fy = 40.0;
  K.cx = 31.5;
  K.cy = 23.5;
  std::size_t decayed = 0;
  std::size_t pruned = 0;
  for (std::uint32_t seq = 1; seq <= 40; ++seq) {
    OrganizedCloud cloud;
    cloud.width = kW;
    cloud.height = kH;
    cloud.points_C.resize(static_cast<std::size_t>(kW) * kH);
    std::uniform_real_distribution<float> wall(1.0f, 3.5f);
    const float base = wall(rng);
    for (int v = 0; v < kH; ++v) {
      for (int u = 0; u < kW; ++u) {
        const bool hole = (u * 7 + v * 3 + static_cast<int>(seq)) % 11 == 0;
        const float z = hole ? std::numeric_limits<float>::quiet_NaN() : base + 0.02f * (u - v);
        cloud.points_C[static_cast<std::size_t>(v) * kW + u] =
            Eigen::Vector3f(static_cast<float>((u - K.cx) / K.fx) * z,
                            static_cast<float>((v - K.cy) / K.fy) * z, z);
      }
    }
    FrameUpdate f = frameWith(seq);
    f.T_map_sensor = translation(0.1 * std::sin(0.3 * seq), 0.05 * seq - 1.0, 0.02 * seq);
    f.T_map_sensor.rotate(Eigen::AngleAxisd(0.4 * seq, Eigen::Vector3d::UnitY()) *
                          Eigen::AngleAxisd(0.3 * std::sin(0.2 * seq), Eigen::Vector3d::UnitX()));
    ObservedDetection d{"cup", 0.3f, {}};
    for (int i = 0; i < 30; ++i) {
      d.points_S.emplace_back(0.05f * (i % 6), 0.05f * (i / 6), 1.5f);
    }
    f.detections.push_back(d);
    f.cloud = &cloud;
    f.intrinsics = K;
    auto a = blocks.integrate(f);
    auto b = cells.integrate(f);
    ASSERT_TRUE(a.ok()) << a.error().message;
    ASSERT_TRUE(b.ok()) << b.error().message;
    EXPECT_EQ(a->decayed_cells, b->decayed_cells) << "frame " << seq;
    EXPECT_EQ(a->pruned_cells, b->pruned_cells) << "frame " << seq;
    EXPECT_EQ(a->cells, b->cells) << "frame " << seq;
    decayed += b->decayed_cells;
    pruned += b->pruned_cells;
    const auto sa = storageOf(blocks);
    const auto sb = storageOf(cells);
    ASSERT_EQ(sa.size(), sb.size()) << "frame " << seq;
    for (std::size_t i = 0; i < sa.size(); ++i) {
      ASSERT_EQ(sa[i].first, sb[i].first) << "frame " << seq << ", cell " << i;
      ASSERT_TRUE(sameCells(sa[i].second, sb[i].second)) << "frame " << seq << ", cell " << i;
    }
  }
  // Not vacuous: cells decayed and were pruned, and most of the map was never in view.
  EXPECT_GT(decayed, 1000u);
  EXPECT_GT(pruned, 100u);
  std::size_t untouched = 0;
  cells.forEach([&](const VoxelKey& k, const MapCell& c) {
    const auto it = initial.find(packVoxelKey(k));
    untouched += it != initial.end() && c.probabilityOf(cup) == it->second;
  });
  EXPECT_GT(untouched, 5000u);
}
