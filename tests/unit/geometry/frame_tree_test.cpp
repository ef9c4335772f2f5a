#include "semmap/geometry/frame_tree.h"

#include <cmath>
#include <cstddef>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include <gtest/gtest.h>

#include "unit/geometry/geometry_test_util.h"

using namespace semmap;

namespace {

Eigen::Isometry3d pose(double x, double y, double z, double angle, const Eigen::Vector3d& axis) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(x, y, z);
  return T;
}

using test::contains;
using test::expectNear;

/// map -> odom -> base_footprint -> base_link -> camera_optical_frame, plus base_link -> laser.
struct Robot {
  Eigen::Isometry3d map_odom = pose(2.0, -1.0, 0.0, 0.3, Eigen::Vector3d::UnitZ());
  Eigen::Isometry3d odom_base = pose(4.0, 3.0, 0.0, -1.1, Eigen::Vector3d::UnitZ());
  Eigen::Isometry3d base_link = pose(0.0, 0.0, 0.1, 0.0, Eigen::Vector3d::UnitZ());
  Eigen::Isometry3d link_camera = pose(0.2, 0.05, 1.2, 2.0, Eigen::Vector3d(1, -1, 0.5));
  Eigen::Isometry3d link_laser = pose(0.3, 0.0, 0.25, 0.1, Eigen::Vector3d::UnitZ());
  FrameTree tree;

  Robot() {
    EXPECT_TRUE(tree.setDynamic("map", "odom", map_odom).ok());
    EXPECT_TRUE(tree.setDynamic("odom", "base_footprint", odom_base).ok());
    EXPECT_TRUE(tree.setStatic("base_footprint", "base_link", base_link).ok());
    EXPECT_TRUE(tree.setStatic("base_link", "camera_optical_frame", link_camera).ok());
    EXPECT_TRUE(tree.setStatic("base_link", "laser", link_laser).ok());
  }
};

}  // namespace

TEST(FrameNames, ValidatesNamesAndDistinctness) {
  EXPECT_TRUE(validate(FrameNames{}).ok());
  FrameNames names;
  names.sensor = "base_link";
  const Status same = validate(names);
  ASSERT_FALSE(same.ok());
  EXPECT_EQ(same.error().code, ErrorCode::kInvalidArgument);
  EXPECT_TRUE(contains(same.error().message, "'base_link'")) << same.error().message;
  names = FrameNames{};
  names.odom = "/odom";
  const Status bad = validate(names);
  ASSERT_FALSE(bad.ok());
  EXPECT_TRUE(contains(bad.error().message, "odom frame name '/odom' is not valid"))
      << bad.error().message;
}

TEST(FrameNames, ValidFrameName) {
  EXPECT_TRUE(validFrameName("map"));
  EXPECT_TRUE(validFrameName("robot_1/base_link"));
  EXPECT_TRUE(validFrameName("cam.rgb-optical_2"));
  EXPECT_TRUE(validFrameName(std::string(128, 'a')));
  EXPECT_FALSE(validFrameName(std::string(129, 'a')));
  EXPECT_FALSE(validFrameName(""));
  EXPECT_FALSE(validFrameName("/map"));
  EXPECT_FALSE(validFrameName("map/"));
  EXPECT_FALSE(validFrameName("/"));
  EXPECT_FALSE(validFrameName("base link"));
  EXPECT_FALSE(validFrameName("map\n"));
  EXPECT_FALSE(validFrameName("caf\xc3\xa9"));
  EXPECT_FALSE(validFrameName(std::string_view("a\0b", 3)));
}

