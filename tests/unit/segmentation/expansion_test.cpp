// `expansion` on hand-built clouds: border outliers, seeds without depth or in a hole, the floor,
// a million points, and agreement with the reference.
#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

#include <gtest/gtest.h>

#include "semmap/segmentation/segmenter.h"
#include "semmap/sim/scene.h"
#include "test_util.h"

using namespace semmap;
using test::makeCloud;
using test::makeMask;

namespace {

constexpr float kNan = std::numeric_limits<float>::quiet_NaN();

Detection3D run(const std::string& method, const OrganizedCloud& cloud, const InstanceMask& mask,
                SegmenterOptions o = {}) {
  auto s = createSegmenter(method, o);
  EXPECT_TRUE(s.ok());
  auto frame = segmentFrame(**s, cloud, mask, ClassRegistry{});
  EXPECT_TRUE(frame.ok());
  return frame->detections.at(0);
}

std::size_t countFar(const Detection3D& d, float z_m) {
  return static_cast<std::size_t>(
      std::count_if(d.points_C.begin(), d.points_C.end(),
                    [z_m](const Eigen::Vector3f& p) { return p.z() > z_m; }));
}

}  // namespace

TEST(Expansion, DropsOutliersBehindTheBorderAndKeepsTheObject) {
  const OrganizedCloud cloud = makeCloud(120, 100, [](int u, int v) {
    return (u >= 40 && u < 80 && v >= 30 && v < 70) ? 1.5f : 3.0f;
  });
  const InstanceMask mask =
      makeMask(120, 100, [](int u, int v) { return u >= 36 && u < 84 && v >= 26 && v < 74; });
  const Detection3D d = run("expansion", cloud, mask);
  EXPECT_EQ(d.points_C.size(), 40u * 40u);
  EXPECT_EQ(countFar(d, 2.0f), 0u);
}

TEST(Expansion, KeepsTheDetectionWhenTheCentrePixelHasNoDepth) {
  OrganizedCloud cloud = makeCloud(120, 100, [](int u, int v) {
    if (u >= 55 && u < 65 && v >= 45 && v < 55) return kNan;  // a dark patch in the middle
    return (u >= 40 && u < 80 && v >= 30 && v < 70) ? 1.5f : 3.0f;
  });
  const InstanceMask mask =
      makeMask(120, 100, [](int u, int v) { return u >= 38 && u < 82 && v >= 28 && v < 72; });
  EXPECT_TRUE(run("expansion-reference", cloud, mask).dropped());
  const Detection3D d = run("expansion", cloud, mask);
  EXPECT_FALSE(d.dropped());
  EXPECT_EQ(d.points_C.size(), 40u * 40u - 100u);
  EXPECT_EQ(countFar(d, 2.0f), 0u);
}

namespace {

// A picture frame 1.5 m away whose middle shows the wall at 3 m; the mask covers the middle.
struct PictureFrame {
  OrganizedCloud cloud = makeCloud(120, 100, [](int u, int v) {
    const bool outer = u >= 30 && u < 90 && v >= 20 && v < 80;
    const bool hole = u >= 50 && u < 70 && v >= 40 && v < 60;
    return outer && !hole ? 1.5f : 3.0f;
  });
  InstanceMask mask =
      makeMask(120, 100, [](int u, int v) { return u >= 28 && u < 92 && v >= 18 && v < 82; });
};

}  // namespace

TEST(Expansion, KeepsTheObjectWhenTheCentreFallsInAHole) {
  const PictureFrame s;
  const Detection3D ref = run("expansion-reference", s.cloud, s.mask);
  EXPECT_FALSE(ref.dropped());
  EXPECT_GT(ref.points_C.size(), 200u);
  EXPECT_EQ(countFar(ref, 2.0f), ref.points_C.size());  // the paper's seed grows on the wall
  const Detection3D d = run("expansion", s.cloud, s.mask);
  EXPECT_EQ(d.points_C.size(), 60u * 60u - 20u * 20u);
  EXPECT_EQ(countFar(d, 2.0f), 0u);
}

