// The steps before the refinement: correspondences, hypotheses from exact correspondences, and
// the score of a pose.
#include "semmap/localization/hypotheses.h"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

using namespace semmap;

namespace {

Eigen::Isometry3d planarPose(double x, double y, double yaw) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(x, y, 0.0);
  return T;
}

SemanticObject object(std::uint32_t id, const std::string& cls, const Eigen::Vector3f& centre,
                      float half_m) {
  SemanticObject o;
  o.id = id;
  o.class_name = cls;
  o.centroid = centre;
  o.box.min = centre - Eigen::Vector3f::Constant(half_m);
  o.box.max = centre + Eigen::Vector3f::Constant(half_m);
  return o;
}

// A detection of `o` seen exactly from T_map_P: its centroid and box corners in P.
LocalizeDetection detectionOf(const SemanticObject& o, const Eigen::Isometry3d& T_map_P,
                              std::uint32_t instance) {
  const Eigen::Isometry3f T_P_map = T_map_P.inverse().cast<float>();
  LocalizeDetection d;
  d.instance = instance;
  d.class_name = o.class_name;
  d.centroid_P = T_P_map * o.centroid;
  d.points_P = {d.centroid_P};
  d.box_P.extend(d.centroid_P - Eigen::Vector3f::Constant(0.05f));
  d.box_P.extend(d.centroid_P + Eigen::Vector3f::Constant(0.05f));
  return d;
}

double closest(const std::vector<Eigen::Isometry3d>& hyps, const Eigen::Isometry3d& truth) {
  double best = 1e9;
  for (const auto& T : hyps) {
    const Vector6d e = poseDifference(truth, T);
    best = std::min(best, e.head<3>().norm() + e.tail<3>().norm());
  }
  return best;
}

const std::vector<SemanticObject>& room() {
  static const std::vector<SemanticObject> objects{
      object(1, "chair", {1.0f, 2.0f, 0.45f}, 0.3f), object(2, "tv", {-1.0f, 2.5f, 0.6f}, 0.3f),
      object(3, "bottle", {0.2f, 3.0f, 0.9f}, 0.1f), object(4, "chair", {2.0f, 1.0f, 0.45f}, 0.3f),
      object(5, "oven", {-0.5f, 1.2f, 0.3f}, 0.3f)};
  return objects;
}

}  // namespace

TEST(Hypotheses, PairsGiveThePlanarPoseFromExactCorrespondences) {
  const Eigen::Isometry3d truth = planarPose(0.4, -0.7, 0.6);
  std::vector<LocalizeDetection> dets;
  for (std::size_t i = 0; i < 3; ++i) dets.push_back(detectionOf(room()[i], truth, i + 1));
  const auto corr = classCorrespondences(dets, room(), HypothesisOptions{}, std::nullopt, 0.0);
  // The chair pairs with both chairs, the tv and the bottle with theirs.
  EXPECT_EQ(corr.size(), 4u);
  EXPECT_EQ(matchedDetections(corr), 3u);
  const auto hyps = makeHypotheses(dets, room(), corr, PoseDof::kPlanar, HypothesisOptions{});
  ASSERT_FALSE(hyps.empty());
  EXPECT_LT(closest(hyps, truth), 1e-5);
  for (const auto& T : hyps) {
    EXPECT_NEAR(T.translation().z(), 0.0, 1e-12);
    EXPECT_NEAR(T.linear()(2, 2), 1.0, 1e-12);  // only yaw
  }
}

TEST(Hypotheses, TriplesGiveTheSixDofPoseFromExactCorrespondences) {
  Eigen::Isometry3d truth = planarPose(0.4, -0.7, 0.6);
  truth.translation().z() = 1.2;
  truth.rotate(Eigen::AngleAxisd(-1.9, Eigen::Vector3d::UnitX()));  // a camera tilted down
  std::vector<LocalizeDetection> dets;
  for (std::size_t i = 0; i < 4; ++i) dets.push_back(detectionOf(room()[i + 1], truth, i + 1));
  const auto corr = classCorrespondences(dets, room(), HypothesisOptions{}, std::nullopt, 0.0);
  const auto hyps = makeHypotheses(dets, room(), corr, PoseDof::kFull, HypothesisOptions{});
  ASSERT_FALSE(hyps.empty());
  EXPECT_LT(closest(hyps, truth), 1e-4);
}

TEST(Hypotheses, APriorGatesTheCorrespondences) {
  const Eigen::Isometry3d truth = planarPose(0.4, -0.7, 0.6);
  std::vector<LocalizeDetection> dets{detectionOf(room()[0], truth, 1)};
  // Without a prior the chair pairs with both chairs; with one near the truth, with its own.
  EXPECT_EQ(classCorrespondences(dets, room(), {}, std::nullopt, 0.0).size(), 2u);
  const auto gated = classCorrespondences(dets, room(), {}, planarPose(0.5, -0.6, 0.62), 0.5);
  ASSERT_EQ(gated.size(), 1u);
  EXPECT_EQ(room()[gated[0].object].id, 1u);
}

