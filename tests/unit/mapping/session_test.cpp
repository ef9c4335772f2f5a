// The whole per-frame pipeline on rendered scenes with exact ground truth.
#include "semmap/mapping/session.h"
#include "semmap/geometry/transform.h"

#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <tuple>

#include <gtest/gtest.h>

#include "semmap/mapping/map_io.h"
#include "semmap/segmentation/decode.h"
#include "semmap/sim/scene.h"

using namespace semmap;

namespace {

// Small frames keep the sanitizer build fast; the optics are the Kinect's at half size.
sim::RenderOptions halfKinect() {
  sim::RenderOptions o;
  o.intrinsics = PinholeIntrinsics{320, 240, 267.7, 269.6, 160.05, 123.8};
  return o;
}

SessionConfig config() {
  SessionConfig c;
  c.fusion.voxel_m = 0.05;
  c.samples = 10;
  return c;
}

sim::SceneObject boxObject(std::uint32_t id, const std::string& cls, Eigen::Vector3d centre,
                           Eigen::Vector3d half) {
  sim::SceneObject o;
  o.id = id;
  o.class_name = cls;
  o.centre_W = Eigen::Vector3d(centre.x(), centre.y(), half.z());
  o.parts = {sim::Part{sim::Part::Shape::kBox, Eigen::Vector3d::Zero(), half}};
  sim::updateBounds(o);
  return o;
}

// A rendered frame as a robot without odometry would post it: map -> base_footprint -> sensor,
// with masks dilated over the objects' borders.
FrameInput frameOf(const sim::Scene& scene, const Eigen::Isometry3d& T_W_C, std::uint64_t seed,
                   const FrameNames& names, const Covariance6d& covariance = Covariance6d::Zero()) {
  const sim::RenderOptions ro = halfKinect();
  const sim::RenderedFrame r = sim::renderFrame(scene, T_W_C, ro, seed);
  FrameInput in;
  in.stamp = static_cast<double>(seed);
  in.cloud = makeOrganizedCloud(r.depth, nullptr, ro.intrinsics).value();
  in.intrinsics = ro.intrinsics;
  in.mask.width = r.depth.width;
  in.mask.height = r.depth.height;
  sim::MaskDegradation degradation;
  degradation.dilate_px = 2;
  in.mask.ids = sim::degradeMask(r.gt_ids, r.depth.width, r.depth.height, degradation, seed);
  for (const sim::SceneObject& o : scene.objects) {
    in.mask.instances.push_back({o.id, o.class_name, 0.9f});
  }
  const auto [T_map_base, T_base_sensor] = splitCameraPose(T_W_C);
  in.transforms = {{names.map, names.base_footprint, T_map_base, false},
                   {names.base_footprint, names.sensor, T_base_sensor, false}};
  in.covariance = covariance;
  return in;
}

std::unique_ptr<MappingSession> newSession(const SessionConfig& c = config()) {
  auto s = MappingSession::create(c);
  EXPECT_TRUE(s.ok()) << s.error().message;
  return std::move(s.value());
}

std::map<std::string, int> countByClass(const std::vector<SemanticObject>& objects) {
  std::map<std::string, int> counts;
  for (const SemanticObject& o : objects) ++counts[o.class_name];
  return counts;
}

// The ground-truth centre of a scene object's box.
Eigen::Vector3f truthCentre(const sim::SceneObject& o) {
  return (o.centre_W + Eigen::AngleAxisd(o.yaw_rad, Eigen::Vector3d::UnitZ()) * o.box_centre_m)
      .cast<float>();
}

// Whether p lies in the object's true box grown by margin_m. The map holds the surfaces the
// camera saw, so an object's centroid lies towards the camera from the box's centre, inside it.
bool inTrueBox(const sim::SceneObject& o, const Eigen::Vector3f& p, double margin_m) {
  const Eigen::Vector3d local =
      Eigen::AngleAxisd(-o.yaw_rad, Eigen::Vector3d::UnitZ()) * (p.cast<double>() - o.centre_W) -
      o.box_centre_m;
  return (local.cwiseAbs().array() <= o.half_extents_m.array() + margin_m).all();
}

}  // namespace

