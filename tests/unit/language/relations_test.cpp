#include "semmap/language/relations.h"

#include <gtest/gtest.h>

using namespace semmap;

namespace {

// An object whose box spans [lo, hi] (map frame, m), centroid in its middle.
SemanticObject box(std::uint32_t id, const std::string& cls, Eigen::Vector3f lo,
                   Eigen::Vector3f hi) {
  SemanticObject o;
  o.id = id;
  o.class_name = cls;
  o.box.extend(lo);
  o.box.extend(hi);
  o.centroid = 0.5f * (lo + hi);
  o.confidence = 0.9f;
  return o;
}

const RelationOptions kOptions;  // near 0.5 m, support 0.05 m, under share 0.5

// A 1 m x 1 m table, 0.75 m high, with its corner at the origin.
SemanticObject table() { return box(1, "dining table", {0, 0, 0}, {1, 1, 0.75f}); }

}  // namespace

TEST(Relations, BoxGapIsZeroForTouchingBoxesAndEuclideanOtherwise) {
  const auto a = box(1, "a", {0, 0, 0}, {1, 1, 1});
  EXPECT_DOUBLE_EQ(boxGap_m(a.box, box(2, "b", {1, 0, 0}, {2, 1, 1}).box), 0.0);   // a shared face
  EXPECT_DOUBLE_EQ(boxGap_m(a.box, box(2, "b", {1, 1, 1}, {2, 2, 2}).box), 0.0);   // a corner
  EXPECT_NEAR(boxGap_m(a.box, box(2, "b", {4, 5, 0}, {5, 6, 1}).box), 5.0, 1e-6);  // 3-4-5
  EXPECT_DOUBLE_EQ(boxGap_m(a.box, box(2, "b", {0.5f, 0.5f, 0.5f}, {2, 2, 2}).box), 0.0);
}

TEST(Relations, NearHoldsUpToTheDistanceInclusiveAndNeverForItself) {
  const auto a = box(1, "a", {0, 0, 0}, {1, 1, 1});
  const auto touching = box(2, "b", {1, 0, 0}, {2, 1, 1});
  ASSERT_TRUE(nearMeasure(a, touching, kOptions));
  EXPECT_DOUBLE_EQ(*nearMeasure(a, touching, kOptions), 0.0);
  const auto at_limit = box(3, "b", {1.5f, 0, 0}, {2, 1, 1});  // gap exactly 0.5 m
  ASSERT_TRUE(nearMeasure(a, at_limit, kOptions));
  EXPECT_NEAR(*nearMeasure(a, at_limit, kOptions), 0.5, 1e-6);
  EXPECT_FALSE(nearMeasure(a, box(4, "b", {1.51f, 0, 0}, {2, 1, 1}), kOptions));
  EXPECT_FALSE(nearMeasure(a, a, kOptions));
}

TEST(Relations, OnIsSupportBottomAtTheTopWithinTheToleranceAndOverlapInXY) {
  const auto t = table();
  const auto resting = box(2, "cup", {0.4f, 0.4f, 0.75f}, {0.5f, 0.5f, 0.87f});  // touching
  ASSERT_TRUE(onMeasure(resting, t, kOptions));
  EXPECT_NEAR(*onMeasure(resting, t, kOptions), 0.0, 1e-6);
  // Exactly the tolerance, above and sunk in (a box of the map is whole cells).
  const auto floating = box(3, "cup", {0.4f, 0.4f, 0.80f}, {0.5f, 0.5f, 0.92f});
  ASSERT_TRUE(onMeasure(floating, t, kOptions));
  EXPECT_NEAR(*onMeasure(floating, t, kOptions), 0.05, 1e-6);
  EXPECT_TRUE(onMeasure(box(4, "cup", {0.4f, 0.4f, 0.70f}, {0.5f, 0.5f, 0.82f}), t, kOptions));
  // Just past it.
  EXPECT_FALSE(onMeasure(box(5, "cup", {0.4f, 0.4f, 0.81f}, {0.5f, 0.5f, 0.93f}), t, kOptions));
  // At the right height but beside the table: footprints that only touch do not support.
  EXPECT_FALSE(onMeasure(box(6, "cup", {1.0f, 0.4f, 0.75f}, {1.1f, 0.5f, 0.87f}), t, kOptions));
  // Overhanging the edge still stands on it.
  EXPECT_TRUE(onMeasure(box(7, "cup", {0.95f, 0.4f, 0.75f}, {1.05f, 0.5f, 0.87f}), t, kOptions));
  // Support is one way: the table is not on the cup.
  EXPECT_FALSE(onMeasure(t, resting, kOptions));
}

