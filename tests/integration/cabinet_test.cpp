// Experiment 4.1 on the recorded TUM fr3/cabinet keyframes: the accuracy the issue asks for, on
// the shipped masks and on masks degraded further. Skips when the recorded data is absent.
#include <cstdlib>
#include <filesystem>
#include <iostream>

#include <gtest/gtest.h>

#include "test_util.h"

#include "semmap/eval/exp1.h"
#include "semmap/eval/map_eval.h"
#include "semmap/sim/scene.h"

using namespace semmap;
using semmap::test::cabinetDir;

namespace {

const eval::MethodScore& method(const eval::Exp1Report& r, const std::string& name) {
  for (const auto& m : r.methods) {
    if (m.method == name) return m;
  }
  throw std::runtime_error("no method " + name);
}

}  // namespace

TEST(Cabinet, ExpansionReachesTheNoiseFloorWithFullRecall) {
  SKIP_WITHOUT_CABINET();
  auto seq = dataset::openSequence(cabinetDir());
  ASSERT_TRUE(seq.ok()) << seq.error().message;
  eval::Exp1Options o;
  o.methods = {"direct", "erosion", "expansion"};
  auto r = eval::runExp1(*seq, o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->frames_used, 56u);  // frames 0 and 18 have gt_pose_agreement < 0.9
  const auto& direct = method(*r, "direct");
  const auto& expansion = method(*r, "expansion");
  EXPECT_GT(direct.precision, 0.7);
  EXPECT_LT(direct.precision, 0.85);
  EXPECT_GE(expansion.precision, 0.84);
  EXPECT_GT(expansion.precision, method(*r, "erosion").precision);
  EXPECT_GE(expansion.recall, 0.99);
}