TEST(Expansion, CentrePixelSeedFollowsThePaperWhenItHasDepth) {
  const PictureFrame s;
  SegmenterOptions o;
  o.expansion.seed = ExpansionOptions::Seed::kCentrePixel;
  const Detection3D d = run("expansion", s.cloud, s.mask, o);
  EXPECT_FALSE(d.dropped());
  EXPECT_GT(d.points_C.size(), 200u);
  EXPECT_EQ(countFar(d, 2.0f), d.points_C.size());
}

TEST(Expansion, IgnoresPointsBeyondTheRangeOfItsKeys) {
  // A wall 700 m away (or 40 m at 1 mm voxels) lies outside the octree and the voxel keys:
  // every method treats it as no depth instead of wrapping it onto the object.
  for (const auto& [voxel_m, far_m] : {std::pair{0.02, 700.0f}, std::pair{0.001, 40.0f}}) {
    const OrganizedCloud cloud = makeCloud(120, 100, [far = far_m](int u, int v) {
      return (u >= 40 && u < 80 && v >= 30 && v < 70) ? 1.5f : far;
    });
    const InstanceMask mask =
        makeMask(120, 100, [](int u, int v) { return u >= 30 && u < 90 && v >= 20 && v < 80; });
    SegmenterOptions o;
    o.voxel_m = voxel_m;
    for (const char* method : kSegmenterNames) {
      const Detection3D d = run(method, cloud, mask, o);
      EXPECT_EQ(countFar(d, 2.0f), 0u) << method << " at " << voxel_m;
    }
    EXPECT_EQ(run("direct", cloud, mask, o).points_C.size(), 40u * 40u);
  }
}

TEST(Expansion, SingleOutliersDoNotBridgeWithMinPointsPerVoxel) {
  // The face at 1.5 m and the wall at 1.56 m are 3 voxels apart; a line of isolated flying
  // pixels between them bridges the gap at min_points_per_voxel = 1 but not at 3.
  OrganizedCloud cloud = makeCloud(120, 100, [](int u, int v) {
    return (u >= 40 && u < 80 && v >= 30 && v < 70) ? 1.5f : 1.56f;
  });
  for (int k = 0; k < 3; ++k) {
    cloud.points_C[static_cast<std::size_t>(50) * 120 + 37 + k] *= (1.5f + 0.02f * (3 - k)) / 1.56f;
  }
  const InstanceMask mask =
      makeMask(120, 100, [](int u, int v) { return u >= 34 && u < 86 && v >= 24 && v < 76; });
  EXPECT_GT(countFar(run("expansion", cloud, mask), 1.55f), 100u);
  SegmenterOptions o;
  o.expansion.min_points_per_voxel = 3;
  const Detection3D d = run("expansion", cloud, mask, o);
  EXPECT_EQ(countFar(d, 1.55f), 0u);
  EXPECT_GE(d.points_C.size(), 40u * 40u);
}

namespace {

// A camera 0.25 m above the floor, looking horizontally; a box face 1.2 m away standing on the
// floor (y in [0.05, 0.25] m, y down); a wall at 3 m. The mask bleeds 12 px onto the floor.
struct BoxOnFloor {
  static constexpr float kCameraHeight = 0.25f;
  OrganizedCloud cloud;
  InstanceMask mask;
  BoxOnFloor() {
    const int w = 200, h = 240;
    const double f = 500.0, cx = (w - 1) / 2.0, cy = (h - 1) / 2.0;
    auto depth = [=](int u, int v) {
      float z = 3.0f;
      if (v > cy) z = std::min(z, static_cast<float>(kCameraHeight * f / (v - cy)));
      const double x = (u - cx) / f * 1.2, y = (v - cy) / f * 1.2;
      if (std::fabs(x) <= 0.1 && y >= 0.05 && y <= kCameraHeight) z = std::min(z, 1.2f);
      return z;
    };
    cloud = makeCloud(w, h, depth);
    mask = makeMask(w, h, [=](int u, int v) {
      const double x = (u - cx) / f * 1.2, y = (v - cy) / f * 1.2;
      const double bleed = 12 * 1.2 / f;
      return std::fabs(x) <= 0.1 + bleed && y >= 0.05 - bleed && y <= kCameraHeight + bleed;
    });
  }
  // Floor in front of the face, farther than contact_voxels (2 x 2 cm) plus a voxel from it.
  static std::size_t farFloorPoints(const Detection3D& d) {
    return static_cast<std::size_t>(
        std::count_if(d.points_C.begin(), d.points_C.end(),
                      [](const Eigen::Vector3f& p) { return p.z() < 1.2f - 0.065f; }));
  }
};

}  // namespace