TEST(ValidateRigid, AcceptsRotationsAndRejectsEverythingElse) {
  EXPECT_TRUE(validateRigid(Eigen::Isometry3d::Identity()).ok());
  EXPECT_TRUE(validateRigid(pose(1, 2, 3, 2.5, Eigen::Vector3d(1, 2, 3))).ok());
  // Rounding far below the tolerance is fine.
  Eigen::Isometry3d rounded = pose(0, 0, 0, 0.4, Eigen::Vector3d::UnitX());
  rounded.matrix()(0, 0) += 1e-9;
  EXPECT_TRUE(validateRigid(rounded).ok());

  const auto message = [](const Eigen::Isometry3d& T) {
    const Status s = validateRigid(T);
    EXPECT_FALSE(s.ok());
    if (s.ok()) return std::string();
    EXPECT_EQ(s.error().code, ErrorCode::kInvalidArgument);
    return s.error().message;
  };
  Eigen::Isometry3d scaled = Eigen::Isometry3d::Identity();
  scaled.linear() *= 1.01;
  EXPECT_TRUE(contains(message(scaled), "orthonormal"));
  Eigen::Isometry3d sheared = Eigen::Isometry3d::Identity();
  sheared.linear()(0, 1) = 0.2;
  EXPECT_TRUE(contains(message(sheared), "orthonormal"));
  Eigen::Isometry3d mirrored = Eigen::Isometry3d::Identity();
  mirrored.linear()(2, 2) = -1.0;
  EXPECT_TRUE(contains(message(mirrored), "determinant"));
  Eigen::Isometry3d nan = Eigen::Isometry3d::Identity();
  nan.translation().y() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(contains(message(nan), "NaN"));
  Eigen::Isometry3d inf = Eigen::Isometry3d::Identity();
  inf.linear()(1, 1) = std::numeric_limits<double>::infinity();
  EXPECT_TRUE(contains(message(inf), "infinite"));
  Eigen::Isometry3d projective = Eigen::Isometry3d::Identity();
  projective.matrix()(3, 0) = 0.5;
  EXPECT_TRUE(contains(message(projective), "last row"));
  // A looser tolerance accepts the slightly scaled rotation.
  EXPECT_TRUE(validateRigid(scaled, 0.05).ok());
}

TEST(FrameTree, LookupAlongAFiveFrameChainIsTheProduct) {
  Robot r;
  const Eigen::Isometry3d expected = r.map_odom * r.odom_base * r.base_link * r.link_camera;
  const auto T_map_camera = r.tree.lookup("map", "camera_optical_frame");
  ASSERT_TRUE(T_map_camera.ok()) << T_map_camera.error().message;
  expectNear(*T_map_camera, expected);
  // A point 1 m in front of the camera, by hand through every frame.
  const Eigen::Vector3d p_camera(0.1, -0.2, 1.0);
  const Eigen::Vector3d p_map =
      r.map_odom * (r.odom_base * (r.base_link * (r.link_camera * p_camera)));
  EXPECT_LE((*T_map_camera * p_camera - p_map).norm(), 1e-12);

  const auto T_odom_link = r.tree.lookup("odom", "base_link");
  ASSERT_TRUE(T_odom_link.ok());
  expectNear(*T_odom_link, r.odom_base * r.base_link);
}

TEST(FrameTree, LookupInTheInverseDirection) {
  Robot r;
  const auto T_camera_map = r.tree.lookup("camera_optical_frame", "map");
  ASSERT_TRUE(T_camera_map.ok());
  expectNear(*T_camera_map, (r.map_odom * r.odom_base * r.base_link * r.link_camera).inverse());
  const auto T_map_camera = r.tree.lookup("map", "camera_optical_frame");
  ASSERT_TRUE(T_map_camera.ok());
  expectNear(*T_camera_map * *T_map_camera, Eigen::Isometry3d::Identity());
}

TEST(FrameTree, LookupBetweenSiblingsGoesThroughTheirParent) {
  Robot r;
  const auto T_laser_camera = r.tree.lookup("laser", "camera_optical_frame");
  ASSERT_TRUE(T_laser_camera.ok());
  expectNear(*T_laser_camera, r.link_laser.inverse() * r.link_camera);
  // The common ancestor need not be the parent of both: laser -> base_link -> base_footprint.
  ASSERT_TRUE(
      r.tree.setStatic("base_footprint", "bumper", pose(0.4, 0, 0.05, 0, Eigen::Vector3d::UnitZ()))
          .ok());
  const auto T_bumper_laser = r.tree.lookup("bumper", "laser");
  ASSERT_TRUE(T_bumper_laser.ok());
  expectNear(*T_bumper_laser, pose(0.4, 0, 0.05, 0, Eigen::Vector3d::UnitZ()).inverse() *
                                  r.base_link * r.link_laser);
}

TEST(FrameTree, LookupOfAFrameInItselfIsTheIdentity) {
  Robot r;
  for (const char* frame : {"map", "base_link", "camera_optical_frame"}) {
    const auto T = r.tree.lookup(frame, frame);
    ASSERT_TRUE(T.ok()) << frame;
    expectNear(*T, Eigen::Isometry3d::Identity(), 0.0);
  }
}

