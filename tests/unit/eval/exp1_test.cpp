#include "semmap/eval/exp1.h"

#include <filesystem>

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include "test_util.h"

#include "semmap/sim/scene.h"

using namespace semmap;

namespace {

// A small synthetic sequence with dilated, shifted masks, written once for all tests here.
const std::string& sequenceDir() {
  static const std::string dir = [] {
    const auto d = test::uniqueTempDir("semmap-exp1-test");
    std::filesystem::remove_all(d);
    sim::RenderOptions r;
    r.intrinsics = PinholeIntrinsics{320, 240, 267.7, 269.6, 160.0, 123.8};
    sim::MaskDegradation g;
    g.dilate_px = 3;
    g.shift_u_px = 2;
    const auto poses = sim::orbit(Eigen::Vector3d(0.0, 1.2, 0.3), 3.0, 1.3, -2.0, -1.2, 3);
    EXPECT_TRUE(sim::writeSequence(d.string(), sim::demoScene(), poses, r, g, 11).ok());
    return d.string();
  }();
  return dir;
}

}  // namespace

TEST(Exp1, ExpansionBeatsTheBaselinesOnDegradedMasks) {
  auto seq = dataset::openSequence(sequenceDir());
  ASSERT_TRUE(seq.ok()) << seq.error().message;
  eval::Exp1Options o;
  o.methods = {"direct", "erosion", "expansion"};
  auto r = eval::runExp1(*seq, o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->truth, "labels");
  EXPECT_EQ(r->frames_used, 3u);
  ASSERT_EQ(r->methods.size(), 3u);
  const auto& direct = r->methods[0];
  const auto& expansion = r->methods[2];
  EXPECT_DOUBLE_EQ(direct.recall, 1.0);
  EXPECT_GT(expansion.precision, direct.precision + 0.1);
  EXPECT_GT(expansion.recall, 0.95);
  ASSERT_TRUE(expansion.recall_gt.has_value());
  EXPECT_GT(*expansion.recall_gt, 0.9);
  EXPECT_EQ(expansion.frames.size(), 3u);
  EXPECT_LE(expansion.ms_min, expansion.ms_mean);
  EXPECT_LE(expansion.ms_mean, expansion.ms_max);
}

TEST(Exp1, JsonHasTheDocumentedShape) {
  auto seq = dataset::openSequence(sequenceDir());
  ASSERT_TRUE(seq.ok());
  eval::Exp1Options o;
  o.methods = {"expansion"};
  o.max_frames = 1;
  auto r = eval::runExp1(*seq, o);
  ASSERT_TRUE(r.ok());
  const auto j = nlohmann::json::parse(eval::toJson(*r, true));
  ASSERT_TRUE(j["methods"].contains("expansion"));
  EXPECT_FALSE(j["methods"].contains("direct"));  // run for the recall reference, not reported
  for (const char* key : {"precision", "recall", "voxels", "ms_mean"}) {
    EXPECT_TRUE(j["methods"]["expansion"][key].is_number()) << key;
  }
  EXPECT_EQ(j["methods"]["expansion"]["frames"].size(), 1u);
  EXPECT_NE(eval::toTable(*r).find("| expansion |"), std::string::npos);
}

TEST(Exp1, RejectsUnknownMethodsAndSequencesWithoutTruth) {
  auto seq = dataset::openSequence(sequenceDir());
  ASSERT_TRUE(seq.ok());
  eval::Exp1Options o;
  o.methods = {"magic"};
  EXPECT_FALSE(eval::runExp1(*seq, o).ok());
  dataset::Sequence bare = *seq;
  bare.gt_boxes.clear();
  for (auto& f : bare.frames) f.gt_ids_path.clear();
  EXPECT_FALSE(eval::runExp1(bare, eval::Exp1Options{}).ok());
}