TEST(Hypotheses, ObjectsMuchSmallerThanTheDetectionDoNotPair) {
  std::vector<LocalizeDetection> dets{detectionOf(room()[2], Eigen::Isometry3d::Identity(), 1)};
  dets[0].box_P.extend(dets[0].centroid_P + Eigen::Vector3f(1.0f, 1.0f, 0.0f));  // 1.4 m wide
  EXPECT_TRUE(classCorrespondences(dets, room(), {}, std::nullopt, 0.0).empty());
}

TEST(ScoreHypothesis, TheTruePoseScoresHighestAndOffsetsLess) {
  // A map whose cells are two objects' solid boxes; detections are their front surfaces.
  SemanticMap map;
  const ClassId chair = map.classId("chair"), tv = map.classId("tv");
  auto fill = [&](ClassId c, const Eigen::Vector3f& min, const Eigen::Vector3f& max) {
    for (float x = min.x(); x < max.x(); x += 0.05f) {
      for (float y = min.y(); y < max.y(); y += 0.05f) {
        for (float z = min.z(); z < max.z(); z += 0.05f) {
          map.setProbability(map.keyOf({x, y, z}), c, 0.9f);
        }
      }
    }
  };
  fill(chair, {0.5f, 2.0f, 0.0f}, {1.0f, 2.5f, 0.9f});
  fill(tv, {-1.5f, 2.5f, 0.3f}, {-0.7f, 2.6f, 0.9f});
  ObjectTracker tracker;
  const std::vector<SemanticObject> objects = tracker.update(map, 1, 0.0);
  ASSERT_EQ(objects.size(), 2u);
  const Eigen::Isometry3d truth = planarPose(0.2, -0.5, 0.3);
  const Eigen::Isometry3f T_P_map = truth.inverse().cast<float>();
  std::vector<LocalizeDetection> dets;
  for (const SemanticObject& o : objects) {
    LocalizeDetection d;
    d.instance = o.id + 10;
    d.class_name = o.class_name;
    for (float x = o.box.min.x(); x <= o.box.max.x(); x += 0.02f) {
      for (float z = o.box.min.z(); z <= o.box.max.z(); z += 0.02f) {
        const Eigen::Vector3f p = T_P_map * Eigen::Vector3f(x, o.box.min.y() + 0.01f, z);
        d.points_P.push_back(p);
        d.box_P.extend(p);
      }
    }
    Eigen::Vector3f sum = Eigen::Vector3f::Zero();
    for (const auto& p : d.points_P) sum += p;
    d.centroid_P = sum / static_cast<float>(d.points_P.size());
    dets.push_back(std::move(d));
  }
  const HypothesisScore at_truth = scoreHypothesis(map, objects, dets, truth, {});
  // Surfaces against solid boxes: the centroid term is below 1, the others near it.
  EXPECT_GT(at_truth.score, 0.75);
  ASSERT_EQ(at_truth.matches.size(), 2u);
  for (const LocalizeMatch& m : at_truth.matches) {
    EXPECT_EQ(m.instance, m.object + 10);  // each detection to its own object
  }
  double previous = at_truth.score;
  for (double offset : {0.05, 0.15, 0.3, 0.6}) {
    const double s =
        scoreHypothesis(map, objects, dets, planarPose(offset, 0, 0) * truth, {}).score;
    EXPECT_LT(s, previous) << offset;
    previous = s;
  }
  EXPECT_LT(previous, 0.3);
  // A detection of a class the map lacks lowers the score: it is not explained.
  dets.push_back(dets[0]);
  dets.back().class_name = "oven";
  const HypothesisScore with_unknown = scoreHypothesis(map, objects, dets, truth, {});
  EXPECT_NEAR(with_unknown.score, at_truth.score * 2.0 / 3.0, 1e-9);
  EXPECT_EQ(with_unknown.matches.size(), 2u);
}

TEST(PoseDifference, IsTranslationInMapAxesAndRotationVector) {
  const Eigen::Isometry3d a = planarPose(1.0, 2.0, 0.3);
  const Eigen::Isometry3d b = planarPose(1.5, 1.0, 0.5);
  const Vector6d d = poseDifference(a, b);
  EXPECT_NEAR(d(0), 0.5, 1e-12);
  EXPECT_NEAR(d(1), -1.0, 1e-12);
  EXPECT_NEAR(d(5), 0.2, 1e-12);
  EXPECT_NEAR(d.segment<2>(3).norm(), 0.0, 1e-12);
}