TEST(SplitCameraPose, PutsTheBaseOnTheFloorUnderTheCameraWithItsHeading) {
  const Eigen::Isometry3d T_W_C = sim::lookAt(Eigen::Vector3d(1, 2, 1.3), Eigen::Vector3d(1, 4, 0));
  const auto [T_W_B, T_B_C] = splitCameraPose(T_W_C);
  EXPECT_NEAR(T_W_B.translation().z(), 0.0, 1e-12);
  EXPECT_NEAR(T_W_B.translation().x(), 1.0, 1e-12);
  EXPECT_NEAR(T_W_B.translation().y(), 2.0, 1e-12);
  // The camera looks along +y: the base's x axis (forward, REP 103) points there too.
  EXPECT_NEAR((T_W_B.linear() * Eigen::Vector3d::UnitX()).y(), 1.0, 1e-9);
  EXPECT_TRUE((T_W_B * T_B_C).isApprox(T_W_C, 1e-12));
}

TEST(MappingSession, DemoSceneGivesEveryObjectWithItsClassAtItsPlace) {
  const sim::Scene scene = sim::demoScene();
  auto session = newSession();
  const auto poses = sim::demoTrajectory(12);
  std::map<std::uint32_t, std::string> ids_at_8;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    auto r = session->ingest(frameOf(scene, poses[i], i + 1, session->config().frames));
    ASSERT_TRUE(r.ok()) << r.error().message;
    EXPECT_EQ(r->sequence, i + 1);
    if (i + 1 == 8) {
      for (const auto& o : session->objects().objects()) ids_at_8[o.id] = o.class_name;
    }
  }
  const auto& objects = session->objects().objects();
  // Ids stay stable once every object is in the map.
  std::map<std::uint32_t, std::string> ids_at_12;
  for (const auto& o : objects) ids_at_12[o.id] = o.class_name;
  EXPECT_EQ(ids_at_12, ids_at_8);
  std::map<std::string, int> expected;
  for (const sim::SceneObject& o : scene.objects) ++expected[o.class_name];
  EXPECT_EQ(countByClass(objects), expected);
  // Every true object has the nearest object of its class inside its true box.
  for (const sim::SceneObject& truth : scene.objects) {
    const auto near = nearestObject(objects, truth.class_name, truthCentre(truth));
    ASSERT_TRUE(near.has_value()) << truth.class_name;
    EXPECT_TRUE(inTrueBox(truth, near->first.centroid, 0.05))
        << truth.class_name << " " << truth.id << " at " << near->first.centroid.transpose();
  }
  // The nearest bottle from a point beside bottle 9 is bottle 9, not bottle 6.
  const sim::SceneObject* b9 = nullptr;
  const sim::SceneObject* b6 = nullptr;
  for (const auto& o : scene.objects) {
    if (o.id == 9) b9 = &o;
    if (o.id == 6) b6 = &o;
  }
  ASSERT_TRUE(b9 != nullptr && b6 != nullptr);
  const Eigen::Vector3f beside9 = truthCentre(*b9) + Eigen::Vector3f(-0.3f, 0, 0);
  const auto nearest = nearestObject(objects, "bottle", beside9);
  ASSERT_TRUE(nearest.has_value());
  EXPECT_LT((nearest->first.centroid - truthCentre(*b9)).norm(), 0.1f);
  EXPECT_GT((nearest->first.centroid - truthCentre(*b6)).norm(), 0.3f);
  ASSERT_TRUE(session->lastRobotPose().has_value());
  EXPECT_NEAR(session->lastRobotPose()->translation().z(), 0.0, 1e-9);
}

