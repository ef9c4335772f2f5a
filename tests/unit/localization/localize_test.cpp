// localize() on rendered scenes with exact ground truth: a pose found without a prior, one
// object with a prior, ambiguity between two identical groups, and the refusals.
#include "semmap/localization/localize.h"

#include <cmath>
#include <memory>
#include <vector>

#include <gtest/gtest.h>

#include "semmap/segmentation/decode.h"
#include "semmap/sim/scene.h"

using namespace semmap;

namespace {

sim::RenderOptions halfKinect() {
  sim::RenderOptions o;
  o.intrinsics = PinholeIntrinsics{320, 240, 267.7, 269.6, 160.05, 123.8};
  return o;
}

sim::SceneObject boxObject(std::uint32_t id, const std::string& cls, double x, double y,
                           Eigen::Vector3d half) {
  sim::SceneObject o;
  o.id = id;
  o.class_name = cls;
  o.centre_W = Eigen::Vector3d(x, y, half.z());
  o.parts = {sim::Part{sim::Part::Shape::kBox, Eigen::Vector3d::Zero(), half}};
  sim::updateBounds(o);
  return o;
}

// A group of three objects of three classes, its corner at (x0, y0).
void addGroup(sim::Scene& scene, double x0, double y0, std::uint32_t first_id) {
  scene.objects.push_back(boxObject(first_id, "chair", x0, y0, {0.25, 0.25, 0.45}));
  scene.objects.push_back(boxObject(first_id + 1, "tv", x0 + 1.0, y0 + 0.4, {0.4, 0.08, 0.3}));
  scene.objects.push_back(boxObject(first_id + 2, "oven", x0 - 0.9, y0 + 0.5, {0.3, 0.3, 0.35}));
}

// A rendered frame; the mounting base_footprint -> sensor comes with it, and with_pose adds
// map -> base_footprint for mapping.
FrameInput frameOf(const sim::Scene& scene, const Eigen::Isometry3d& T_W_C, std::uint64_t seed,
                   bool with_pose) {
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
  const FrameNames names;
  const auto [T_map_base, T_base_sensor] = splitCameraPose(T_W_C);
  in.transforms = {{names.base_footprint, names.sensor, T_base_sensor, false}};
  if (with_pose) in.transforms.push_back({names.map, names.base_footprint, T_map_base, false});
  return in;
}

// A session mapped from cameras 2.6 m away looking at each target from the given angles (rad,
// about the target). A cell joins an object only once two frames saw it (K = 0.85, score 0.9).
std::unique_ptr<MappingSession> mapOf(const sim::Scene& scene,
                                      const std::vector<Eigen::Vector3d>& targets,
                                      const std::vector<double>& angles = {-2.2, -1.57, -0.9}) {
  SessionConfig c;
  c.fusion.voxel_m = 0.05;
  c.samples = 1;
  auto s = MappingSession::create(c);
  EXPECT_TRUE(s.ok());
  std::uint64_t seed = 1;
  for (const Eigen::Vector3d& t : targets) {
    for (double a : angles) {
      const Eigen::Vector3d eye = t + Eigen::Vector3d(2.6 * std::cos(a), 2.6 * std::sin(a), 1.2);
      auto r = (*s)->ingest(frameOf(scene, sim::lookAt(eye, t), seed++, true));
      EXPECT_TRUE(r.ok()) << r.error().message;
    }
  }
  return std::move(s.value());
}

double translationError(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.translation() - b.translation()).norm();
}

double angleError(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear() * b.linear().transpose()).angle();
}

}  // namespace

