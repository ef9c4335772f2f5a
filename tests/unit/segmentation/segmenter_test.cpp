#include "semmap/segmentation/segmenter.h"

#include <cmath>
#include <limits>
#include <set>
#include <sstream>

#include <gtest/gtest.h>

#include "test_util.h"

using namespace semmap;
using test::makeCloud;
using test::makeMask;

namespace {

constexpr float kNan = std::numeric_limits<float>::quiet_NaN();

// A 1.5 m box face in pixels [40, 80) x [30, 70) in front of a wall at 3 m; the mask bleeds
// 3 px over the face's border onto the wall, as a segmenter's mask does.
struct BoxOnWall {
  OrganizedCloud cloud = makeCloud(120, 100, [](int u, int v) {
    return (u >= 40 && u < 80 && v >= 30 && v < 70) ? 1.5f : 3.0f;
  });
  InstanceMask mask =
      makeMask(120, 100, [](int u, int v) { return u >= 37 && u < 83 && v >= 27 && v < 73; });
};

std::unique_ptr<Segmenter> make(const std::string& name, SegmenterOptions o = {}) {
  auto s = createSegmenter(name, o);
  EXPECT_TRUE(s.ok()) << (s.ok() ? "" : s.error().message);
  return s.ok() ? std::move(*s) : nullptr;
}

Detection3D segmentOne(const Segmenter& s, const OrganizedCloud& cloud, const InstanceMask& mask) {
  auto frame = segmentFrame(s, cloud, mask, ClassRegistry{});
  EXPECT_TRUE(frame.ok());
  EXPECT_EQ(frame->detections.size(), 1u);
  return frame->detections.at(0);
}

std::size_t countFar(const Detection3D& d, float z_m) {
  std::size_t n = 0;
  for (const auto& p : d.points_C) n += p.z() > z_m ? 1 : 0;
  return n;
}

}  // namespace

TEST(CreateSegmenter, KnowsEveryNameAndRejectsOthers) {
  for (const char* name : kSegmenterNames) {
    auto s = createSegmenter(name, {});
    ASSERT_TRUE(s.ok()) << name;
    EXPECT_EQ((*s)->name(), name);
  }
  auto bad = createSegmenter("watershed", {});
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(bad.error().message.find("expansion"), std::string::npos);  // lists the known names
}

TEST(CreateSegmenter, ValidatesOptions) {
  auto expect_bad = [](SegmenterOptions o, const char* field) {
    auto s = createSegmenter("expansion", o);
    ASSERT_FALSE(s.ok()) << field;
    EXPECT_NE(s.error().message.find(field), std::string::npos) << s.error().message;
  };
  SegmenterOptions o;
  o.voxel_m = 0.0;
  expect_bad(o, "voxel_m");
  o = {};
  o.voxel_m = std::nan("");
  expect_bad(o, "voxel_m");
  o = {};
  o.erosion.kernel_px = 4;
  expect_bad(o, "kernel_px");
  o = {};
  o.expansion.min_points_per_voxel = 0;
  expect_bad(o, "min_points_per_voxel");
  o = {};
  o.support_plane.mode = SupportPlaneOptions::Mode::kGiven;
  o.support_plane.plane_C.normal = Eigen::Vector3d(0, 0, 2);
  expect_bad(o, "plane_C");
  o = {};
  o.support_plane.mode = SupportPlaneOptions::Mode::kRansac;
  o.support_plane.max_tilt_deg = 0;
  expect_bad(o, "max_tilt_deg");
}

TEST(SegmentFrame, RejectsAMaskOfAnotherSize) {
  BoxOnWall s;
  const InstanceMask small = makeMask(60, 50, [](int, int) { return true; });
  auto r = segmentFrame(*make("direct"), s.cloud, small, ClassRegistry{});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
}

