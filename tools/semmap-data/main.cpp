// semmap-data: makes the data semmap is tested and demonstrated on.
//   semmap-data synth --out DIR [--scene demo|instances] [--frames N] [--dilate PX]
//                     [--shift U,V] [--holes N] [--seed S]
//   semmap-data degrade --masks IN --out DIR [--dilate PX] [--shift U,V] [--holes N] [--seed S]
//   semmap-data bigmap --out FILE.ot [--cells N] [--classes K] [--voxel-m M]
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "semmap/mapping/map_io.h"
#include "semmap/sim/scene.h"
#include "tool_args.h"

namespace {

constexpr const char* kUsage =
    "usage: semmap-data synth --out DIR [--scene demo|instances] [--frames N] [--dilate PX]\n"
    "                         [--shift U,V] [--holes N] [--seed S] [--no-noise]\n"
    "       semmap-data degrade --masks IN --out DIR [--dilate PX] [--shift U,V] [--holes N]\n"
    "                           [--seed S]\n"
    "       semmap-data bigmap --out FILE.ot [--cells N] [--classes K] [--voxel-m M]\n"
    "synth renders the built-in demo scene (or the scene of instances: touching chairs, bottles\n"
    "2 cm apart, a cup on a table, a tv against a wall) from a camera moving on an arc and\n"
    "writes it in the TUM layout of the cabinet data, with exact per-pixel labels in gt_ids/ and\n"
    "degraded masks.\n"
    "degrade writes a more degraded copy of a mask folder (NNNN_mask.png + masks.json).\n"
    "bigmap writes a map of N cells (default 1000000) as an OctoMap ColorOcTree: K classes\n"
    "(default 8, at most 8) as solid blocks side by side on the floor, to load the exports\n"
    "and the web viewer (import it with semmap import FILE.ot).\n";

using semmap::tools::nextNumber;
using semmap::tools::nextValue;

int fail(const std::string& m) { return semmap::tools::fail("semmap-data", m); }

// The whole number after option args[i], within [lo, hi].
bool nextCount(const std::vector<std::string>& args, std::size_t& i, double lo, double hi,
               long& out) {
  double x = 0.0;
  if (!nextNumber(args, i, x) || x != std::floor(x) || x < lo || x > hi) return false;
  out = static_cast<long>(x);
  return true;
}

// A map of `cells` cells in `classes` solid blocks, each a column of layers of a square.
int bigMap(const std::vector<std::string>& args) {
  std::string out;
  long cells = 1000000;
  int classes = 8;
  double voxel_m = 0.05;
  for (std::size_t i = 1; i < args.size(); ++i) {
    const std::string& a = args[i];
    long n = 0;
    if (a == "--out") {
      if (!nextValue(args, i, out)) return fail("--out needs a file name");
    } else if (a == "--cells") {
      if (!nextCount(args, i, 1, 1 << 24, cells)) return fail("--cells must be in [1, 16777216]");
    } else if (a == "--classes") {
      if (!nextCount(args, i, 1, 8, n)) return fail("--classes must be in [1, 8]");
      classes = static_cast<int>(n);
    } else if (a == "--voxel-m") {
      if (!nextNumber(args, i, voxel_m)) return fail("--voxel-m needs a number");
    } else {
      return fail("unknown option \"" + a + "\"\n" + kUsage);
    }
  }
  if (out.empty()) return fail("--out is required");
  semmap::FusionOptions options;
  options.voxel_m = voxel_m;
  if (semmap::Status s = semmap::validate(options); !s) return fail(s.error().message);
  static const char* const kNames[] = {"cup", "bottle", "chair", "oven",
                                       "tv",  "couch",  "bed",   "refrigerator"};
  semmap::SemanticMap map(options);
  const long per_class = (cells + classes - 1) / classes;
  // Blocks of side x side cells in plan, as many layers high as their share needs.
  const int side =
      std::max(1, static_cast<int>(std::ceil(std::cbrt(static_cast<double>(per_class)))));
  long made = 0;
  for (int c = 0; c < classes && made < cells; ++c) {
    const semmap::ClassId id = map.classId(kNames[c]);
    const int x0 = (c % 4) * (side + 4);
    const int y0 = (c / 4) * (side + 4);
    for (long n = 0; n < per_class && made < cells; ++n, ++made) {
      const int x = static_cast<int>(n % side);
      const int y = static_cast<int>((n / side) % side);
      const int z = static_cast<int>(n / (static_cast<long>(side) * side));
      map.setProbability(semmap::VoxelKey{x0 + x, y0 + y, z}, id, 0.9f);
    }
  }
  const semmap::ExportResult tree = semmap::exportColorOcTree(map);
  std::ofstream file(out, std::ios::binary);
  file << tree.bytes;
  if (!file) return fail("cannot write " + out);
  std::cout << "wrote " << tree.cells << " cells of " << classes << " classes to " << out << "\n";
  return 0;
}

// synth and degrade: a rendered sequence, or a folder of masks degraded further.
int sequenceOrMasks(const std::vector<std::string>& args) {
  const std::string& cmd = args[0];
  std::string out, masks, scene_name = "demo";
  long frames = 24;
  bool noise = true;
  std::uint64_t seed = 1;
  semmap::sim::MaskDegradation g;
  g.dilate_px = cmd == "synth" ? 4 : 0;
  for (std::size_t i = 1; i < args.size(); ++i) {
    const std::string& a = args[i];
    long n = 0;
    std::string v;
    if (a == "--out" || a == "--masks") {
      if (!nextValue(args, i, a == "--out" ? out : masks)) return fail(a + " needs a folder");
    } else if (a == "--frames") {
      if (!nextCount(args, i, 1, 10000, frames)) return fail("--frames must be in [1, 10000]");
    } else if (a == "--dilate" || a == "--holes") {
      if (!nextCount(args, i, 0, 100, n)) return fail(a + " must be in [0, 100]");
      (a == "--dilate" ? g.dilate_px : g.holes) = static_cast<int>(n);
    } else if (a == "--seed") {
      char* end = nullptr;
      errno = 0;
      const bool read = nextValue(args, i, v) && !v.empty() && v[0] != '-';
      seed = read ? std::strtoull(v.c_str(), &end, 10) : 0;
      if (!read || errno != 0 || end == v.c_str() || *end != '\0') {
        return fail("--seed needs a whole number in [0, 2^64)");
      }
    } else if (a == "--shift") {
      double u = 0.0, w = 0.0;
      const auto comma = nextValue(args, i, v) ? v.find(',') : std::string::npos;
      auto pixels = [](const std::string& t, double& px) {
        return semmap::tools::parseDouble(t, px) && px == std::floor(px) && std::fabs(px) <= 1000;
      };
      if (comma == std::string::npos || !pixels(v.substr(0, comma), u) ||
          !pixels(v.substr(comma + 1), w)) {
        return fail("--shift needs U,V, whole pixels within 1000");
      }
      g.shift_u_px = static_cast<int>(u);
      g.shift_v_px = static_cast<int>(w);
    } else if (a == "--scene" && cmd == "synth") {
      if (!nextValue(args, i, scene_name) || (scene_name != "demo" && scene_name != "instances")) {
        return fail("--scene must be demo or instances");
      }
    } else if (a == "--no-noise") {
      noise = false;
    } else {
      return fail("unknown option \"" + a + "\"\n" + kUsage);
    }
  }
  if (out.empty()) return fail("--out is required");
  if (cmd == "degrade") {
    if (masks.empty()) return fail("--masks is required");
    if (semmap::Status s = semmap::sim::degradeMaskFolder(masks, out, g, seed); !s)
      return fail(s.error().message);
    std::cout << "wrote degraded masks to " << out << "\n";
    return 0;
  }
  const bool instances = scene_name == "instances";
  const semmap::sim::Scene scene =
      instances ? semmap::sim::instancesScene() : semmap::sim::demoScene();
  semmap::sim::RenderOptions render;
  render.depth_noise = noise;
  if (!noise) render.flying_pixel_share = 0.0;
  const auto poses = instances ? semmap::sim::instancesTrajectory(static_cast<int>(frames))
                               : semmap::sim::demoTrajectory(static_cast<int>(frames));
  if (semmap::Status s = semmap::sim::writeSequence(out, scene, poses, render, g, seed); !s) {
    return fail(s.error().message);
  }
  std::cout << "wrote " << frames << " frames to " << out << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return semmap::tools::dispatch(
      argc, argv, "semmap-data", kUsage,
      {{"synth", sequenceOrMasks}, {"degrade", sequenceOrMasks}, {"bigmap", bigMap}});
}
