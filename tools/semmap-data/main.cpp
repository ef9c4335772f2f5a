// semmap-data: makes the data semmap is tested and demonstrated on.
//   semmap-data synth --out DIR [--frames N] [--dilate PX] [--shift U,V] [--holes N] [--seed S]
//   semmap-data degrade --masks IN --out DIR [--dilate PX] [--shift U,V] [--holes N] [--seed S]
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

#include "semmap/sim/scene.h"

namespace {

constexpr const char* kUsage =
    "usage: semmap-data synth --out DIR [--frames N] [--dilate PX] [--shift U,V] [--holes N]\n"
    "                         [--seed S] [--no-noise]\n"
    "       semmap-data degrade --masks IN --out DIR [--dilate PX] [--shift U,V] [--holes N]\n"
    "                           [--seed S]\n"
    "synth renders the built-in demo scene from a camera moving on an arc and writes it in the\n"
    "TUM layout of the cabinet data, with exact per-pixel labels in gt_ids/ and degraded masks.\n"
    "degrade writes a more degraded copy of a mask folder (NNNN_mask.png + masks.json).\n";

int fail(const std::string& m) {
  std::cerr << "semmap-data: " << m << "\n";
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    std::cout << kUsage;
    return args.empty() ? 2 : 0;
  }
  const std::string cmd = args[0];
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