TEST(Expansion, RemovesTheFloorGivenAsAPlane) {
  BoxOnFloor s;
  const Detection3D plain = run("expansion", s.cloud, s.mask);
  ASSERT_GT(BoxOnFloor::farFloorPoints(plain), 200u);  // the floor is connected to the box
  SegmenterOptions o;
  o.support_plane.mode = SupportPlaneOptions::Mode::kGiven;
  o.support_plane.plane_C = Plane{Eigen::Vector3d(0, -1, 0), BoxOnFloor::kCameraHeight};
  const Detection3D d = run("expansion", s.cloud, s.mask, o);
  EXPECT_EQ(BoxOnFloor::farFloorPoints(d), 0u);  // only the contact with the floor stays
  EXPECT_GT(d.points_C.size(), 1000u);           // the face itself
}

TEST(Expansion, TakesTheFramesFloorFromTheCall) {
  BoxOnFloor s;
  SegmenterOptions o;
  o.support_plane.mode = SupportPlaneOptions::Mode::kGiven;  // plane_C left at its default
  auto seg = createSegmenter("expansion", o);
  ASSERT_TRUE(seg.ok());
  const Plane floor{Eigen::Vector3d(0, -1, 0), BoxOnFloor::kCameraHeight};
  auto frame = segmentFrame(**seg, s.cloud, s.mask, ClassRegistry{}, floor);
  ASSERT_TRUE(frame.ok());
  ASSERT_TRUE(frame->support_plane_C.has_value());
  EXPECT_DOUBLE_EQ(frame->support_plane_C->d, BoxOnFloor::kCameraHeight);
  EXPECT_EQ(BoxOnFloor::farFloorPoints(frame->detections[0]), 0u);
  EXPECT_FALSE(
      segmentFrame(**seg, s.cloud, s.mask, ClassRegistry{}, Plane{Eigen::Vector3d(0, -2, 0), 0.25})
          .ok());  // not a unit normal
}

TEST(Expansion, RemovesTheFloorFoundByRansac) {
  BoxOnFloor s;
  SegmenterOptions o;
  o.support_plane.mode = SupportPlaneOptions::Mode::kRansac;
  auto seg = createSegmenter("expansion", o);
  ASSERT_TRUE(seg.ok());
  auto frame = segmentFrame(**seg, s.cloud, s.mask, ClassRegistry{});
  ASSERT_TRUE(frame.ok());
  ASSERT_TRUE(frame->support_plane_C.has_value());
  EXPECT_NEAR(frame->support_plane_C->normal.y(), -1.0, 0.01);
  EXPECT_NEAR(frame->support_plane_C->d, BoxOnFloor::kCameraHeight, 0.01);
  EXPECT_EQ(BoxOnFloor::farFloorPoints(frame->detections[0]), 0u);
  EXPECT_GT(frame->detections[0].points_C.size(), 1000u);
}

TEST(Expansion, HandlesAMillionPointsWithoutRecursion) {
  // A 1000 x 1000 wall 2 m away, all in the mask: 40 000 connected voxels at 2 cm.
  const OrganizedCloud cloud = makeCloud(1000, 1000, [](int, int) { return 2.0f; });
  const InstanceMask mask = makeMask(1000, 1000, [](int, int) { return true; });
  const Detection3D d = run("expansion", cloud, mask);
  EXPECT_EQ(d.points_C.size(), 1000000u);
  SegmenterOptions o;
  o.voxel_m = 0.04;  // keeps the KD-tree reference quick; its lattice still has 10 000 nodes
  const Detection3D r = run("expansion-reference", cloud, mask, o);
  EXPECT_FALSE(r.dropped());
  EXPECT_GT(r.points_C.size(), 700000u);  // the points its kr/2 balls found
}