TEST(Cabinet, TheReferenceImprovesOnDirect) {
  SKIP_WITHOUT_CABINET();
  auto seq = dataset::openSequence(cabinetDir());
  ASSERT_TRUE(seq.ok());
  eval::Exp1Options o;
  o.methods = {"direct", "expansion-reference"};
  o.max_frames = 12;  // the KD-tree reference is slow under the sanitizers
  auto r = eval::runExp1(*seq, o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_GT(method(*r, "expansion-reference").precision, method(*r, "direct").precision + 0.05);
}

TEST(Cabinet, ExpansionHoldsOnMoreDegradedMasks) {
  SKIP_WITHOUT_CABINET();
  const auto masks = test::uniqueTempDir("semmap-cabinet-degraded");
  std::filesystem::remove_all(masks);
  sim::MaskDegradation g;
  g.dilate_px = 8;  // 12 px over the border in all
  g.shift_u_px = 4;
  g.shift_v_px = 3;
  g.holes = 3;
  ASSERT_TRUE(sim::degradeMaskFolder(cabinetDir() + "/masks", masks.string(), g, 1).ok());
  auto seq = dataset::openSequence(cabinetDir(), masks.string());
  ASSERT_TRUE(seq.ok()) << seq.error().message;
  eval::Exp1Options o;
  o.methods = {"direct", "expansion"};
  auto r = eval::runExp1(*seq, o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  const auto& direct = method(*r, "direct");
  const auto& expansion = method(*r, "expansion");
  EXPECT_LT(direct.precision, 0.7);
  EXPECT_GE(expansion.precision, 0.84);
  EXPECT_GE(expansion.recall, 0.985);
  std::filesystem::remove_all(masks);
}

namespace {

// The cabinet's true box (nearly axis-aligned: yaw 3.10 rad) against the map's one object.
void expectOneCabinet(const eval::MapEvalReport& r, double max_centre_m, double max_side_m) {
  ASSERT_EQ(r.objects.size(), 1u) << eval::toTable(r);
  EXPECT_EQ(r.objects[0].class_name, "cabinet");
  ASSERT_EQ(r.truth.size(), 1u);
  ASSERT_TRUE(r.truth[0].object.has_value());
  EXPECT_LT(r.truth[0].centre_error_m, max_centre_m) << eval::toTable(r);
  EXPECT_LT(r.truth[0].max_side_error_m, max_side_m) << eval::toTable(r);
}

}  // namespace

TEST(CabinetMap, AllFramesWithTruePosesGiveOneCabinetAtItsBox) {
  SKIP_WITHOUT_CABINET();
  auto seq = dataset::openSequence(cabinetDir());
  ASSERT_TRUE(seq.ok()) << seq.error().message;
  eval::MapEvalOptions o;  // 5 cm voxels, N = 10, every frame (the two with poor poses too)
  auto r = eval::runMapEval(*seq, o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->frames, 58u);
  expectOneCabinet(*r, 0.05, 0.10);
  EXPECT_EQ(r->objects[0].observations, 58u);
}

TEST(CabinetMap, PerturbedPosesWithTheirCovarianceDeclaredStillGiveOneCabinet) {
  SKIP_WITHOUT_CABINET();
  auto seq = dataset::openSequence(cabinetDir());
  ASSERT_TRUE(seq.ok()) << seq.error().message;
  eval::MapEvalOptions o;
  o.pose_noise_m = 0.05;                // on x and y
  o.pose_noise_rad = 2.0 * M_PI / 180;  // on yaw
  for (std::uint64_t seed : {7u, 8u, 9u}) {
    o.noise_seed = seed;
    auto r = eval::runMapEval(*seq, o);
    ASSERT_TRUE(r.ok()) << r.error().message;
    expectOneCabinet(*r, 0.10, 0.20);
  }
}

// A box detector's output: the recorded YOLO boxes of bbox_2d_yolov2/, posted as box-only
// instances, beside the shipped masks on the same frames. The box holds the floor and the wall
// around the cabinet; `expansion` grows from the box's centre and leaves them out.
TEST(Cabinet, BoxOnlyYoloDetectionsGiveTheCabinetWithAPrecisionNextToTheMasks) {
  SKIP_WITHOUT_CABINET();
  auto seq = dataset::openSequence(cabinetDir());
  ASSERT_TRUE(seq.ok()) << seq.error().message;
  eval::Exp1Options o;
  o.methods = {"direct", "expansion"};
  auto masks = eval::runExp1(*seq, o);
  ASSERT_TRUE(masks.ok()) << masks.error().message;
  o.boxes_dir = cabinetDir() + "/bbox_2d_yolov2";
  auto boxes = eval::runExp1(*seq, o);
  ASSERT_TRUE(boxes.ok()) << boxes.error().message;
  ASSERT_EQ(boxes->frames_used, masks->frames_used);
  std::cout << "masks (" << masks->frames_used << " frames):\n"
            << eval::toTable(*masks) << "YOLO boxes, box-only:\n"
            << eval::toTable(*boxes);
  const auto& box_direct = method(*boxes, "direct");
  const auto& box_expansion = method(*boxes, "expansion");
  // Every frame's box yields a cabinet detection.
  for (const eval::FrameScore& f : box_expansion.frames) {
    EXPECT_EQ(f.dropped, 0u) << "frame " << f.frame;
    EXPECT_GT(f.true_voxels, 0u) << "frame " << f.frame;
  }
  // Measured (README): boxes, direct 0.427 and expansion 0.832 with recall 0.990; masks,
  // direct 0.807 and expansion 0.974. The box alone keeps the background around the cabinet;
  // grown from the box's centre it is more precise than the mask taken as it is.
  EXPECT_LT(box_direct.precision, 0.5);
  EXPECT_GE(box_expansion.precision, 0.8);
  EXPECT_GE(box_expansion.recall, 0.98);
  EXPECT_GT(box_expansion.precision, method(*masks, "direct").precision);
  EXPECT_LT(box_expansion.precision, method(*masks, "expansion").precision);
}