TEST(Relations, UnderMeansBelowTheTopWithinTheFootprint) {
  const auto t = table();
  const auto crate = box(2, "box", {0.3f, 0.3f, 0}, {0.7f, 0.7f, 0.3f});
  ASSERT_TRUE(underMeasure(crate, t, kOptions));
  EXPECT_NEAR(*underMeasure(crate, t, kOptions), 0.45, 1e-6);
  // Half of its footprint inside is exactly the share required; less is not under.
  EXPECT_TRUE(underMeasure(box(3, "box", {0.8f, 0.3f, 0}, {1.2f, 0.7f, 0.3f}), t, kOptions));
  EXPECT_FALSE(underMeasure(box(4, "box", {0.9f, 0.3f, 0}, {1.3f, 0.7f, 0.3f}), t, kOptions));
  // A cup on the table is not under it, and the table is not under the cup (footprint).
  const auto cup = box(5, "cup", {0.4f, 0.4f, 0.75f}, {0.5f, 0.5f, 0.87f});
  EXPECT_FALSE(underMeasure(cup, t, kOptions));
  EXPECT_FALSE(underMeasure(t, cup, kOptions));
  // Its top exactly one tolerance below the table's top.
  EXPECT_TRUE(underMeasure(box(6, "box", {0.3f, 0.3f, 0}, {0.7f, 0.7f, 0.70f}), t, kOptions));
  EXPECT_FALSE(underMeasure(box(7, "box", {0.3f, 0.3f, 0}, {0.7f, 0.7f, 0.72f}), t, kOptions));
}

TEST(Relations, AboveAndBelowAreConversesAndOnIsAbove) {
  const auto t = table();
  const auto lamp = box(2, "lamp", {0.4f, 0.4f, 1.5f}, {0.6f, 0.6f, 1.7f});
  ASSERT_TRUE(aboveMeasure(lamp, t, kOptions));
  EXPECT_NEAR(*aboveMeasure(lamp, t, kOptions), 0.75, 1e-6);
  ASSERT_TRUE(belowMeasure(t, lamp, kOptions));
  EXPECT_NEAR(*belowMeasure(t, lamp, kOptions), 0.75, 1e-6);
  EXPECT_FALSE(aboveMeasure(t, lamp, kOptions));
  EXPECT_FALSE(belowMeasure(lamp, t, kOptions));
  const auto cup = box(3, "cup", {0.4f, 0.4f, 0.75f}, {0.5f, 0.5f, 0.87f});
  EXPECT_TRUE(aboveMeasure(cup, t, kOptions));
  // High up but off to the side is not above.
  EXPECT_FALSE(aboveMeasure(box(4, "lamp", {2, 2, 1.5f}, {2.2f, 2.2f, 1.7f}), t, kOptions));
}

TEST(Relations, BetweenIsInsideTheSegmentAndCloseToIt) {
  const auto p = box(1, "chair", {-0.1f, -0.1f, 0}, {0.1f, 0.1f, 1});
  const auto q = box(2, "chair", {1.9f, -0.1f, 0}, {2.1f, 0.1f, 1});
  const auto mid = box(3, "cup", {0.9f, 0.4f, 0}, {1.1f, 0.6f, 0.2f});  // centroid (1, 0.5)
  ASSERT_TRUE(betweenMeasure(mid, p, q, kOptions));
  EXPECT_NEAR(*betweenMeasure(mid, p, q, kOptions), 0.5, 1e-6);  // exactly the lateral limit
  EXPECT_FALSE(betweenMeasure(box(4, "cup", {0.9f, 0.5f, 0}, {1.1f, 0.7f, 0.2f}), p, q, kOptions));
  // Beyond an end, or at an end's centroid, is not between.
  EXPECT_FALSE(betweenMeasure(box(5, "cup", {2.4f, -0.1f, 0}, {2.6f, 0.1f, 1}), p, q, kOptions));
  EXPECT_FALSE(
      betweenMeasure(box(6, "cup", {-0.1f, -0.1f, 0}, {0.1f, 0.1f, 0.2f}), p, q, kOptions));
  // The ends must be two objects, and neither is the candidate.
  EXPECT_FALSE(betweenMeasure(mid, p, p, kOptions));
  EXPECT_FALSE(betweenMeasure(p, p, q, kOptions));
}