TEST(Direct, KeepsEveryMaskPixelWithDepthIncludingTheBorderOutliers) {
  BoxOnWall s;
  const Detection3D d = segmentOne(*make("direct"), s.cloud, s.mask);
  EXPECT_EQ(d.points_C.size(), 46u * 46u);
  EXPECT_EQ(countFar(d, 2.0f), 46u * 46u - 40u * 40u);  // the wall points behind the border
  EXPECT_EQ(d.colour, ClassRegistry{}.colourOf("box"));
  EXPECT_FALSE(d.dropped());
}

TEST(Erosion, ErodesTheMaskBeforeMapping) {
  BoxOnWall s;
  SegmenterOptions o;
  o.erosion.kernel_px = 7;  // removes 3 px on each side
  const Detection3D d = segmentOne(*make("erosion", o), s.cloud, s.mask);
  EXPECT_EQ(d.points_C.size(), 40u * 40u);
  EXPECT_EQ(countFar(d, 2.0f), 0u);
}

TEST(ExpansionReference, DropsTheBorderOutliersBehindTheObject) {
  BoxOnWall s;
  const Detection3D d = segmentOne(*make("expansion-reference"), s.cloud, s.mask);
  EXPECT_EQ(countFar(d, 2.0f), 0u);
  // Kept are the points its kr/2 balls found: on this face about three quarters of them.
  EXPECT_GT(d.points_C.size(), 40u * 40u * 3 / 4);
  EXPECT_FALSE(d.voxels.empty());
}

TEST(ExpansionReference, DropsTheDetectionWhenTheCentrePixelHasNoDepth) {
  BoxOnWall s;
  s.cloud.points_C[static_cast<std::size_t>(49) * 120 + 59].setConstant(kNan);  // the box centre
  const Detection3D d = segmentOne(*make("expansion-reference"), s.cloud, s.mask);
  EXPECT_TRUE(d.dropped());
  EXPECT_TRUE(d.points_C.empty());
}

TEST(Detection3D, BoxCentroidAndVoxelsDescribeTheKeptPoints) {
  BoxOnWall s;
  const Detection3D d = segmentOne(*make("expansion"), s.cloud, s.mask);
  ASSERT_FALSE(d.points_C.empty());
  EXPECT_NEAR(d.centroid_C.z(), 1.5f, 1e-4f);
  EXPECT_NEAR(d.box_C.min.z(), 1.5f, 1e-4f);
  EXPECT_NEAR(d.box_C.max.z(), 1.5f, 1e-4f);
  EXPECT_NEAR(d.centroid_C.x(), 0.0f, 0.01f);
  std::set<VoxelKey> from_points;
  for (const auto& p : d.points_C) from_points.insert(voxelKeyOf(p, 0.02f));
  EXPECT_EQ(std::set<VoxelKey>(d.voxels.begin(), d.voxels.end()), from_points);
  EXPECT_TRUE(std::is_sorted(d.voxels.begin(), d.voxels.end()));
  EXPECT_EQ(d.pixels.size(), d.points_C.size());
}

TEST(Detection3D, VoxelsMatchThePointsOnACellBorder) {
  // 16-bit depth 4000 at 5000 per metre is 0.79999995 m, on the border of cells 39 and 40.
  const float z = 4000.0f / 5000.0f;
  const OrganizedCloud cloud = makeCloud(60, 50, [z](int, int) { return z; });
  const InstanceMask mask =
      makeMask(60, 50, [](int u, int v) { return u > 5 && u < 55 && v > 5 && v < 45; });
  for (const char* method : {"direct", "expansion"}) {
    const Detection3D d = segmentOne(*make(method), cloud, mask);
    std::set<VoxelKey> from_points;
    for (const auto& p : d.points_C) from_points.insert(voxelKeyOf(p, 0.02f));
    EXPECT_EQ(std::set<VoxelKey>(d.voxels.begin(), d.voxels.end()), from_points) << method;
    EXPECT_EQ(d.points_C.size(), 49u * 39u) << method;
  }
}

TEST(SegmentFrame, RejectsInstanceIdsOutOfRange) {
  BoxOnWall s;
  s.mask.instances[0].id = 70000;
  EXPECT_FALSE(segmentFrame(*make("direct"), s.cloud, s.mask, ClassRegistry{}).ok());
}