TEST(Localize, FindsTheRobotWithoutAPriorFromANewViewpoint) {
  sim::Scene scene;
  addGroup(scene, 0.0, 1.0, 1);
  scene.objects.push_back(boxObject(4, "cabinet", 1.8, 2.0, {0.3, 0.25, 0.6}));
  auto session = mapOf(scene, {Eigen::Vector3d(0.3, 1.4, 0.4)});
  ASSERT_GE(session->objects().objects().size(), 4u);
  const Eigen::Isometry3d T_W_C =
      sim::lookAt(Eigen::Vector3d(1.2, -1.3, 1.25), Eigen::Vector3d(0.4, 1.4, 0.4));
  auto answer = localize(*session, frameOf(scene, T_W_C, 99, false), std::nullopt);
  ASSERT_TRUE(answer.ok()) << answer.error().message;
  EXPECT_TRUE(answer->planar);
  EXPECT_EQ(answer->frame, "base_footprint");
  EXPECT_TRUE(answer->accepted);
  EXPECT_FALSE(answer->ambiguous);
  ASSERT_FALSE(answer->hypotheses.empty());
  const Eigen::Isometry3d truth = splitCameraPose(T_W_C).first;
  const LocalizeHypothesis& best = answer->hypotheses[0];
  EXPECT_LT(translationError(best.T_map_pose, truth), 0.05);
  EXPECT_LT(angleError(best.T_map_pose, truth), 2.0 * M_PI / 180.0);
  EXPECT_LT(translationError(answer->T_map_sensor(), T_W_C), 0.05);
  EXPECT_GE(best.matches.size(), 3u);
  for (const LocalizeMatch& m : best.matches) {
    const SemanticObject* o = session->objects().find(m.object);
    ASSERT_NE(o, nullptr);
    EXPECT_EQ(o->class_name, m.class_name);
    EXPECT_LT(m.residual_m, 0.05);
  }
  // The covariance is a covariance: symmetric, positive on the estimated axes.
  EXPECT_TRUE(validateCovariance(best.covariance).ok());
  EXPECT_GT(best.covariance(0, 0), 0.0);
  EXPECT_GT(best.covariance(5, 5), 0.0);
  EXPECT_EQ(best.covariance(2, 2), 0.0);
}

TEST(Localize, OneObjectAndAPriorAreEnoughForTheRefinement) {
  sim::Scene scene;
  scene.objects.push_back(boxObject(1, "cabinet", 0.0, 1.5, {0.3, 0.25, 0.6}));
  // Six views, so that each face the test's frame sees was seen twice and is in the object.
  auto session =
      mapOf(scene, {Eigen::Vector3d(0.0, 1.5, 0.6)}, {-2.4, -2.0, -1.6, -1.2, -0.8, -0.4});
  // Seen across a corner, so that two faces fix the pose along both walls of the box.
  const Eigen::Isometry3d T_W_C =
      sim::lookAt(Eigen::Vector3d(1.5, -0.1, 1.5), Eigen::Vector3d(0.0, 1.5, 0.5));
  const FrameInput frame = frameOf(scene, T_W_C, 50, false);
  auto without = localize(*session, frame, std::nullopt);
  ASSERT_FALSE(without.ok());
  EXPECT_EQ(without.error().code, ErrorCode::kUnprocessable);
  EXPECT_NE(without.error().message.find("1 detection matches"), std::string::npos)
      << without.error().message;
  EXPECT_NE(without.error().message.find("2 needed"), std::string::npos);

  const Eigen::Isometry3d truth = splitCameraPose(T_W_C).first;
  PosePrior prior;
  prior.T_map_pose = Eigen::Translation3d(0.2, -0.15, 0.0) * truth *
                     Eigen::AngleAxisd(0.08, Eigen::Vector3d::UnitZ());
  prior.covariance.diagonal() << 0.09, 0.09, 0.01, 0.01, 0.01, 0.03;
  auto with = localize(*session, frame, prior);
  ASSERT_TRUE(with.ok()) << with.error().message;
  ASSERT_FALSE(with->hypotheses.empty());
  EXPECT_TRUE(with->accepted);
  EXPECT_LT(translationError(with->hypotheses[0].T_map_pose, truth), 0.05);
  EXPECT_LT(angleError(with->hypotheses[0].T_map_pose, truth), 2.0 * M_PI / 180.0);
}

