// Imports of crafted OctoMap files (issue 14, item 5): how long the import takes and, run alone
// under /usr/bin/time -v, the peak memory it needs. Each file is refused or accepted as the cap
// of 2^24 cells and 2^24 nodes decides; the counter `cells` is the cells set (0 when refused).
//
//   /usr/bin/time -v build/release/bin/semmap_bench_import --benchmark_filter=BM_Import/0
//   Arg 0: 599 KB, 2^21 occupied leaves of 8 cells (exactly 2^24 cells: accepted);
//   Arg 1: 4.8 MB, 2^24 occupied leaves of 8 cells (2^27 cells: refused);
//   Arg 2: 4.8 MB, 2^24 free leaves (no cell, 19 M nodes: refused);
//   Arg 3: a real map's export, 1 M cells in 8 blocks (accepted), for comparison;
//   BM_MapAtTheCap: a map of 2^24 cells set directly, the memory the cap itself allows.
#include <benchmark/benchmark.h>

#include <cstddef>
#include <string>

#include "semmap/mapping/map_io.h"
#include "semmap/mapping/semantic_map.h"
#include "unit/mapping/crafted_octree.h"

namespace {

using namespace semmap;

std::string blocksExport() {
  FusionOptions o;
  o.voxel_m = 0.05;
  SemanticMap map(o);
  for (int b = 0; b < 8; ++b) {
    const ClassId c = map.classId("class " + std::to_string(b));
    for (int x = 0; x < 50; ++x) {
      for (int y = 0; y < 50; ++y) {
        for (int z = 0; z < 50; ++z) map.setProbability(VoxelKey{b * 60 + x, y, z}, c, 0.8f);
      }
    }
  }
  return exportColorOcTree(map).bytes;
}

std::string file(int which) {
  switch (which) {
    case 0:
      return test::craftedBinaryTree(8, 14, 0xAA);
    case 1:
      return test::craftedBinaryTree(7, 14, 0xAA);
    case 2:
      return test::craftedBinaryTree(7, 14, 0x55);
    default:
      return blocksExport();
  }
}

void BM_Import(benchmark::State& state) {
  const std::string bytes = file(static_cast<int>(state.range(0)));
  std::size_t cells = 0;
  for (auto _ : state) {
    FusionOptions o;
    o.voxel_m = 0.05;
    SemanticMap map(o);
    auto n = importOcTree(map, bytes);
    cells = n.ok() ? *n : 0;
    benchmark::DoNotOptimize(cells);
  }
  state.counters["cells"] = static_cast<double>(cells);
  state.counters["file_bytes"] = static_cast<double>(bytes.size());
}

// The cap's own size: a map holding 2^24 cells (a 256^3 block) set directly, no import.
void BM_MapAtTheCap(benchmark::State& state) {
  std::size_t cells = 0;
  for (auto _ : state) {
    FusionOptions o;
    o.voxel_m = 0.05;
    SemanticMap map(o);
    const ClassId c = map.classId("unknown");
    for (int x = 0; x < 256; ++x) {
      for (int y = 0; y < 256; ++y) {
        for (int z = 0; z < 256; ++z) map.setProbability(VoxelKey{x, y, z}, c, 0.97f);
      }
    }
    cells = map.size();
    benchmark::DoNotOptimize(cells);
  }
  state.counters["cells"] = static_cast<double>(cells);
}

BENCHMARK(BM_Import)->Arg(0)->Arg(1)->Arg(2)->Arg(3)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK(BM_MapAtTheCap)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
