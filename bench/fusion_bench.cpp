// Fusion speed (paper equation 5 with N = 10 noisy poses, 5 cm cells): semmap's SemanticMap
// against the same update done with OctoMap's ColorOcTree (search + setNodeValue per cell), on
// the same observations, frame after frame into one growing map. Counters give the cells each
// ends with (and how many differ), and the memory per cell.
//
//   build/bin/semmap_bench_fusion [--benchmark_filter=...]
//   Arg 0 = the 58 cabinet keyframes (when the recorded data is there), 1 = 8 synthetic frames
//   with ten detections each. SEMMAP_CABINET_DIR overrides ../shared/data/tum-fr3-cabinet.
#include <benchmark/benchmark.h>
#include <octomap/ColorOcTree.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "bench_data.h"
#include "semmap/dataset/tum_sequence.h"
#include "semmap/geometry/pose_noise.h"
#include "semmap/geometry/transform.h"
#include "semmap/mapping/objects.h"
#include "semmap/mapping/semantic_map.h"
#include "semmap/mapping/session.h"
#include "semmap/segmentation/segmenter.h"
#include "semmap/sim/scene.h"

namespace {

using namespace semmap;

constexpr double kVoxelM = 0.05;
constexpr int kSamples = 10;
constexpr float kK = 0.85f;

// One frame, segmented, with its N noisy poses drawn (5 cm on x and y, 2 degrees on yaw).
struct PreparedFrame {
  std::vector<ObservedDetection> detections;
  std::vector<std::vector<Eigen::Vector3f>> reduced;  // O_t: voxel centres both maps move
  std::vector<Rgb> colours;
  Eigen::Isometry3d T_map_sensor;
  std::vector<Eigen::Isometry3d> samples;
  OrganizedCloud cloud;
  PinholeIntrinsics intrinsics;
};

using bench::cabinetDir;

PreparedFrame prepare(const OrganizedCloud& cloud, const InstanceMask& mask,
                      const PinholeIntrinsics& K, const Eigen::Isometry3d& T_W_C,
                      std::mt19937_64& rng) {
  static const ClassRegistry classes;
  static const auto segmenter =
      std::move(createSegmenter("expansion", SessionConfig::defaultSegmenterOptions()).value());
  const auto [T_map_base, T_base_sensor] = splitCameraPose(T_W_C);
  auto seg = segmentFrame(*segmenter, cloud, mask, classes, floorPlaneInCamera(T_base_sensor));
  PreparedFrame f;
  for (const Detection3D& d : seg->detections) {
    if (d.dropped()) continue;
    std::vector<Eigen::Vector3f> centres;
    for (const VoxelKey& v : d.voxels) centres.push_back(voxelCentre(v, kDefaultVoxelM));
    f.detections.push_back({d.instance.class_name, d.instance.score, centres});
    f.reduced.push_back(centres);
    f.colours.push_back(classes.colourOf(d.instance.class_name));
  }
  Covariance6d cov = Covariance6d::Zero();
  cov.diagonal() << 0.05 * 0.05, 0.05 * 0.05, 0, 0, 0, 0.035 * 0.035;
  const auto sampler = PoseNoiseSampler::create(cov, NoiseModel::kFull).value();
  f.samples = sampleSensorPoses(Eigen::Isometry3d::Identity(), T_map_base, T_base_sensor, sampler,
                                kSamples, NoiseAt::kRobotPose, rng);
  f.T_map_sensor = T_W_C;
  f.cloud = cloud;
  f.intrinsics = K;
  return f;
}

const std::vector<PreparedFrame>& cabinetFrames() {
  static const std::vector<PreparedFrame> frames = [] {
    std::vector<PreparedFrame> out;
    const std::string dir = cabinetDir();
    if (dir.empty()) return out;
    auto seq = dataset::openSequence(dir);
    if (!seq) return out;
    std::mt19937_64 rng(1);
    for (std::size_t i = 0; i < seq->frames.size(); ++i) {
      auto f = dataset::loadFrame(*seq, i);
      if (!f || !seq->frames[i].T_world_camera) continue;
      PinholeIntrinsics K = seq->intrinsics;
      K.width = f->cloud.width;
      K.height = f->cloud.height;
      out.push_back(prepare(f->cloud, f->mask, K, *seq->frames[i].T_world_camera, rng));
    }
    return out;
  }();
  return frames;
}

const std::vector<PreparedFrame>& syntheticFrames() {
  static const std::vector<PreparedFrame> frames = [] {
    std::vector<PreparedFrame> out;
    const sim::Scene scene = sim::demoScene();
    const sim::RenderOptions render;
    sim::MaskDegradation g;
    const auto poses = sim::demoTrajectory(8);
    std::vector<InstanceInfo> instances;
    for (const auto& o : scene.objects) instances.push_back({o.id, o.class_name, 0.9f});
    std::mt19937_64 rng(1);
    for (std::size_t k = 0; k < poses.size(); ++k) {
      const sim::RenderedFrame r = sim::renderFrame(scene, poses[k], render, k + 1);
      auto cloud = makeOrganizedCloud(r.depth, nullptr, render.intrinsics);
      InstanceMask mask{
          render.intrinsics.width, render.intrinsics.height,
          sim::degradeMask(r.gt_ids, render.intrinsics.width, render.intrinsics.height, g, k),
          instances};
      out.push_back(prepare(*cloud, mask, render.intrinsics, poses[k], rng));
    }
    return out;
  }();
  return frames;
}

const std::vector<PreparedFrame>& framesFor(const benchmark::State& state) {
  return state.range(0) == 0 ? cabinetFrames() : syntheticFrames();
}

FusionOptions fusionOptions(bool decay) {
  FusionOptions o;
  o.voxel_m = kVoxelM;
  o.k = kK;
  o.decay = decay;
  return o;
}

FrameUpdate updateOf(const PreparedFrame& f, std::uint32_t sequence) {
  FrameUpdate u;
  u.sequence = sequence;
  u.T_map_sensor = f.T_map_sensor;
  u.samples_map_sensor = f.samples;
  u.detections = f.detections;
  u.cloud = &f.cloud;
  u.intrinsics = f.intrinsics;
  return u;
}

// The baseline: equation 5 with OctoMap's ColorOcTree as the data structure. Per frame, the
// observations are summed in a frame octree (one search + setNodeValue per pose and cell), then
// each observed cell of the map is read, blended and written back with its class colour.
class ColorOcTreeFusion {
 public:
  ColorOcTreeFusion() : map_(kVoxelM) {
    map_.setClampingThresMin(1e-4);
    map_.setClampingThresMax(0.9999);
  }