TEST(Localize, TwoIdenticalGroupsGiveTwoHypothesesAndAnAmbiguousAnswer) {
  sim::Scene scene;
  scene.half_x_m = 5.0;
  addGroup(scene, -2.0, 1.0, 1);
  addGroup(scene, 2.0, 1.0, 4);  // the same furniture 4 m along x
  auto session = mapOf(scene, {Eigen::Vector3d(-1.7, 1.4, 0.4), Eigen::Vector3d(2.3, 1.4, 0.4)});
  const Eigen::Isometry3d T_W_C =
      sim::lookAt(Eigen::Vector3d(-1.2, -1.0, 1.25), Eigen::Vector3d(-1.7, 1.4, 0.4));
  auto answer = localize(*session, frameOf(scene, T_W_C, 77, false), std::nullopt);
  ASSERT_TRUE(answer.ok()) << answer.error().message;
  ASSERT_GE(answer->hypotheses.size(), 2u);
  EXPECT_TRUE(answer->ambiguous);
  EXPECT_FALSE(answer->unambiguous());
  const Eigen::Isometry3d truth = splitCameraPose(T_W_C).first;
  const Eigen::Isometry3d twin = Eigen::Translation3d(4.0, 0.0, 0.0) * truth;
  // The true pose and its twin are the two best, in either order.
  bool found_truth = false, found_twin = false;
  for (std::size_t i = 0; i < 2; ++i) {
    const Eigen::Isometry3d& T = answer->hypotheses[i].T_map_pose;
    found_truth = found_truth || translationError(T, truth) < 0.1;
    found_twin = found_twin || translationError(T, twin) < 0.1;
  }
  EXPECT_TRUE(found_truth);
  EXPECT_TRUE(found_twin);
  // A prior near the truth settles it.
  PosePrior prior;
  prior.T_map_pose = Eigen::Translation3d(0.3, 0.2, 0.0) * truth;
  prior.covariance.diagonal() << 0.25, 0.25, 0.01, 0.01, 0.01, 0.05;
  auto settled = localize(*session, frameOf(scene, T_W_C, 77, false), prior);
  ASSERT_TRUE(settled.ok()) << settled.error().message;
  EXPECT_TRUE(settled->unambiguous());
  EXPECT_LT(translationError(settled->hypotheses[0].T_map_pose, truth), 0.05);
}

TEST(Localize, RefusesABadPriorCovarianceAndBadOptions) {
  sim::Scene scene;
  addGroup(scene, 0.0, 1.0, 1);
  auto session = mapOf(scene, {Eigen::Vector3d(0.3, 1.4, 0.4)});
  const FrameInput frame =
      frameOf(scene, sim::lookAt(Eigen::Vector3d(0.8, -1.3, 1.25), Eigen::Vector3d(0.3, 1.4, 0.4)),
              5, false);
  PosePrior prior;
  prior.covariance = Covariance6d::Zero();  // no uncertainty at all: not positive definite
  auto zero = localize(*session, frame, prior);
  ASSERT_FALSE(zero.ok());
  EXPECT_EQ(zero.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(zero.error().message.find("positive definite"), std::string::npos);
  prior.covariance = Covariance6d::Identity();
  prior.covariance(0, 1) = 0.5;  // not symmetric
  auto asym = localize(*session, frame, prior);
  ASSERT_FALSE(asym.ok());
  EXPECT_EQ(asym.error().code, ErrorCode::kInvalidArgument);
  prior.covariance = Covariance6d::Identity();
  prior.covariance(0, 0) = std::nan("");
  EXPECT_EQ(localize(*session, frame, prior).error().code, ErrorCode::kInvalidArgument);

  LocalizeOptions bad;
  bad.max_hypotheses = 0;
  EXPECT_EQ(
      localize(session->map(), session->objects().objects(), FrameTree{}, frame, std::nullopt, bad)
          .error()
          .code,
      ErrorCode::kOutOfRange);
  LocalizeOptions planar;
  planar.dof = LocalizeDof::kPlanar;
  FrameInput unmounted = frame;
  unmounted.transforms.clear();
  EXPECT_EQ(localize(session->map(), session->objects().objects(), FrameTree{}, unmounted,
                     std::nullopt, planar)
                .error()
                .code,
            ErrorCode::kInvalidArgument);
  // An empty map: nothing to match.
  auto empty = MappingSession::create(SessionConfig{});
  ASSERT_TRUE(empty.ok());
  auto none = localize(**empty, frame, std::nullopt);
  ASSERT_FALSE(none.ok());
  EXPECT_EQ(none.error().code, ErrorCode::kUnprocessable);
  EXPECT_NE(none.error().message.find("0 detections match"), std::string::npos)
      << none.error().message;
}
