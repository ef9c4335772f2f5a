#include "semmap/sim/scene.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>

#include "test_util.h"

#include "semmap/dataset/tum_sequence.h"

using namespace semmap;

namespace {

sim::Scene oneBox() {
  sim::Scene s;
  sim::SceneObject o;
  o.id = 7;
  o.class_name = "box";
  o.parts.push_back(
      {sim::Part::Shape::kBox, Eigen::Vector3d::Zero(), Eigen::Vector3d(0.2, 0.2, 0.2)});
  o.centre_W = Eigen::Vector3d(0, 0, 0.2);
  sim::updateBounds(o);
  s.objects.push_back(o);
  return s;
}

sim::RenderOptions exact() {
  sim::RenderOptions r;
  r.intrinsics = PinholeIntrinsics{160, 120, 150, 150, 79.5, 59.5};
  r.depth_noise = false;
  r.flying_pixel_share = 0.0;
  return r;
}

}  // namespace

TEST(LookAt, BuildsAnOpticalFrame) {
  const Eigen::Isometry3d T = sim::lookAt(Eigen::Vector3d(0, -2, 1), Eigen::Vector3d(0, 0, 1));
  EXPECT_TRUE(T.linear().col(2).isApprox(Eigen::Vector3d(0, 1, 0)));   // z forward
  EXPECT_TRUE(T.linear().col(1).isApprox(Eigen::Vector3d(0, 0, -1)));  // y down
  EXPECT_TRUE(T.linear().col(0).isApprox(Eigen::Vector3d(1, 0, 0)));   // x right
}

TEST(RenderFrame, GivesExactDepthAndLabels) {
  const sim::Scene scene = oneBox();
  // Looking at the box's face y = -0.2 from 2 m away, at the face's mid height.
  const Eigen::Isometry3d T =
      sim::lookAt(Eigen::Vector3d(0, -2.2, 0.2), Eigen::Vector3d(0, 0, 0.2));
  const sim::RenderedFrame f = sim::renderFrame(scene, T, exact(), 1);
  const std::size_t centre = 59 * 160 + 79;
  EXPECT_EQ(f.gt_ids[centre], 7u);
  EXPECT_NEAR(f.depth.depth_m[centre], 2.0, 1e-3);
  EXPECT_EQ(f.gt_ids[0], 0u);  // a corner sees the room
  const auto labelled = std::count(f.gt_ids.begin(), f.gt_ids.end(), 7u);
  // The face is 0.4 m wide at 2 m: 30 px at f = 150, so about 900 px.
  EXPECT_NEAR(static_cast<double>(labelled), 900.0, 80.0);
}

TEST(RenderFrame, NoiseIsReproducible) {
  const sim::Scene scene = sim::demoScene();
  sim::RenderOptions r;
  r.intrinsics = PinholeIntrinsics{80, 60, 80, 80, 40, 30};
  const Eigen::Isometry3d T =
      sim::lookAt(Eigen::Vector3d(0, -1.5, 1.2), Eigen::Vector3d(0, 1.2, 0.3));
  const auto a = sim::renderFrame(scene, T, r, 5);
  const auto b = sim::renderFrame(scene, T, r, 5);
  r.depth_noise = false;
  r.flying_pixel_share = 0.0;
  const auto clean = sim::renderFrame(scene, T, r, 5);
  std::size_t noisy = 0;
  for (std::size_t i = 0; i < a.depth.depth_m.size(); ++i) {
    if (std::isfinite(a.depth.depth_m[i])) {
      EXPECT_EQ(a.depth.depth_m[i], b.depth.depth_m[i]);
      noisy += a.depth.depth_m[i] != clean.depth.depth_m[i] ? 1 : 0;
    }
  }
  EXPECT_GT(noisy, a.depth.depth_m.size() / 2);  // the noise is there
}

TEST(DegradeMask, DilatesShiftsAndCutsHoles) {
  const int w = 40, h = 30;
  std::vector<std::uint32_t> ids(w * h, 0);
  for (int v = 10; v < 20; ++v) {
    for (int u = 10; u < 20; ++u) ids[v * w + u] = 3;
  }
  sim::MaskDegradation g;
  g.dilate_px = 2;
  auto count = [](const std::vector<std::uint32_t>& m) {
    return std::count(m.begin(), m.end(), 3u);
  };
  EXPECT_GT(count(sim::degradeMask(ids, w, h, g, 1)), 100 + 4 * 10 * 2 - 1);
  g.dilate_px = 0;
  g.shift_u_px = 5;
  const auto shifted = sim::degradeMask(ids, w, h, g, 1);
  EXPECT_EQ(count(shifted), 100);
  EXPECT_EQ(shifted[10 * w + 15], 3u);
  EXPECT_EQ(shifted[10 * w + 12], 0u);
  g.shift_u_px = 0;
  g.holes = 1;
  g.hole_radius_px = 2;
  EXPECT_LT(count(sim::degradeMask(ids, w, h, g, 1)), 100);
}

TEST(WriteSequence, WritesATumLayoutThatReadsBack) {
  const auto dir = test::uniqueTempDir("semmap-scene-test");
  std::filesystem::remove_all(dir);
  const sim::Scene scene = sim::demoScene();
  sim::RenderOptions r = exact();
  const auto poses = sim::orbit(Eigen::Vector3d(0.0, 1.2, 0.3), 3.0, 1.3, -2.0, -1.2, 3);
  ASSERT_TRUE(sim::writeSequence(dir.string(), scene, poses, r, sim::MaskDegradation{}, 1).ok());
  auto seq = dataset::openSequence(dir.string());
  ASSERT_TRUE(seq.ok()) << seq.error().message;
  ASSERT_EQ(seq->frames.size(), 3u);
  EXPECT_EQ(seq->instances.size(), scene.objects.size());
  EXPECT_EQ(seq->gt_boxes.size(), scene.objects.size());
  ASSERT_TRUE(seq->frames[1].T_world_camera.has_value());
  EXPECT_TRUE(seq->frames[1].T_world_camera->isApprox(poses[1], 1e-4));
  auto f = dataset::loadFrame(*seq, 1);
  ASSERT_TRUE(f.ok()) << f.error().message;
  EXPECT_EQ(f->cloud.width, 160);
  EXPECT_EQ(f->gt_ids.size(), f->cloud.size());
  // Depth survives the 16-bit PNG: a labelled pixel's point lies in its object's box.
  std::size_t checked = 0;
  for (std::size_t i = 0; i < f->gt_ids.size(); ++i) {
    const std::uint32_t id = f->gt_ids[i];
    if (id == 0 || !f->cloud.validAt(i)) continue;
    const Eigen::Vector3d p_W =
        *seq->frames[1].T_world_camera * f->cloud.points_C[i].cast<double>();
    EXPECT_TRUE(seq->gt_boxes[id - 1].contains(p_W, 0.005)) << "object " << id;
    ++checked;
  }
  EXPECT_GT(checked, 500u);
  std::filesystem::remove_all(dir);
}