TEST(Relations, DirectionsAreWedgesSeenFromTheViewer) {
  // The viewer at the origin looks at the tv at (0, 2): left is -x, front is towards -y.
  const auto tv = box(1, "tv", {-0.1f, 1.9f, 0}, {0.1f, 2.1f, 1});
  const Eigen::Vector2d viewer(0, 0);
  auto at = [](std::uint32_t id, float x, float y) {
    return box(id, "cup", {x - 0.05f, y - 0.05f, 0}, {x + 0.05f, y + 0.05f, 0.1f});
  };
  using K = RelationKind;
  EXPECT_TRUE(directionMeasure(K::kLeftOf, at(2, -0.6f, 2), tv, viewer, kOptions));
  EXPECT_FALSE(directionMeasure(K::kRightOf, at(2, -0.6f, 2), tv, viewer, kOptions));
  EXPECT_TRUE(directionMeasure(K::kRightOf, at(3, 0.6f, 2), tv, viewer, kOptions));
  EXPECT_TRUE(directionMeasure(K::kInFrontOf, at(4, 0, 1.2f), tv, viewer, kOptions));
  EXPECT_FALSE(directionMeasure(K::kBehind, at(4, 0, 1.2f), tv, viewer, kOptions));
  EXPECT_TRUE(directionMeasure(K::kBehind, at(5, 0, 2.8f), tv, viewer, kOptions));
  // A diagonal (45 degrees) is in both wedges it borders.
  EXPECT_TRUE(directionMeasure(K::kLeftOf, at(6, -0.5f, 1.5f), tv, viewer, kOptions));
  EXPECT_TRUE(directionMeasure(K::kInFrontOf, at(6, -0.5f, 1.5f), tv, viewer, kOptions));
  // Seen from behind the tv, left and right swap.
  const Eigen::Vector2d behind(0, 4);
  EXPECT_TRUE(directionMeasure(K::kRightOf, at(2, -0.6f, 2), tv, behind, kOptions));
  EXPECT_TRUE(directionMeasure(K::kBehind, at(4, 0, 1.2f), tv, behind, kOptions));
  // Too far away, or the viewer standing at the reference: nothing.
  EXPECT_FALSE(directionMeasure(K::kLeftOf, at(7, -2.6f, 2), tv, viewer, kOptions));
  EXPECT_FALSE(directionMeasure(K::kLeftOf, at(2, -0.6f, 2), tv, Eigen::Vector2d(0, 2), kOptions));
  EXPECT_FALSE(directionMeasure(K::kNear, at(2, -0.6f, 2), tv, viewer, kOptions));
}

TEST(Relations, InsideIsTheCentroidInTheBox) {
  const auto cabinet = box(1, "cabinet", {0, 0, 0}, {1, 0.5f, 1});
  EXPECT_TRUE(insideMeasure(box(2, "cup", {0.4f, 0.2f, 0.3f}, {0.5f, 0.3f, 0.4f}), cabinet));
  // Half out, centroid on the face: still inside (inclusive); beyond it: not.
  EXPECT_TRUE(insideMeasure(box(3, "cup", {0.9f, 0.2f, 0.3f}, {1.1f, 0.3f, 0.4f}), cabinet));
  EXPECT_FALSE(insideMeasure(box(4, "cup", {1.0f, 0.2f, 0.3f}, {1.2f, 0.3f, 0.4f}), cabinet));
  EXPECT_FALSE(insideMeasure(cabinet, cabinet));
}
