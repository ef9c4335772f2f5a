#include "semmap/dataset/tum_sequence.h"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "test_util.h"

using namespace semmap;
namespace fs = std::filesystem;

namespace {

fs::path freshDir(const char* name) {
  const fs::path d = test::uniqueTempDir(name);
  fs::remove_all(d);
  fs::create_directories(d / "masks");
  return d;
}

void write(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }

void writeMinimal(const fs::path& d) {
  write(d / "TUM3.yaml",
        "%YAML:1.0\nCamera.fx: 500\nCamera.fy: 500\nCamera.cx: 3.5\nCamera.cy: "
        "2.5\nDepthMapFactor: 1000\n");
  write(d / "rgb.txt", "# colour\n0 raw/0000.png\n1 raw/0001.png\n");
  write(d / "depth.txt", "# depth\n0 depth/0000.png\n1 depth/0001.png\n");
  write(d / "truth_cam_poses.txt", "1 0 0 1 0 0 0 1\n2 0.1 0 1 0 0 0 1\n");
  write(d / "truth_objects.txt", "1 2 0.5 0.3 0.4 0.2 0.5\n");
  write(
      d / "masks" / "masks.json",
      R"({"instances": [{"id": 255, "class": "cabinet"}], "frames": [{"frame": 1, "gt_pose_agreement": 0.5}]})");
}

}  // namespace

TEST(OpenSequence, ReadsIndexIntrinsicsPosesAndTruth) {
  const fs::path d = freshDir("semmap-seq-ok");
  writeMinimal(d);
  auto seq = dataset::openSequence(d.string());
  ASSERT_TRUE(seq.ok()) << seq.error().message;
  EXPECT_DOUBLE_EQ(seq->intrinsics.fx, 500.0);
  EXPECT_DOUBLE_EQ(seq->depth_scale, 1000.0);
  ASSERT_EQ(seq->frames.size(), 2u);
  EXPECT_NEAR(seq->frames[1].T_world_camera->translation().x(), 0.1, 1e-12);
  EXPECT_FALSE(seq->frames[0].gt_pose_agreement.has_value());
  EXPECT_DOUBLE_EQ(*seq->frames[1].gt_pose_agreement, 0.5);
  ASSERT_EQ(seq->instances.size(), 1u);
  EXPECT_EQ(seq->instances[0].class_name, "cabinet");
  ASSERT_EQ(seq->gt_boxes.size(), 1u);
  EXPECT_TRUE(seq->gt_boxes[0].contains(Eigen::Vector3d(1, 2, 0.5), 0.0));
  EXPECT_FALSE(seq->gt_boxes[0].contains(Eigen::Vector3d(1.5, 2, 0.5), 0.0));
}

TEST(GtBox, ContainsRespectsYawAndMargin) {
  dataset::GtBox b;
  b.centre_W = Eigen::Vector3d(0, 0, 0);
  b.yaw_rad = M_PI / 2;
  b.half_extents_m = Eigen::Vector3d(1.0, 0.1, 0.1);
  EXPECT_TRUE(b.contains(Eigen::Vector3d(0, 0.9, 0), 0.0));  // the long axis now lies along y
  EXPECT_FALSE(b.contains(Eigen::Vector3d(0.9, 0, 0), 0.0));
  EXPECT_TRUE(b.contains(Eigen::Vector3d(0.12, 0, 0), 0.03));
}

TEST(OpenSequence, ReportsWhatIsMissingOrMalformed) {
  EXPECT_EQ(dataset::openSequence("/nonexistent/semmap").error().code, ErrorCode::kNotFound);
  const fs::path d = freshDir("semmap-seq-bad");
  writeMinimal(d);
  fs::remove(d / "TUM3.yaml");
  EXPECT_FALSE(dataset::openSequence(d.string()).ok());
  writeMinimal(d);
  write(d / "TUM3.yaml", "Camera.fx: 500\n");
  EXPECT_NE(dataset::openSequence(d.string()).error().message.find("Camera.fy"), std::string::npos);
  writeMinimal(d);
  write(d / "truth_cam_poses.txt", "1 0 0 1 0 0 nan 1\n");
  EXPECT_FALSE(dataset::openSequence(d.string()).ok());
  writeMinimal(d);
  write(d / "masks" / "masks.json", "{not json");
  EXPECT_FALSE(dataset::openSequence(d.string()).ok());
  writeMinimal(d);
  write(d / "depth.txt", "0 depth/0000.png\n");
  EXPECT_FALSE(dataset::openSequence(d.string()).ok());
  writeMinimal(d);
  fs::remove(d / "masks" / "masks.json");
  EXPECT_EQ(dataset::openSequence(d.string()).error().code, ErrorCode::kNotFound);
}

TEST(LoadFrame, ReportsUnreadableImages) {
  const fs::path d = freshDir("semmap-seq-frames");
  writeMinimal(d);
  auto seq = dataset::openSequence(d.string());
  ASSERT_TRUE(seq.ok());
  EXPECT_FALSE(dataset::loadFrame(*seq, 0).ok());  // the images do not exist
  EXPECT_EQ(dataset::loadFrame(*seq, 5).error().code, ErrorCode::kOutOfRange);
  fs::create_directories(d / "raw");
  write(d / "raw" / "0000.png", "not a png");
  fs::create_directories(d / "depth");
  write(d / "depth" / "0000.png", "not a png");
  auto f = dataset::loadFrame(*seq, 0);
  ASSERT_FALSE(f.ok());
  EXPECT_NE(f.error().message.find("0000.png"), std::string::npos);
}
