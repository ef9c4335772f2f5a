// semmap-eval: the paper's experiments on recorded sequences.
//   semmap-eval exp1 --data DIR [--masks DIR] [--voxel-m 0.02] [--methods a,b] [--json] ...
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "semmap/eval/exp1.h"

namespace {

constexpr const char* kUsage =
    "usage: semmap-eval exp1 --data DIR [options]\n"
    "  --data DIR          recorded sequence in the TUM layout (rgb.txt, depth.txt, TUM3.yaml, "
    "...)\n"
    "  --masks DIR         mask folder (NNNN_mask.png + masks.json), default DIR/masks\n"
    "  --voxel-m M         voxel edge kr in metres (default 0.02)\n"
    "  --methods LIST      comma-separated: direct,erosion,expansion-reference,expansion (default "
    "all)\n"
    "  --floor MODE        support plane for expansion: pose (floor z=0 of the world), ransac, "
    "off\n"
    "                      (default pose)\n"
    "  --floor-distance-m D  points up to D above the floor belong to it (default 0.005)\n"
    "  --min-agreement A   skip frames whose gt_pose_agreement is below A (default 0.9)\n"
    "  --margin-m M        box ground truth tolerance (default 0.03)\n"
    "  --voxel-truth R     a voxel is true when: majority (of its points), all, centre\n"
    "                      (its centre in the box); default majority\n"
    "  --erosion-px K      erosion kernel side (default 9)\n"
    "  --min-points N      expansion: points a voxel needs to conduct growth (default 1)\n"
    "  --contact-voxels N  expansion: floor voxels within N voxels of the object join it (default "
    "2)\n"
    "  --max-frames N      evaluate at most N frames\n"
    "  --json              one JSON object on stdout\n"
    "  --per-frame         with --json: per-frame voxel counts and times (figures 8-9)\n";

int fail(const std::string& message) {
  std::cerr << "semmap-eval: " << message << "\n";
  return 2;
}

bool parseDouble(const std::string& s, double& out) {
  char* end = nullptr;
  out = std::strtod(s.c_str(), &end);
  return end != s.c_str() && *end == '\0';
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    std::cout << kUsage;
    return args.empty() ? 2 : 0;
  }
  if (args[0] != "exp1") return fail("unknown experiment \"" + args[0] + "\"\n" + kUsage);
  semmap::eval::Exp1Options options;
  std::string data, masks;
  bool json = false, per_frame = false;
  for (std::size_t i = 1; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&](std::string& out) {
      if (i + 1 >= args.size()) return false;
      out = args[++i];
      return true;
    };
    auto number = [&](double& out) {
      std::string v;
      return value(v) && parseDouble(v, out);
    };
    double x = 0.0;
    std::string v;
    if (a == "--data") {
      if (!value(data)) return fail("--data needs a folder");
    } else if (a == "--masks") {
      if (!value(masks)) return fail("--masks needs a folder");
    } else if (a == "--voxel-m") {
      if (!number(options.voxel_m)) return fail("--voxel-m needs a number");
    } else if (a == "--methods") {
      if (!value(v)) return fail("--methods needs a list");
      options.methods.clear();
      std::stringstream ss(v);
      std::string m;
      while (std::getline(ss, m, ',')) {
        if (!m.empty()) options.methods.push_back(m);
      }
    } else if (a == "--floor") {
      if (!value(v)) return fail("--floor needs pose, ransac or off");
      if (v == "pose") {
        options.floor = semmap::eval::FloorSource::kPose;
      } else if (v == "ransac") {
        options.floor = semmap::eval::FloorSource::kRansac;
      } else if (v == "off") {
        options.floor = semmap::eval::FloorSource::kOff;
      } else {
        return fail("--floor needs pose, ransac or off");
      }
    } else if (a == "--voxel-truth") {
      if (!value(v)) return fail("--voxel-truth needs majority, all or centre");
      if (v == "majority") {
        options.voxel_truth = semmap::eval::VoxelTruth::kMajority;
      } else if (v == "all") {
        options.voxel_truth = semmap::eval::VoxelTruth::kAllPoints;
      } else if (v == "centre") {
        options.voxel_truth = semmap::eval::VoxelTruth::kCentre;
      } else {
        return fail("--voxel-truth needs majority, all or centre");
      }
    } else if (a == "--floor-distance-m") {
      if (!number(options.segmenter.support_plane.distance_m))
        return fail("--floor-distance-m needs a number");
    } else if (a == "--min-agreement") {
      if (!number(options.min_pose_agreement)) return fail("--min-agreement needs a number");
    } else if (a == "--margin-m") {
      if (!number(options.truth_margin_m)) return fail("--margin-m needs a number");
    } else if (a == "--erosion-px") {
      if (!number(x)) return fail("--erosion-px needs a number");
      options.segmenter.erosion.kernel_px = static_cast<int>(x);
    } else if (a == "--min-points") {
      if (!number(x)) return fail("--min-points needs a number");
      options.segmenter.expansion.min_points_per_voxel = static_cast<int>(x);
    } else if (a == "--contact-voxels") {
      if (!number(x)) return fail("--contact-voxels needs a number");
      options.segmenter.expansion.contact_voxels = static_cast<int>(x);
    } else if (a == "--max-frames") {
      if (!number(x) || x < 0) return fail("--max-frames needs a count");
      options.max_frames = static_cast<std::size_t>(x);
    } else if (a == "--json") {
      json = true;
    } else if (a == "--per-frame") {
      per_frame = true;
    } else {
      return fail("unknown option \"" + a + "\"\n" + kUsage);
    }
  }
  if (data.empty()) return fail("--data is required\n" + std::string(kUsage));
  auto seq = semmap::dataset::openSequence(data, masks);
  if (!seq) return fail(seq.error().message);
  auto report = semmap::eval::runExp1(*seq, options);
  if (!report) return fail(report.error().message);
  if (json) {
    std::cout << semmap::eval::toJson(*report, per_frame) << "\n";
  } else {
    std::cout << semmap::eval::toTable(*report);
  }
  return 0;
}
