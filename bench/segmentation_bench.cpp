// 3D segmentation speed: `expansion` against `expansion-reference` (and the baselines) on the
// same 640x480 frames, cabinet (when the recorded data is there) and synthetic, with the voxel
// IoU between the outputs of the two expansions as a counter.
//
//   build/bin/semmap_bench_segmentation [--benchmark_filter=...]
//   SEMMAP_CABINET_DIR=/path/to/tum-fr3-cabinet overrides ../shared/data/tum-fr3-cabinet.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <set>
#include <string>
#include <vector>

#include "bench_data.h"
#include "semmap/dataset/tum_sequence.h"
#include "semmap/segmentation/segmenter.h"
#include "semmap/sim/scene.h"

namespace {

using namespace semmap;

struct BenchFrame {
  OrganizedCloud cloud;
  InstanceMask mask;
};

using bench::cabinetDir;

// Every 4th cabinet keyframe with a trusted pose: 14 frames.
const std::vector<BenchFrame>& cabinetFrames() {
  static const std::vector<BenchFrame> frames = [] {
    std::vector<BenchFrame> out;
    const std::string dir = cabinetDir();
    if (dir.empty()) return out;
    auto seq = dataset::openSequence(dir);
    if (!seq) return out;
    for (std::size_t i = 0; i < seq->frames.size(); i += 4) {
      auto f = dataset::loadFrame(*seq, i);
      if (f) out.push_back({std::move(f->cloud), std::move(f->mask)});
    }
    return out;
  }();
  return frames;
}

// Synthetic frames of the demo scene, ten objects each, masks dilated 4 px and shifted.
const std::vector<BenchFrame>& syntheticFrames() {
  static const std::vector<BenchFrame> frames = [] {
    std::vector<BenchFrame> out;
    const sim::Scene scene = sim::demoScene();
    const sim::RenderOptions render;
    sim::MaskDegradation g;
    g.shift_u_px = 3;
    g.shift_v_px = 2;
    const auto poses = sim::demoTrajectory(8);
    std::vector<InstanceInfo> instances;
    for (const auto& o : scene.objects) instances.push_back({o.id, o.class_name, 0.9f});
    for (std::size_t k = 0; k < poses.size(); ++k) {
      const sim::RenderedFrame r = sim::renderFrame(scene, poses[k], render, k + 1);
      auto cloud = makeOrganizedCloud(r.depth, &r.colour, render.intrinsics);
      InstanceMask mask{
          render.intrinsics.width, render.intrinsics.height,
          sim::degradeMask(r.gt_ids, render.intrinsics.width, render.intrinsics.height, g, k),
          instances};
      out.push_back({std::move(*cloud), std::move(mask)});
    }
    return out;
  }();
  return frames;
}

const std::vector<BenchFrame>& framesOf(int which) {
  return which == 0 ? cabinetFrames() : syntheticFrames();
}

void runMethod(benchmark::State& state, const std::string& method) {
  const auto& frames = framesOf(static_cast<int>(state.range(0)));
  if (frames.empty()) {
    state.SkipWithError("recorded cabinet data not found: set SEMMAP_CABINET_DIR");
    return;
  }
  SegmenterOptions options;
  if (method == "expansion-paper") {
    options.expansion.seed = ExpansionOptions::Seed::kCentrePixel;
    options.expansion.lattice = ExpansionOptions::Lattice::kPaper;
  }
  auto segmenter = createSegmenter(method == "expansion-paper" ? "expansion" : method, options);
  if (!segmenter) {
    state.SkipWithError(segmenter.error().message.c_str());
    return;
  }
  const ClassRegistry classes;
  std::size_t i = 0;
  std::size_t detections = 0;
  for (auto _ : state) {
    const BenchFrame& f = frames[i++ % frames.size()];
    auto seg = segmentFrame(**segmenter, f.cloud, f.mask, classes);
    detections += seg->detections.size();
    benchmark::DoNotOptimize(seg);
  }
  state.counters["detections/frame"] =
      benchmark::Counter(static_cast<double>(detections) / static_cast<double>(state.iterations()));
  state.SetLabel(state.range(0) == 0 ? "cabinet" : "synthetic");
}

// Voxel IoU between expansion on the paper's lattice (seeded like the reference, at the
// box-centre pixel) and the reference: O_t voxels per detection that the reference kept.
void BM_ExpansionIoU(benchmark::State& state) {
  const auto& frames = framesOf(static_cast<int>(state.range(0)));
  if (frames.empty()) {
    state.SkipWithError("recorded cabinet data not found: set SEMMAP_CABINET_DIR");
    return;
  }
  SegmenterOptions options;
  options.expansion.seed = ExpansionOptions::Seed::kCentrePixel;
  options.expansion.lattice = ExpansionOptions::Lattice::kPaper;
  auto fast = createSegmenter("expansion", options);
  auto ref = createSegmenter("expansion-reference", options);
  const ClassRegistry classes;
  double iou_sum = 0.0, iou_min = 1.0;
  std::size_t n = 0;
  for (auto _ : state) {
    iou_sum = 0.0;
    iou_min = 1.0;
    n = 0;
    for (const BenchFrame& f : frames) {
      auto a = segmentFrame(**fast, f.cloud, f.mask, classes);
      auto b = segmentFrame(**ref, f.cloud, f.mask, classes);
      for (std::size_t k = 0; k < a->detections.size(); ++k) {
        if (b->detections[k].dropped()) continue;  // the reference lost its seed
        const std::set<VoxelKey> va(a->detections[k].voxels.begin(), a->detections[k].voxels.end());
        const std::set<VoxelKey> vb(b->detections[k].voxels.begin(), b->detections[k].voxels.end());
        std::size_t inter = 0;
        for (const auto& v : va) inter += vb.count(v);
        const double uni = static_cast<double>(va.size() + vb.size() - inter);
        const double iou = uni > 0 ? static_cast<double>(inter) / uni : 1.0;
        iou_sum += iou;
        iou_min = std::min(iou_min, iou);
        ++n;
      }
    }
  }
  state.counters["iou_mean"] = n ? iou_sum / static_cast<double>(n) : 0.0;
  state.counters["iou_min"] = iou_min;
  state.counters["detections"] = static_cast<double>(n);
  state.SetLabel(state.range(0) == 0 ? "cabinet" : "synthetic");
}

void BM_Direct(benchmark::State& s) { runMethod(s, "direct"); }
void BM_Erosion(benchmark::State& s) { runMethod(s, "erosion"); }
void BM_ExpansionReference(benchmark::State& s) { runMethod(s, "expansion-reference"); }
void BM_Expansion(benchmark::State& s) { runMethod(s, "expansion"); }
void BM_ExpansionPaperLattice(benchmark::State& s) { runMethod(s, "expansion-paper"); }

}  // namespace

// Argument: 0 = cabinet frames, 1 = synthetic frames.
BENCHMARK(BM_Direct)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Erosion)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ExpansionReference)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Expansion)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ExpansionPaperLattice)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ExpansionIoU)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->Iterations(1);

BENCHMARK_MAIN();