TEST(MappingSession, TwoObjectsOfOneClassSideBySideStayTwo) {
  sim::Scene scene;
  // Two boxes 15 cm apart (three voxels), seen from the front.
  scene.objects.push_back(boxObject(1, "box", {-0.2, 1.0, 0}, {0.125, 0.15, 0.15}));
  scene.objects.push_back(boxObject(2, "box", {0.2, 1.0, 0}, {0.125, 0.15, 0.15}));
  auto session = newSession();
  const auto poses = sim::orbit(Eigen::Vector3d(0, 1.0, 0), 1.8, 1.2, -2.0, -1.2, 8);
  for (std::size_t i = 0; i < poses.size(); ++i) {
    ASSERT_TRUE(session->ingest(frameOf(scene, poses[i], i + 1, session->config().frames)).ok());
  }
  const auto& objects = session->objects().objects();
  ASSERT_EQ(objects.size(), 2u);
  EXPECT_NE(objects[0].id, objects[1].id);
  const float x0 = std::min(objects[0].centroid.x(), objects[1].centroid.x());
  const float x1 = std::max(objects[0].centroid.x(), objects[1].centroid.x());
  EXPECT_NEAR(x0, -0.2f, 0.06f);
  EXPECT_NEAR(x1, 0.2f, 0.06f);
}

TEST(MappingSession, AnObjectMovedAwayDecaysFromItsOldPlaceOnceThatIsSeen) {
  sim::Scene scene;
  scene.objects.push_back(boxObject(1, "suitcase", {-0.5, 1.2, 0}, {0.2, 0.12, 0.3}));
  scene.objects.push_back(boxObject(2, "oven", {0.6, 1.4, 0}, {0.3, 0.28, 0.25}));
  auto session = newSession();
  const auto poses = sim::orbit(Eigen::Vector3d(0, 1.2, 0), 2.0, 1.3, -2.0, -1.1, 10);
  std::uint64_t seed = 1;
  for (const auto& T : poses) {
    ASSERT_TRUE(session->ingest(frameOf(scene, T, seed++, session->config().frames)).ok());
  }
  ASSERT_EQ(countByClass(session->objects().objects())["suitcase"], 1);

  // The suitcase moves 1.2 m to the left; the camera keeps looking at the old place. With
  // K = 0.85, 14 views take a cell from 0.9 to 0.9 * 0.85^14 = 0.093.
  scene.objects[0] = boxObject(1, "suitcase", {-1.7, 1.2, 0}, {0.2, 0.12, 0.3});
  for (const auto& T : sim::orbit(Eigen::Vector3d(0, 1.2, 0), 2.0, 1.3, -2.0, -1.1, 14)) {
    ASSERT_TRUE(session->ingest(frameOf(scene, T, seed++, session->config().frames)).ok());
  }
  const auto& objects = session->objects().objects();
  // Nothing of the suitcase is left where it stood: every cell there decayed below objects'
  // threshold, or was removed.
  std::string left;
  session->map().forEach([&](const VoxelKey& key, const MapCell& cell) {
    const Eigen::Vector3f c = session->map().centreOf(key);
    if (std::fabs(c.x() + 0.5f) < 0.25f && std::fabs(c.y() - 1.2f) < 0.2f &&
        cell.topProbability() >= session->config().fusion.min_probability) {
      left += "(" + std::to_string(c.x()) + ", " + std::to_string(c.y()) + ", " +
              std::to_string(c.z()) + ": " + std::to_string(cell.topProbability()) + ") ";
    }
  });
  EXPECT_EQ(left, "");
  // It is an object at its new place, and the oven never moved.
  const auto suitcase = nearestObject(objects, "suitcase", Eigen::Vector3f(-1.7f, 1.2f, 0.3f));
  ASSERT_TRUE(suitcase.has_value());
  EXPECT_TRUE(inTrueBox(scene.objects[0], suitcase->first.centroid, 0.05));
  const auto oven = nearestObject(objects, "oven", Eigen::Vector3f(0.6f, 1.4f, 0.25f));
  ASSERT_TRUE(oven.has_value());
  EXPECT_TRUE(inTrueBox(scene.objects[1], oven->first.centroid, 0.05));
  EXPECT_EQ(countByClass(objects)["suitcase"], 1);
}