TEST(FrameTree, UnknownAndDisconnectedFramesAreNotFound) {
  Robot r;
  const auto unknown = r.tree.lookup("map", "gripper");
  ASSERT_FALSE(unknown.ok());
  EXPECT_EQ(unknown.error().code, ErrorCode::kNotFound);
  EXPECT_TRUE(contains(unknown.error().message, "'gripper'")) << unknown.error().message;
  const auto unknown_self = r.tree.lookup("gripper", "gripper");
  ASSERT_FALSE(unknown_self.ok());
  EXPECT_EQ(unknown_self.error().code, ErrorCode::kNotFound);

  ASSERT_TRUE(r.tree.setStatic("world", "tag", Eigen::Isometry3d::Identity()).ok());
  const auto apart = r.tree.lookup("tag", "camera_optical_frame");
  ASSERT_FALSE(apart.ok());
  EXPECT_EQ(apart.error().code, ErrorCode::kNotFound);
  EXPECT_TRUE(contains(apart.error().message, "not connected")) << apart.error().message;
  EXPECT_TRUE(contains(apart.error().message, "'world'")) << apart.error().message;
  EXPECT_TRUE(contains(apart.error().message, "'map'")) << apart.error().message;

  FrameTree empty;
  EXPECT_FALSE(empty.hasFrame("map"));
  EXPECT_EQ(empty.lookup("map", "map").error().code, ErrorCode::kNotFound);
}

TEST(FrameTree, RejectsASecondParent) {
  Robot r;
  const Status s = r.tree.setStatic("odom", "base_link", Eigen::Isometry3d::Identity());
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(s.error().message, "frame 'base_link' already has parent 'base_footprint'");
  // The tree is unchanged.
  const auto T = r.tree.lookup("base_footprint", "base_link");
  ASSERT_TRUE(T.ok());
  expectNear(*T, r.base_link);
}

TEST(FrameTree, RejectsLoops) {
  Robot r;
  const Status self = r.tree.setStatic("laser", "laser", Eigen::Isometry3d::Identity());
  ASSERT_FALSE(self.ok());
  EXPECT_EQ(self.error().code, ErrorCode::kInvalidArgument);
  EXPECT_TRUE(contains(self.error().message, "'laser' cannot be its own parent"));

  // map has no parent yet, but camera_optical_frame is below it.
  const Status loop =
      r.tree.setStatic("camera_optical_frame", "map", Eigen::Isometry3d::Identity());
  ASSERT_FALSE(loop.ok());
  EXPECT_EQ(loop.error().code, ErrorCode::kInvalidArgument);
  EXPECT_TRUE(contains(loop.error().message, "loop")) << loop.error().message;
  const Status direct = r.tree.setDynamic("odom", "map", Eigen::Isometry3d::Identity());
  ASSERT_FALSE(direct.ok());
  EXPECT_TRUE(contains(direct.error().message, "loop")) << direct.error().message;
  EXPECT_FALSE(r.tree.hasFrame("nothing"));
  EXPECT_EQ(r.tree.edges().size(), 5u);
  // A new root above map is no loop.
  EXPECT_TRUE(r.tree.setStatic("earth", "map", Eigen::Isometry3d::Identity()).ok());
}

TEST(FrameTree, RejectsNonRigidAndNonFiniteTransforms) {
  FrameTree tree;
  Eigen::Isometry3d scaled = Eigen::Isometry3d::Identity();
  scaled.linear() *= 2.0;
  const Status s = tree.setDynamic("odom", "base_footprint", scaled);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, ErrorCode::kInvalidArgument);
  EXPECT_TRUE(
      contains(s.error().message,
               "transform odom -> base_footprint is not rigid: rotation is not orthonormal"))
      << s.error().message;

  Eigen::Isometry3d sheared = Eigen::Isometry3d::Identity();
  sheared.linear()(0, 2) = 0.1;
  EXPECT_FALSE(tree.setStatic("base_link", "camera", sheared).ok());
  Eigen::Isometry3d nan = Eigen::Isometry3d::Identity();
  nan.translation().x() = std::nan("");
  const Status n = tree.setStatic("base_link", "camera", nan);
  ASSERT_FALSE(n.ok());
  EXPECT_TRUE(contains(n.error().message, "base_link -> camera")) << n.error().message;
  EXPECT_TRUE(contains(n.error().message, "NaN")) << n.error().message;
  EXPECT_TRUE(tree.edges().empty());
  EXPECT_FALSE(tree.hasFrame("camera"));
}

