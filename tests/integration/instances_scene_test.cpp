// `semmap-eval map` (eval::runMapEval) over the synthetic scene of instances: four chairs in a
// touching row, two bottles 2 cm apart, a cup on a table, a tv against a wall. Every instance
// must come out as an object of its own, its centroid inside its true box.
#include <filesystem>
#include <map>
#include <set>
#include <string>

#include <gtest/gtest.h>

#include "test_util.h"

#include "semmap/dataset/tum_sequence.h"
#include "semmap/eval/map_eval.h"
#include "semmap/sim/scene.h"

using namespace semmap;

namespace {

// The scene rendered along its trajectory (24 frames, masks dilated 4 px as `semmap-data synth`
// does), fused as `semmap-eval map --data DIR` does.
eval::MapEvalReport mapOf(const sim::Scene& scene, bool depth_noise) {
  const auto dir = test::uniqueTempDir("semmap-instances-scene");
  sim::RenderOptions render;
  render.depth_noise = depth_noise;
  if (!depth_noise) render.flying_pixel_share = 0.0;
  sim::MaskDegradation degradation;  // dilated 4 px
  EXPECT_TRUE(
      sim::writeSequence(dir.string(), scene, sim::instancesTrajectory(24), render, degradation, 1)
          .ok());
  auto seq = dataset::openSequence(dir.string());
  EXPECT_TRUE(seq.ok()) << seq.error().message;
  auto r = eval::runMapEval(*seq, eval::MapEvalOptions{});
  EXPECT_TRUE(r.ok()) << r.error().message;
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  return std::move(r.value());
}

// Per true object, the objects of its class whose centroid lies within `margin_m` of its true
// box; every true object must have one, no object may serve two, and no class may have more
// objects than the scene has.
void expectEveryInstanceApart(const sim::Scene& scene, const eval::MapEvalReport& r,
                              double margin_m) {
  std::map<std::string, std::size_t> truth_count, found_count;
  for (const sim::SceneObject& t : scene.objects) ++truth_count[t.class_name];
  for (const SemanticObject& o : r.objects) ++found_count[o.class_name];
  EXPECT_EQ(found_count, truth_count);
  std::set<std::uint32_t> used;
  for (const sim::SceneObject& t : scene.objects) {
    const Eigen::Vector3d centre = t.centre_W + t.box_centre_m;  // every yaw is 0
    const Eigen::Vector3d half = t.half_extents_m + Eigen::Vector3d::Constant(margin_m);
    std::size_t inside = 0;
    for (const SemanticObject& o : r.objects) {
      if (o.class_name != t.class_name) continue;
      const Eigen::Vector3d d = (o.centroid.cast<double>() - centre).cwiseAbs();
      if ((d.array() <= half.array()).all()) {
        ++inside;
        EXPECT_TRUE(used.insert(o.id).second) << "object " << o.id << " serves two";
      }
    }
    EXPECT_EQ(inside, 1u) << t.class_name << " " << t.id << " at " << centre.transpose();
  }
}

}  // namespace

TEST(InstancesScene, EveryInstanceIsAnObjectWithItsCentroidInsideItsTrueBox) {
  const sim::Scene scene = sim::instancesScene();
  ASSERT_EQ(scene.objects.size(), 9u);
  const eval::MapEvalReport r = mapOf(scene, false);
  EXPECT_EQ(r.frames, 24u);
  expectEveryInstanceApart(scene, r, 0.0);
}

TEST(InstancesScene, UnderKinectNoiseEveryInstanceStaysApartWithinACellOfItsBox) {
  // Flying pixels at the bottles' edges leave a trail behind them that pulls the centroid of
  // the one seen against the other a few mm to 4 cm back: within one 5 cm cell of the box.
  const sim::Scene scene = sim::instancesScene();
  const eval::MapEvalReport r = mapOf(scene, true);
  expectEveryInstanceApart(scene, r, 0.05);
}