TEST(MappingSession, PoseCovarianceSpreadsObservationsAndRunsRepeat) {
  sim::Scene scene;
  scene.objects.push_back(boxObject(1, "oven", {0.0, 1.5, 0}, {0.3, 0.28, 0.25}));
  const auto poses = sim::orbit(Eigen::Vector3d(0, 1.5, 0), 2.0, 1.3, -1.9, -1.3, 6);
  Covariance6d cov = Covariance6d::Zero();
  cov.diagonal() << 0.03 * 0.03, 0.03 * 0.03, 0, 0, 0, 0.02 * 0.02;
  auto run = [&](const Covariance6d& c) {
    auto session = newSession();
    for (std::size_t i = 0; i < poses.size(); ++i) {
      EXPECT_TRUE(
          session->ingest(frameOf(scene, poses[i], i + 1, session->config().frames, c)).ok());
    }
    return session;
  };
  auto exact = run(Covariance6d::Zero());
  auto noisy = run(cov);
  auto again = run(cov);
  // The noise spreads the same evidence over more cells, and lowers the peak.
  EXPECT_GT(noisy->map().size(), exact->map().size());
  ExportFilter all;
  all.min_probability = 0.0;
  EXPECT_EQ(exportJson(noisy->map(), all).bytes, exportJson(again->map(), all).bytes);
  ASSERT_EQ(exact->objects().objects().size(), 1u);
  ASSERT_EQ(noisy->objects().objects().size(), 1u);
  const SemanticObject& a = exact->objects().objects()[0];
  const SemanticObject& b = noisy->objects().objects()[0];
  EXPECT_LT(b.confidence, a.confidence);
  // Zero-mean noise moves the object little.
  EXPECT_LT((a.centroid - b.centroid).norm(), 0.05f);
  EXPECT_TRUE(inTrueBox(scene.objects[0], b.centroid, 0.05));
}

TEST(MappingSession, BadFramesAreRejectedAndChangeNothing) {
  sim::Scene scene;
  scene.objects.push_back(boxObject(1, "oven", {0.0, 1.5, 0}, {0.3, 0.28, 0.25}));
  auto session = newSession();
  const FrameNames& names = session->config().frames;
  const Eigen::Isometry3d T =
      sim::lookAt(Eigen::Vector3d(0, -0.5, 1.3), Eigen::Vector3d(0, 1.5, 0));
  ASSERT_TRUE(session->ingest(frameOf(scene, T, 1, names)).ok());
  const std::size_t cells = session->map().size();
  const std::string before = exportJson(session->map()).bytes;

  std::vector<std::pair<std::string, FrameInput>> bad;
  FrameInput f = frameOf(scene, T, 2, names);
  f.covariance(0, 0) = -0.1;
  bad.emplace_back("covariance not positive semi-definite", f);
  f = frameOf(scene, T, 2, names);
  f.covariance(0, 5) = 0.01;  // not symmetric
  bad.emplace_back("covariance not symmetric", f);
  f = frameOf(scene, T, 2, names);
  f.transforms.pop_back();
  bad.emplace_back("no path from the sensor to the map", f);
  f = frameOf(scene, T, 2, names);
  f.transforms[0].T_parent_child.matrix()(0, 3) = std::numeric_limits<double>::quiet_NaN();
  bad.emplace_back("NaN transform", f);
  f = frameOf(scene, T, 2, names);
  f.transforms[0].T_parent_child.linear() *= 1.1;
  bad.emplace_back("non-rigid transform", f);
  f = frameOf(scene, T, 2, names);
  f.transforms.push_back({names.sensor, names.map, Eigen::Isometry3d::Identity(), false});
  bad.emplace_back("a loop", f);
  f = frameOf(scene, T, 2, names);
  f.mask.ids.pop_back();
  f.mask.height -= 1;
  bad.emplace_back("mask of another size", f);
  f = frameOf(scene, T, 2, names);
  f.intrinsics->width = 100;
  bad.emplace_back("intrinsics that do not fit the cloud", f);
  f = frameOf(scene, T, 2, names);
  f.mask.instances[0].score = 1.5f;
  bad.emplace_back("score above 1", f);
  f = frameOf(scene, T, 2, names);
  for (int i = 0; i < 63; ++i) {
    f.transforms.push_back({"link" + std::to_string(i), "link" + std::to_string(i + 1),
                            Eigen::Isometry3d::Identity(), false});
  }
  bad.emplace_back("65 transforms", f);

  for (const auto& [what, frame] : bad) {
    const auto r = session->ingest(frame);
    EXPECT_FALSE(r.ok()) << what;
    EXPECT_EQ(session->frames(), 1u) << what;
    EXPECT_EQ(session->map().size(), cells) << what;
  }
  EXPECT_EQ(exportJson(session->map()).bytes, before);
  // The tree still works: the next good frame is frame 2.
  const auto r = session->ingest(frameOf(scene, T, 3, names));
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->sequence, 2u);
}

