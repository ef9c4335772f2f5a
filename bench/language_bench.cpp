// Goals in words: the time of one phrase over a map of 1,000 objects, beside the query the map
// already had (the nearest object of a class, nearestObject). Each benchmark runs one query per
// repetition, 1,000 repetitions, and reports the median and the 99th percentile of those single
// query times (p50, p99) besides the mean.
//
//   build/release/bin/semmap_bench_language --benchmark_filter=...
//
// The map: a 40 m x 25 m floor of 100 rooms in a 10 x 10 grid, a dining table in each with
// cups, bottles and books on it and a box under it, chairs, couches, tvs on the walls; 1,000
// objects of 9 classes, fixed by a seed. Four regions cover the floor's quarters.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <random>
#include <string>
#include <vector>

#include "semmap/language/answer.h"
#include "semmap/language/lexicon.h"
#include "semmap/language/parser.h"
#include "semmap/mapping/objects.h"

namespace {

using namespace semmap;

SemanticObject object(std::uint32_t id, const char* cls, Eigen::Vector3f lo, Eigen::Vector3f hi) {
  SemanticObject o;
  o.id = id;
  o.class_name = cls;
  o.box.extend(lo);
  o.box.extend(hi);
  o.centroid = 0.5f * (lo + hi);
  o.confidence = 0.8f;
  return o;
}

// 100 rooms of 4 m x 2.5 m, ten objects each.
const std::vector<SemanticObject>& bigMap() {
  static const std::vector<SemanticObject> kObjects = [] {
    std::mt19937 rng(21);
    std::uniform_real_distribution<float> jitter(-0.2f, 0.2f);
    std::vector<SemanticObject> out;
    std::uint32_t id = 1;
    for (int rx = 0; rx < 10; ++rx) {
      for (int ry = 0; ry < 10; ++ry) {
        const float x = rx * 4.0f + 2.0f + jitter(rng), y = ry * 2.5f + 1.25f + jitter(rng);
        out.push_back(
            object(id++, "dining table", {x - 0.6f, y - 0.4f, 0}, {x + 0.6f, y + 0.4f, 0.75f}));
        out.push_back(object(id++, "cup", {x - 0.3f + jitter(rng), y - 0.05f, 0.75f},
                             {x - 0.2f, y + 0.05f, 0.87f}));
        out.push_back(object(id++, "bottle", {x + 0.1f, y - 0.2f + jitter(rng), 0.75f},
                             {x + 0.18f, y - 0.12f, 1.05f}));
        out.push_back(
            object(id++, "book", {x + 0.3f, y + 0.1f, 0.75f}, {x + 0.5f, y + 0.25f, 0.79f}));
        out.push_back(object(id++, "box", {x - 0.2f, y - 0.2f, 0}, {x + 0.1f, y + 0.1f, 0.3f}));
        out.push_back(object(id++, "chair", {x - 1.2f, y - 0.25f, 0}, {x - 0.7f, y + 0.25f, 0.9f}));
        out.push_back(object(id++, "chair", {x + 0.7f, y - 0.25f, 0}, {x + 1.2f, y + 0.25f, 0.9f}));
        out.push_back(object(id++, "couch", {x - 1.5f, y + 0.7f, 0}, {x + 0.3f, y + 1.2f, 0.8f}));
        out.push_back(object(id++, "tv", {x + 0.8f, y + 1.1f, 0.8f}, {x + 1.6f, y + 1.2f, 1.3f}));
        out.push_back(object(id++, "cup", {x + 1.6f + jitter(rng), y - 1.0f, 0},
                             {x + 1.7f, y - 0.9f, 0.12f}));
      }
    }
    return out;
  }();
  return kObjects;
}

std::vector<Region> quarters() {
  auto rect = [](const char* name, double x0, double y0, double x1, double y1) {
    return Region{name, {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}}, {}, {}};
  };
  return {rect("kitchen", 0, 0, 20, 12.5), rect("hall", 20, 0, 40, 12.5),
          rect("living room", 0, 12.5, 20, 25), rect("office", 20, 12.5, 40, 25)};
}

const Eigen::Vector3d kRobot(13.0, 7.0, 0.0);

double quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const auto i = static_cast<std::size_t>(pos);
  const double f = pos - static_cast<double>(i);
  return i + 1 < v.size() ? v[i] * (1.0 - f) + v[i + 1] * f : v[i];
}

void percentiles(benchmark::internal::Benchmark* b) {
  b->Iterations(1)
      ->Repetitions(1000)
      ->ReportAggregatesOnly(true)
      ->ComputeStatistics("p50", [](const std::vector<double>& v) { return quantile(v, 0.50); })
      ->ComputeStatistics("p99", [](const std::vector<double>& v) { return quantile(v, 0.99); })
      ->Unit(benchmark::kMicrosecond);
}

// Baseline: the nearest cup by centroid, the query semmap had before phrases.
void BM_NearestObjectBaseline(benchmark::State& state) {
  const auto& objects = bigMap();
  const Eigen::Vector3f from = kRobot.cast<float>();
  for (auto _ : state) {
    auto n = nearestObject(objects, "cup", from);
    benchmark::DoNotOptimize(n);
  }
}
BENCHMARK(BM_NearestObjectBaseline)->Apply(percentiles);

// The same question as a phrase: lexicon, parse and evaluation.
void BM_PhraseNearestCup(benchmark::State& state) {
  const auto& objects = bigMap();
  const auto regions = quarters();
  for (auto _ : state) {
    auto a = answerPhrase("the nearest cup", objects, regions, Viewpoint::at(kRobot));
    if (!a.ok() || a->objects.size() != 1) state.SkipWithError("no answer");
    benchmark::DoNotOptimize(a);
  }
}
BENCHMARK(BM_PhraseNearestCup)->Apply(percentiles);

// Support, nesting and a region: 200 cups, each against 100 tables, each against 200 chairs.
void BM_PhraseNested(benchmark::State& state) {
  const auto& objects = bigMap();
  const auto regions = quarters();
  for (auto _ : state) {
    auto a = answerPhrase("the cup on the table near a chair in the kitchen", objects, regions,
                          Viewpoint::at(kRobot));
    if (!a.ok() || a->objects.empty()) state.SkipWithError("no answer");
    benchmark::DoNotOptimize(a);
  }
}
BENCHMARK(BM_PhraseNested)->Apply(percentiles);

// Between and an ordinal: every box against every pair of chairs (100 x 200 x 200).
void BM_PhraseBetween(benchmark::State& state) {
  const auto& objects = bigMap();
  const auto regions = quarters();
  for (auto _ : state) {
    auto a = answerPhrase("the second nearest box between a chair and a chair", objects, regions,
                          Viewpoint::at(kRobot));
    if (!a.ok()) state.SkipWithError("no answer");
    benchmark::DoNotOptimize(a);
  }
}
BENCHMARK(BM_PhraseBetween)->Apply(percentiles);

// Only the lexicon and the parse, for the share of the above that is words.
void BM_ParseOnly(benchmark::State& state) {
  for (auto _ : state) {
    const Lexicon lexicon({"box"}, {"kitchen", "hall", "living room", "office"});
    auto p = parsePhrase("the cup on the table near a chair in the kitchen", lexicon);
    benchmark::DoNotOptimize(p);
  }
}
BENCHMARK(BM_ParseOnly)->Apply(percentiles);

}  // namespace

BENCHMARK_MAIN();