TEST(FrameTree, RejectsInvalidNames) {
  FrameTree tree;
  const Status s = tree.setStatic("base_link", "/camera", Eigen::Isometry3d::Identity());
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, ErrorCode::kInvalidArgument);
  EXPECT_TRUE(contains(s.error().message, "'/camera' is not valid")) << s.error().message;
  EXPECT_FALSE(tree.setStatic("", "camera", Eigen::Isometry3d::Identity()).ok());
  // An absurd name is cut short in the message.
  const Status long_name =
      tree.setStatic(std::string(5000, 'x') + " ", "camera", Eigen::Isometry3d::Identity());
  ASSERT_FALSE(long_name.ok());
  EXPECT_LT(long_name.error().message.size(), 300u);
  EXPECT_TRUE(tree.edges().empty());
}

TEST(FrameTree, StaticAndDynamicEdgesDoNotMix) {
  Robot r;
  const Status to_static =
      r.tree.setStatic("odom", "base_footprint", Eigen::Isometry3d::Identity());
  ASSERT_FALSE(to_static.ok());
  EXPECT_EQ(to_static.error().code, ErrorCode::kInvalidArgument);
  EXPECT_TRUE(contains(to_static.error().message, "odom -> base_footprint"));
  EXPECT_TRUE(contains(to_static.error().message, "dynamic")) << to_static.error().message;
  const Status to_dynamic = r.tree.setDynamic("base_link", "laser", Eigen::Isometry3d::Identity());
  ASSERT_FALSE(to_dynamic.ok());
  EXPECT_TRUE(contains(to_dynamic.error().message, "static")) << to_dynamic.error().message;
  // Neither edge changed.
  expectNear(*r.tree.lookup("odom", "base_footprint"), r.odom_base);
  expectNear(*r.tree.lookup("base_link", "laser"), r.link_laser);
}

TEST(FrameTree, SettingAnEdgeAgainReplacesIt) {
  Robot r;
  const Eigen::Isometry3d moved = pose(5.0, 3.5, 0.0, -1.0, Eigen::Vector3d::UnitZ());
  ASSERT_TRUE(r.tree.setDynamic("odom", "base_footprint", moved).ok());
  const Eigen::Isometry3d link_camera = pose(0.2, 0.0, 1.0, 0.5, Eigen::Vector3d::UnitY());
  ASSERT_TRUE(r.tree.setStatic("base_link", "camera_optical_frame", link_camera).ok());
  EXPECT_EQ(r.tree.edges().size(), 5u);
  const auto T = r.tree.lookup("map", "camera_optical_frame");
  ASSERT_TRUE(T.ok());
  expectNear(*T, r.map_odom * moved * r.base_link * link_camera);
}

TEST(FrameTree, ClearDynamicKeepsOnlyTheStaticEdges) {
  Robot r;
  r.tree.clearDynamic();
  EXPECT_FALSE(r.tree.hasFrame("map"));
  EXPECT_FALSE(r.tree.hasFrame("odom"));
  EXPECT_TRUE(r.tree.hasFrame("base_footprint"));
  EXPECT_EQ(r.tree.lookup("map", "camera_optical_frame").error().code, ErrorCode::kNotFound);
  const auto T = r.tree.lookup("base_footprint", "camera_optical_frame");
  ASSERT_TRUE(T.ok());
  expectNear(*T, r.base_link * r.link_camera);
  ASSERT_EQ(r.tree.edges().size(), 3u);
  for (const FrameEdge& e : r.tree.edges()) EXPECT_TRUE(e.is_static);

  // The next frame's transforms; base_footprint may now hang from another parent.
  const Eigen::Isometry3d map_base = pose(1.0, 2.0, 0.0, 0.7, Eigen::Vector3d::UnitZ());
  ASSERT_TRUE(r.tree.setDynamic("map", "base_footprint", map_base).ok());
  const auto T2 = r.tree.lookup("map", "laser");
  ASSERT_TRUE(T2.ok());
  expectNear(*T2, map_base * r.base_link * r.link_laser);
}

TEST(FrameTree, EdgesListStaticOnesFirstInInsertionOrder) {
  Robot r;
  const std::vector<FrameEdge> edges = r.tree.edges();
  ASSERT_EQ(edges.size(), 5u);
  const char* children[] = {"base_link", "camera_optical_frame", "laser", "odom", "base_footprint"};
  for (std::size_t i = 0; i < edges.size(); ++i) {
    EXPECT_EQ(edges[i].child, children[i]) << i;
    EXPECT_EQ(edges[i].is_static, i < 3) << i;
  }
  EXPECT_EQ(edges[3].parent, "map");
  expectNear(edges[3].T_parent_child, r.map_odom, 0.0);
}