TEST(Expansion, MatchesTheReferenceOnASyntheticFrame) {
  const sim::Scene scene = sim::demoScene();
  sim::RenderOptions render;
  render.intrinsics = PinholeIntrinsics{320, 240, 267.7, 269.6, 160.0, 123.8};
  const auto poses = sim::orbit(Eigen::Vector3d(0.0, 1.2, 0.3), 3.0, 1.3, -M_PI / 2, -M_PI / 2, 1);
  const sim::RenderedFrame f = sim::renderFrame(scene, poses[0], render, 3);
  auto cloud = makeOrganizedCloud(f.depth, &f.colour, render.intrinsics);
  ASSERT_TRUE(cloud.ok());
  InstanceMask mask{320, 240, sim::degradeMask(f.gt_ids, 320, 240, sim::MaskDegradation{}, 1), {}};
  for (const auto& o : scene.objects) mask.instances.push_back({o.id, o.class_name, 0.9f});
  SegmenterOptions o;
  o.expansion.seed = ExpansionOptions::Seed::kCentrePixel;
  o.expansion.lattice = ExpansionOptions::Lattice::kPaper;
  auto fast = createSegmenter("expansion", o);
  auto ref = createSegmenter("expansion-reference", o);
  ASSERT_TRUE(fast.ok() && ref.ok());
  auto a = segmentFrame(**fast, *cloud, mask, ClassRegistry{});
  auto b = segmentFrame(**ref, *cloud, mask, ClassRegistry{});
  ASSERT_TRUE(a.ok() && b.ok());
  // Detections give the reference's voxels, except where the reference's visited test (is the
  // lattice point's octree cell taken?) stops a branch early: on depths quantized to 0.2 mm,
  // two lattice points can round into one octree cell. `expansion` marks visits by lattice
  // index and so grows a little further there.
  int compared = 0, same = 0;
  double iou_sum = 0.0;
  for (std::size_t k = 0; k < a->detections.size(); ++k) {
    const Detection3D& da = a->detections[k];
    const Detection3D& db = b->detections[k];
    EXPECT_EQ(da.dropped(), db.dropped()) << da.instance.class_name;
    if (db.dropped()) continue;
    const std::set<VoxelKey> va(da.voxels.begin(), da.voxels.end());
    const std::set<VoxelKey> vb(db.voxels.begin(), db.voxels.end());
    std::size_t inter = 0;
    for (const auto& v : va) inter += vb.count(v);
    const double iou =
        static_cast<double>(inter) / static_cast<double>(va.size() + vb.size() - inter);
    iou_sum += iou;
    same += iou >= 0.98 ? 1 : 0;
    ++compared;
  }
  ASSERT_GE(compared, 5);
  EXPECT_GE(same * 10, compared * 8);
  EXPECT_GE(iou_sum / compared, 0.98);
}

TEST(Expansion, FindsTheSameObjectWhenItsPointsSpanTooLargeABoxForAGrid) {
  // The detection's voxels are indexed on a grid over their own box; points 150 m behind the
  // object make that box too large (about 360 x 360 x 3 000 cells), and a hash table takes over.
  // The object, its points and its voxels, in their order, must be what the grid gives without
  // the far points.
  const auto cloudWith = [](float far_m) {
    return makeCloud(120, 100, [far_m](int u, int v) {
      return (u >= 40 && u < 80 && v >= 30 && v < 70) ? 1.5f : far_m;
    });
  };
  const InstanceMask mask =
      makeMask(120, 100, [](int u, int v) { return u >= 30 && u < 90 && v >= 20 && v < 80; });
  const Detection3D hashed = run("expansion", cloudWith(150.0f), mask);
  const Detection3D grid = run("expansion", cloudWith(kNan), mask);
  ASSERT_FALSE(grid.dropped());
  EXPECT_EQ(grid.points_C.size(), 40u * 40u);
  EXPECT_EQ(hashed.pixels, grid.pixels);
  EXPECT_EQ(hashed.voxels, grid.voxels);
  EXPECT_EQ(countFar(hashed, 2.0f), 0u);
}