TEST(MappingSession, RejectsInvalidConfigurations) {
  SessionConfig c = config();
  c.method = "watershed";
  EXPECT_FALSE(MappingSession::create(c).ok());
  c = config();
  c.samples = 0;
  EXPECT_FALSE(MappingSession::create(c).ok());
  c = config();
  c.fusion.k = 1.0;
  EXPECT_FALSE(MappingSession::create(c).ok());
  c = config();
  c.frames.sensor = c.frames.map;
  EXPECT_FALSE(MappingSession::create(c).ok());
}

TEST(MappingSession, IncrementalRegroupingMatchesAFullOne) {
  sim::Scene scene;
  scene.objects.push_back(boxObject(1, "suitcase", {-0.5, 1.2, 0}, {0.2, 0.12, 0.3}));
  scene.objects.push_back(boxObject(2, "oven", {0.6, 1.4, 0}, {0.3, 0.28, 0.25}));
  scene.objects.push_back(boxObject(3, "suitcase", {0.0, 1.3, 0}, {0.15, 0.12, 0.2}));
  auto session = newSession();
  const auto poses = sim::orbit(Eigen::Vector3d(0, 1.2, 0), 2.0, 1.3, -2.0, -1.1, 6);
  std::uint64_t seed = 1;
  auto summary = [](const std::vector<SemanticObject>& objects) {
    std::multiset<std::tuple<std::string, std::size_t, int, int, int>> out;
    for (const auto& o : objects) {
      out.insert({o.class_name, o.voxels, static_cast<int>(std::lround(o.centroid.x() * 1000)),
                  static_cast<int>(std::lround(o.centroid.y() * 1000)),
                  static_cast<int>(std::lround(o.centroid.z() * 1000))});
    }
    return out;
  };
  for (int phase = 0; phase < 3; ++phase) {
    if (phase == 1) scene.objects[0] = boxObject(1, "suitcase", {-1.5, 1.2, 0}, {0.2, 0.12, 0.3});
    if (phase == 2) scene.objects.pop_back();
    for (const auto& T : poses) {
      ASSERT_TRUE(session->ingest(frameOf(scene, T, seed++, session->config().frames)).ok());
      SemanticMap copy = session->map();
      ObjectTracker fresh;
      EXPECT_EQ(summary(fresh.update(copy, session->frames(), 0.0)),
                summary(session->objects().objects()))
          << "frame " << session->frames();
    }
  }
}

TEST(MappingSession, PrepareChangesNothingAndApplyRefusesAStalePreparation) {
  const sim::Scene scene = sim::demoScene();
  const auto poses = sim::demoTrajectory(3);
  auto session = MappingSession::create(SessionConfig{});
  ASSERT_TRUE(session.ok());
  const FrameNames& names = (*session)->config().frames;
  const FrameInput a = frameOf(scene, poses[0], 1, names);
  const FrameInput b = frameOf(scene, poses[1], 2, names);
  // Both prepared from the empty session: preparing leaves it empty.
  auto pa = (*session)->prepare(a);
  auto pb = (*session)->prepare(b);
  ASSERT_TRUE(pa.ok() && pb.ok());
  EXPECT_EQ((*session)->map().size(), 0u);
  EXPECT_EQ((*session)->frames(), 0u);
  ASSERT_TRUE((*session)->apply(std::move(*pa)).ok());
  const std::size_t cells = (*session)->map().size();
  EXPECT_GT(cells, 0u);
  // b was prepared for the sequence a took: refused, nothing changes.
  const auto stale = (*session)->apply(std::move(*pb));
  ASSERT_FALSE(stale.ok());
  EXPECT_EQ((*session)->frames(), 1u);
  EXPECT_EQ((*session)->map().size(), cells);
  // Prepared again, it goes in as frame 2, as ingest() would put it.
  auto again = (*session)->prepare(b);
  ASSERT_TRUE(again.ok());
  const auto r = (*session)->apply(std::move(*again));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->sequence, 2u);
}
