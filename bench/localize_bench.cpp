// One localize() call on the synthetic demo scene (640x480, ten objects), mapped from the first
// half of the demo trajectory, on a frame of the second half: without a prior, with a prior,
// and, as the baseline, the 3D segmentation of the same frame alone (the part of the call that
// mapping pays too). Each repetition is one call, so the median and p99 are of single calls.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <vector>

#include <benchmark/benchmark.h>

#include "semmap/localization/localize.h"
#include "semmap/segmentation/decode.h"
#include "semmap/sim/scene.h"

using namespace semmap;

namespace {

constexpr int kFrames = 48;
constexpr int kProbe = 36;  // a frame of the second half

FrameInput renderedFrame(const sim::Scene& scene, const Eigen::Isometry3d& T_W_C, int k,
                         bool with_pose) {
  const sim::RenderOptions render;
  const sim::RenderedFrame r =
      sim::renderFrame(scene, T_W_C, render, static_cast<std::uint64_t>(k + 1));
  FrameInput in;
  in.stamp = 0.1 * k;
  in.cloud = makeOrganizedCloud(r.depth, nullptr, render.intrinsics).value();
  in.intrinsics = render.intrinsics;
  in.mask.width = render.intrinsics.width;
  in.mask.height = render.intrinsics.height;
  in.mask.ids = sim::degradeMask(r.gt_ids, render.intrinsics.width, render.intrinsics.height,
                                 sim::MaskDegradation{}, static_cast<std::uint64_t>(k));
  for (const auto& o : scene.objects) in.mask.instances.push_back({o.id, o.class_name, 0.9f});
  const FrameNames names;
  const auto [T_map_base, T_base_sensor] = splitCameraPose(T_W_C);
  in.transforms = {{names.base_footprint, names.sensor, T_base_sensor, false}};
  if (with_pose) in.transforms.push_back({names.map, names.base_footprint, T_map_base, false});
  return in;
}

struct Fixture {
  std::unique_ptr<MappingSession> session;
  FrameInput probe;
  Eigen::Isometry3d T_map_base = Eigen::Isometry3d::Identity();
};

const Fixture& fixture() {
  static const Fixture f = [] {
    Fixture out;
    const sim::Scene scene = sim::demoScene();
    const auto poses = sim::demoTrajectory(kFrames);
    SessionConfig c;
    c.fusion.voxel_m = 0.05;
    c.samples = 10;
    out.session = std::move(MappingSession::create(c).value());
    for (int k = 0; k < kFrames / 2; ++k) {
      auto r =
          out.session->ingest(renderedFrame(scene, poses[static_cast<std::size_t>(k)], k, true));
      if (!r.ok()) std::abort();
    }
    out.probe = renderedFrame(scene, poses[kProbe], kProbe, false);
    out.T_map_base = splitCameraPose(poses[kProbe]).first;
    return out;
  }();
  return f;
}

double p99(const std::vector<double>& v) {
  std::vector<double> s = v;
  std::sort(s.begin(), s.end());
  const std::size_t i =
      static_cast<std::size_t>(std::ceil(0.99 * static_cast<double>(s.size()))) - 1;
  return s[std::min(i, s.size() - 1)];
}

void BM_LocalizeNoPrior(benchmark::State& state) {
  const Fixture& f = fixture();
  for (auto _ : state) {
    auto a = localize(*f.session, f.probe, std::nullopt);
    if (!a.ok() || !a->accepted) state.SkipWithError("not localized");
    benchmark::DoNotOptimize(a);
  }
}

void BM_LocalizeWithPrior(benchmark::State& state) {
  const Fixture& f = fixture();
  PosePrior prior;
  prior.T_map_pose = Eigen::Translation3d(0.3, -0.2, 0.0) * f.T_map_base *
                     Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitZ());
  prior.covariance.diagonal() << 0.25, 0.25, 0.01, 0.01, 0.01, 0.07;
  for (auto _ : state) {
    auto a = localize(*f.session, f.probe, prior);
    if (!a.ok() || !a->accepted) state.SkipWithError("not localized");
    benchmark::DoNotOptimize(a);
  }
}

// Baseline: the session's 3D segmentation of the same frame, which localize() starts with.
void BM_SegmentationOnly(benchmark::State& state) {
  const Fixture& f = fixture();
  const SessionConfig& c = f.session->config();
  auto segmenter = createSegmenter(c.method, c.segmenter);
  const std::optional<Plane> floor_S = floorPlaneInCamera(f.probe.transforms[0].T_parent_child);
  for (auto _ : state) {
    auto s = segmentFrame(**segmenter, f.probe.cloud, f.probe.mask, f.session->map().registry(),
                          floor_S);
    benchmark::DoNotOptimize(s);
  }
}

// Repetitions (single calls) per benchmark: 50, or SEMMAP_BENCH_REPETITIONS (a localization
// without a prior takes tens of seconds, so 50 of them take half an hour). Google Benchmark's
// --benchmark_repetitions does not override a count set here.
int repetitions() {
  const char* text = std::getenv("SEMMAP_BENCH_REPETITIONS");
  const int n = text != nullptr ? std::atoi(text) : 0;
  return n > 0 ? n : 50;
}

}  // namespace

BENCHMARK(BM_SegmentationOnly)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1)
    ->Repetitions(repetitions())
    ->ComputeStatistics("p99", p99)
    ->ReportAggregatesOnly(true);
BENCHMARK(BM_LocalizeNoPrior)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1)
    ->Repetitions(repetitions())
    ->ComputeStatistics("p99", p99)
    ->ReportAggregatesOnly(true);
BENCHMARK(BM_LocalizeWithPrior)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1)
    ->Repetitions(repetitions())
    ->ComputeStatistics("p99", p99)
    ->ReportAggregatesOnly(true);

BENCHMARK_MAIN();