  void integrate(const PreparedFrame& f, float prune_below) {
    octomap::ColorOcTree obs(kVoxelM);
    // Node values hold plain sums in [0, number of detections] here, not log-odds: the clamping
    // bounds (given as probabilities) are set far outside that.
    obs.setClampingThresMin(1e-12);
    obs.setClampingThresMax(1.0 - 1e-12);
    const float share = 1.0f / static_cast<float>(f.samples.size());
    for (const Eigen::Isometry3d& T : f.samples) {
      const Eigen::Isometry3f Tf = T.cast<float>();
      for (std::size_t d = 0; d < f.reduced.size(); ++d) {
        octomap::KeySet seen;  // a pose reaches a cell once
        for (const Eigen::Vector3f& p : f.reduced[d]) {
          const Eigen::Vector3f q = Tf * p;
          const octomap::OcTreeKey key = obs.coordToKey(q.x(), q.y(), q.z());
          if (!seen.insert(key).second) continue;
          const octomap::ColorOcTreeNode* node = obs.search(key);
          const float sum =
              (node != nullptr ? node->getValue() : 0.0f) + share * f.detections[d].score;
          obs.setNodeValue(key, sum, true);
          obs.setNodeColor(key, f.colours[d].r, f.colours[d].g, f.colours[d].b);
        }
      }
    }
    for (auto it = obs.begin_leafs(); it != obs.end_leafs(); ++it) {
      const octomap::OcTreeKey key = it.getKey();
      const float o = std::min(1.0f, it->getValue());
      const octomap::ColorOcTreeNode* old = map_.search(key);
      const float p =
          kK * (old != nullptr ? static_cast<float>(old->getOccupancy()) : 0.0f) + (1.0f - kK) * o;
      if (p < prune_below) {
        if (old != nullptr) map_.deleteNode(key);
        continue;
      }
      map_.setNodeValue(key, octomap::logodds(p), true);
      const auto c = it->getColor();
      map_.setNodeColor(key, c.r, c.g, c.b);
    }
  }

