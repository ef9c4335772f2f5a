// semmap-data: makes the data semmap is tested and demonstrated on.
//   semmap-data synth --out DIR [--frames N] [--dilate PX] [--shift U,V] [--holes N] [--seed S]
//   semmap-data degrade --masks IN --out DIR [--dilate PX] [--shift U,V] [--holes N] [--seed S]
//   semmap-data bigmap --out FILE.ot [--cells N] [--classes K] [--voxel-m M]
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "semmap/mapping/map_io.h"
#include "semmap/sim/scene.h"

namespace {

constexpr const char* kUsage =
    "usage: semmap-data synth --out DIR [--frames N] [--dilate PX] [--shift U,V] [--holes N]\n"
    "                         [--seed S] [--no-noise]\n"
    "       semmap-data degrade --masks IN --out DIR [--dilate PX] [--shift U,V] [--holes N]\n"
    "                           [--seed S]\n"
    "       semmap-data bigmap --out FILE.ot [--cells N] [--classes K] [--voxel-m M]\n"
    "synth renders the built-in demo scene from a camera moving on an arc and writes it in the\n"
    "TUM layout of the cabinet data, with exact per-pixel labels in gt_ids/ and degraded masks.\n"
    "degrade writes a more degraded copy of a mask folder (NNNN_mask.png + masks.json).\n"
    "bigmap writes a map of N cells (default 1000000) as an OctoMap ColorOcTree: K classes\n"
    "(default 8, at most 8) as solid blocks side by side on the floor, to load the exports\n"
    "and the web viewer (import it with semmap import FILE.ot).\n";

int fail(const std::string& m) {
  std::cerr << "semmap-data: " << m << "\n";
  return 2;
}

// A map of `cells` cells in `classes` solid blocks, each a column of layers of a square.
int bigMap(const std::vector<std::string>& args) {
  std::string out;
  long cells = 1000000;
  int classes = 8;
  double voxel_m = 0.05;
  for (std::size_t i = 1; i < args.size(); ++i) {
    const std::string& a = args[i];
    const bool has = i + 1 < args.size();
    if (a == "--out" && has) {
      out = args[++i];
    } else if (a == "--cells" && has) {
      cells = std::atol(args[++i].c_str());
    } else if (a == "--classes" && has) {
      classes = std::atoi(args[++i].c_str());
    } else if (a == "--voxel-m" && has) {
      voxel_m = std::atof(args[++i].c_str());
    } else {
      return fail("unknown or incomplete option \"" + a + "\"\n" + kUsage);
    }
  }
  if (out.empty()) return fail("--out is required");
  if (cells < 1 || cells > (1L << 24)) return fail("--cells must be in [1, 16777216]");
  if (classes < 1 || classes > 8) return fail("--classes must be in [1, 8]");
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

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    std::cout << kUsage;
    return args.empty() ? 2 : 0;
  }
  const std::string cmd = args[0];
  if (cmd == "bigmap") return bigMap(args);
  if (cmd != "synth" && cmd != "degrade") return fail("unknown command \"" + cmd + "\"\n" + kUsage);
  std::string out, masks;
  int frames = 24;
  bool noise = true;
  std::uint64_t seed = 1;
  semmap::sim::MaskDegradation g;
  g.dilate_px = cmd == "synth" ? 4 : 0;
  for (std::size_t i = 1; i < args.size(); ++i) {
    const std::string& a = args[i];
    const bool has = i + 1 < args.size();
    if (a == "--out" && has) {
      out = args[++i];
    } else if (a == "--masks" && has) {
      masks = args[++i];
    } else if (a == "--frames" && has) {
      frames = std::atoi(args[++i].c_str());
    } else if (a == "--dilate" && has) {
      g.dilate_px = std::atoi(args[++i].c_str());
    } else if (a == "--holes" && has) {
      g.holes = std::atoi(args[++i].c_str());
    } else if (a == "--seed" && has) {
      seed = std::strtoull(args[++i].c_str(), nullptr, 10);
    } else if (a == "--shift" && has) {
      const std::string v = args[++i];
      const auto comma = v.find(',');
      if (comma == std::string::npos) return fail("--shift needs U,V");
      g.shift_u_px = std::atoi(v.substr(0, comma).c_str());
      g.shift_v_px = std::atoi(v.substr(comma + 1).c_str());
    } else if (a == "--no-noise") {
      noise = false;
    } else {
      return fail("unknown or incomplete option \"" + a + "\"\n" + kUsage);
    }
  }
  if (out.empty()) return fail("--out is required");
  if (g.dilate_px < 0 || g.dilate_px > 100 || g.holes < 0 || g.holes > 100) {
    return fail("--dilate and --holes must be in [0, 100]");
  }
  if (cmd == "degrade") {
    if (masks.empty()) return fail("--masks is required");
    if (semmap::Status s = semmap::sim::degradeMaskFolder(masks, out, g, seed); !s)
      return fail(s.error().message);
    std::cout << "wrote degraded masks to " << out << "\n";
    return 0;
  }
  if (frames < 1 || frames > 10000) return fail("--frames must be in [1, 10000]");
  const semmap::sim::Scene scene = semmap::sim::demoScene();
  semmap::sim::RenderOptions render;
  render.depth_noise = noise;
  if (!noise) render.flying_pixel_share = 0.0;
  const auto poses = semmap::sim::demoTrajectory(frames);
  if (semmap::Status s = semmap::sim::writeSequence(out, scene, poses, render, g, seed); !s) {
    return fail(s.error().message);
  }
  std::cout << "wrote " << frames << " frames to " << out << "\n";
  return 0;
}