  const octomap::ColorOcTree& tree() const { return map_; }

 private:
  octomap::ColorOcTree map_;
};

// Both maps after every frame once (no decay): their cells, and how many are in one only.
struct Comparison {
  std::size_t ours = 0, octomap = 0, differ = 0;
  double ours_bytes_per_cell = 0, octomap_bytes_per_cell = 0;
};

const Comparison& compare(const std::vector<PreparedFrame>& frames) {
  static std::vector<std::pair<const void*, Comparison>> cache;
  for (const auto& [key, c] : cache) {
    if (key == &frames) return c;
  }
  SemanticMap map(fusionOptions(false));
  ColorOcTreeFusion baseline;
  std::uint32_t sequence = 0;
  for (const PreparedFrame& f : frames) {
    (void)map.integrate(updateOf(f, ++sequence));
    baseline.integrate(f, static_cast<float>(map.options().prune_below));
  }
  std::set<std::uint64_t> a, b;
  map.forEach([&](const VoxelKey& k, const MapCell&) { a.insert(packVoxelKey(k)); });
  const auto& tree = baseline.tree();
  for (auto it = tree.begin_leafs(); it != tree.end_leafs(); ++it) {
    const octomap::OcTreeKey k = it.getKey();
    b.insert(packVoxelKey(VoxelKey{k[0] - 32768, k[1] - 32768, k[2] - 32768}));
  }
  Comparison c;
  c.ours = a.size();
  c.octomap = b.size();
  std::vector<std::uint64_t> diff;
  std::set_symmetric_difference(a.begin(), a.end(), b.begin(), b.end(), std::back_inserter(diff));
  c.differ = diff.size();
  c.ours_bytes_per_cell = static_cast<double>(map.memoryBytes()) / std::max<std::size_t>(1, c.ours);
  c.octomap_bytes_per_cell =
      static_cast<double>(tree.memoryUsage()) / std::max<std::size_t>(1, tree.getNumLeafNodes());
  cache.emplace_back(&frames, c);
  return cache.back().second;
}

void setCounters(benchmark::State& state, const std::vector<PreparedFrame>& frames) {
  const Comparison& c = compare(frames);
  state.counters["cells_semmap"] = static_cast<double>(c.ours);
  state.counters["cells_octomap"] = static_cast<double>(c.octomap);
  state.counters["cells_differ"] = static_cast<double>(c.differ);
  state.counters["bytes_per_cell_semmap"] = c.ours_bytes_per_cell;
  state.counters["bytes_per_cell_octomap"] = c.octomap_bytes_per_cell;
  std::size_t points = 0;
  for (const auto& f : frames) {
    for (const auto& r : f.reduced) points += r.size();
  }
  state.counters["points_per_frame"] = static_cast<double>(points) / frames.size();
}

// Equation 5 into semmap's map; Arg(1) = 1 adds the visibility rule (decay of seen cells).
void BM_FusionSemanticMap(benchmark::State& state) {
  const auto& frames = framesFor(state);
  if (frames.empty()) return state.SkipWithError("recorded cabinet data not found");
  SemanticMap map(fusionOptions(state.range(1) != 0));
  std::uint32_t sequence = 0;
  std::size_t i = 0;
  for (auto _ : state) {
    auto r = map.integrate(updateOf(frames[i++ % frames.size()], ++sequence));
    benchmark::DoNotOptimize(r);
  }
  setCounters(state, frames);
  state.counters["cells_at_end"] = static_cast<double>(map.size());
}

void BM_FusionColorOcTree(benchmark::State& state) {
  const auto& frames = framesFor(state);
  if (frames.empty()) return state.SkipWithError("recorded cabinet data not found");
  ColorOcTreeFusion baseline;
  std::size_t i = 0;
  for (auto _ : state) {
    baseline.integrate(frames[i++ % frames.size()], 0.02f);
    benchmark::ClobberMemory();
  }
  setCounters(state, frames);
  state.counters["cells_at_end"] = static_cast<double>(baseline.tree().getNumLeafNodes());
}

// What a frame costs once the map is large: Arg(0) cells of other objects (boxes of 5 x 5 x 5
// cells spread over a 200 m x 200 m floor, outside the camera's view) before the cabinet frames
// are fused with the visibility rule, and the objects regrouped after each frame. The visibility
// rule visits every cell, so its cost grows with the map; the regrouping follows the changes.
void BM_FusionLargeMap(benchmark::State& state) {
  const auto& frames = cabinetFrames();
  if (frames.empty()) return state.SkipWithError("recorded cabinet data not found");
  SemanticMap map(fusionOptions(true));
  const ClassId other = map.classId("box");
  const auto cells = static_cast<std::size_t>(state.range(0));
  std::mt19937_64 rng(3);
  std::uniform_int_distribution<int> along(-2000, 2000);  // 5 cm cells: +-100 m
  while (map.size() < cells) {
    VoxelKey base{along(rng), along(rng), 0};
    if (std::abs(base.x) < 200 && std::abs(base.y) < 200) continue;  // keep the cabinet's room free
    for (int i = 0; i < 125 && map.size() < cells; ++i) {
      map.setProbability({base.x + i % 5, base.y + (i / 5) % 5, i / 25}, other, 0.8f);
    }
  }
  ObjectTracker objects;
  std::uint32_t sequence = 0;
  std::size_t i = 0;
  // The first grouping covers the whole map, as after a restart; it is timed on its own.
  (void)map.integrate(updateOf(frames[i++ % frames.size()], ++sequence));
  const auto g0 = std::chrono::steady_clock::now();
  objects.update(map, sequence, 0.0);
  state.counters["first_grouping_ms"] =
      1e3 * std::chrono::duration<double>(std::chrono::steady_clock::now() - g0).count();
  double fuse_s = 0.0, objects_s = 0.0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    auto r = map.integrate(updateOf(frames[i++ % frames.size()], ++sequence));
    benchmark::DoNotOptimize(r);
    const auto t1 = std::chrono::steady_clock::now();
    objects.update(map, sequence, 0.0);
    const auto t2 = std::chrono::steady_clock::now();
    fuse_s += std::chrono::duration<double>(t1 - t0).count();
    objects_s += std::chrono::duration<double>(t2 - t1).count();
  }
  const auto n = static_cast<double>(state.iterations());
  state.counters["fusion_ms"] = 1e3 * fuse_s / n;
  state.counters["objects_ms"] = 1e3 * objects_s / n;
  state.counters["objects"] = static_cast<double>(objects.objects().size());
  state.counters["bytes_per_cell"] = static_cast<double>(map.memoryBytes()) / map.size();
}

// semmap's side also pays, inside the timed loop, the copy of the frame's detections.
BENCHMARK(BM_FusionColorOcTree)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FusionSemanticMap)
    ->Args({0, 0})
    ->Args({1, 0})
    ->Args({0, 1})
    ->Args({1, 1})
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FusionLargeMap)->Arg(10000)->Arg(100000)->Arg(1000000)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
