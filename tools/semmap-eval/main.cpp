// semmap-eval: the paper's experiments on recorded sequences.
//   semmap-eval exp1 --data DIR [--masks DIR] [--voxel-m 0.02] [--methods a,b] [--json] ...
//   semmap-eval map --data DIR [--voxel-m 0.05] [--pose-noise-m S] [--json] ...
//   semmap-eval localize --data DIR [--all-frames] [--six-dof] [--prior-m M --prior-deg D] ...
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "semmap/dataset/replay.h"
#include "semmap/eval/exp1.h"
#include "semmap/eval/localize_eval.h"
#include "semmap/eval/map_eval.h"
#include "semmap/mapping/map_io.h"
#include "tool_args.h"

namespace {

constexpr const char* kUsage =
    "usage: semmap-eval exp1 --data DIR [options]   3D segmentation precision and recall\n"
    "       semmap-eval map --data DIR [options]    fuse a sequence, print its objects\n"
    "       semmap-eval localize --data DIR [options]  localize frames in the fused map\n"
    "       semmap-eval COMMAND --help\n";

constexpr const char* kExp1Usage =
    "usage: semmap-eval exp1 --data DIR [options]\n"
    "  --data DIR          recorded sequence in the TUM layout (rgb.txt, depth.txt, TUM3.yaml, "
    "...),\n"
    "                      scored against its truth_objects.txt or gt_ids/; or a ScanNet scene,\n"
    "                      against its aggregated instances (<scene>_vh_clean.aggregation.json,\n"
    "                      _vh_clean_2.0.010000.segs.json, _vh_clean_2.ply) when it has them;\n"
    "                      or a TUM-benchmark folder, a ROS bag or a ScanNet scene without them,\n"
    "                      against its own instance masks. The output names the truth used.\n"
    "  --format F          tum, tum-benchmark, scannet or rosbag (default: detected)\n"
    "  --instances DIR     tum-benchmark, rosbag: <stamp>.png + <stamp>.json per frame\n"
    "  --every N           every N-th frame of a tum-benchmark, scannet or rosbag recording\n"
    "  --labels L          scannet: label-filt/ holds scannet (default) or nyu40 ids\n"
    "  --masks DIR         mask folder (NNNN_mask.png + masks.json), default DIR/masks\n"
    "  --boxes DIR         box-only instances instead of the masks: NNNN_*.txt files of\n"
    "                      `x y w h score` lines (e.g. DIR/bbox_2d_yolov2)\n"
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

constexpr const char* kMapUsage =
    "usage: semmap-eval map --data DIR [options]\n"
    "  --data DIR            recorded sequence in the TUM layout, with ground-truth poses and\n"
    "                        truth_objects.txt; or a TUM-benchmark folder, a ScanNet scene or a\n"
    "                        ROS bag, fused at its own poses; a ScanNet scene's objects are\n"
    "                        compared with its aggregated instances when it has them (pose\n"
    "                        noise is the TUM layout's)\n"
    "  --format F            tum, tum-benchmark, scannet or rosbag (default: detected)\n"
    "  --instances DIR       tum-benchmark, rosbag: <stamp>.png + <stamp>.json per frame\n"
    "  --every N             every N-th frame of a tum-benchmark, scannet or rosbag recording\n"
    "  --labels L            scannet: label-filt/ holds scannet (default) or nyu40 ids\n"
    "  --masks DIR           mask folder, default DIR/masks\n"
    "  --voxel-m M           map voxel edge (default 0.05)\n"
    "  --segment-voxel-m M   3D segmentation voxel edge (default 0.02)\n"
    "  --method NAME         direct, erosion, expansion-reference, expansion (default)\n"
    "  --contact-voxels N    expansion: floor voxels within N voxels of the object join it\n"
    "  --k K                 K of equation 5 (default 0.85)\n"
    "  --samples N           N noisy poses per frame (default 10)\n"
    "  --min-probability P   cells of objects reach P (default 0.15)\n"
    "  --core-probability P  an object has a cell that reaches P (default 0.3)\n"
    "  --no-decay            seen cells without an observation keep their value\n"
    "  --diagonal            draw the noisy poses from the covariance's diagonal (the paper)\n"
    "  --noise-at-odom       put the noise between map->odom and odom->base (equation 4 as "
    "printed)\n"
    "  --pose-noise-m S      add N(0, S^2) to x and y of every ground-truth pose (m)\n"
    "  --pose-noise-rad S    add N(0, S^2) to the yaw of every ground-truth pose (rad)\n"
    "  --full-dof-noise      add the noise to z, roll and pitch too\n"
    "  --declare-sigma M,R   declare this covariance instead of the added noise's (diagonal,\n"
    "                        M for x y z, R for roll pitch yaw; 0,0 declares none)\n"
    "  --seed S              seed of the added noise (default 7)\n"
    "  --min-agreement A     skip frames whose gt_pose_agreement is below A (default 0: none)\n"
    "  --max-frames N        fuse at most N frames\n"
    "  --json                {\"objects\": [...], \"truth\": [...], ...} on stdout\n"
    "  --export FILE         also write the map: FILE.ot, .bt, .ply or .json\n";

constexpr const char* kLocalizeUsage =
    "usage: semmap-eval localize --data DIR [options]\n"
    "  --data DIR          recorded sequence in the TUM layout, with ground-truth poses\n"
    "  --masks DIR         mask folder, default DIR/masks\n"
    "  --all-frames        map from every frame and localize every frame (default: map from\n"
    "                      the first half, localize the second half)\n"
    "  --six-dof           no mounting: the sensor's pose in 6 DoF (default: a ground robot,\n"
    "                      x, y, yaw of base_footprint, the mounting from each ground-truth pose)\n"
    "  --prior-m M         give a prior off by up to M metres (uniform; default: no prior)\n"
    "  --prior-deg D       ... and up to D degrees (uniform in [-D, D])\n"
    "  --prior-exact       offsets of exactly M and D, in random directions\n"
    "  --prior-sigma-share S  declared sigma per axis = S times M and D (default 0.5)\n"
    "  --wrong-m M         an accepted answer farther off is wrong (default 0.1)\n"
    "  --wrong-deg D       ... or turned more (default 5)\n"
    "  --k K               hypotheses answered (default 3)\n"
    "  --accept S          acceptance score (default 0.55)\n"
    "  --seed S            seed of the prior offsets (default 5)\n"
    "  --icp-iterations N  ICP iterations per pass (default 40)\n"
    "  --icp-passes N      ICP passes from the coarse to the fine distance (default 3)\n"
    "  --icp-fine-m M      the last pass's correspondence distance (default 0.1)\n"
    "  --icp-convergence-m M  a pass ends when an iteration moves less (default 0.0001)\n"
    "  --icp-coarse-voxel-m M  passes before the last align one point per cube of this edge\n"
    "                      (default 0: every point)\n"
    "  --max-frames N      localize at most N frames\n"
    "  --per-frame         a row per frame\n"
    "  --json              one JSON object on stdout\n";

using semmap::tools::nextNumber;
using semmap::tools::nextValue;
using semmap::tools::parseDouble;

int fail(const std::string& message) { return semmap::tools::fail("semmap-eval", message); }

// The options every command takes: the data, its masks, how many frames, and the output.
struct CommonOptions {
  std::string data, masks;
  std::size_t max_frames = 0;  ///< 0: all
  bool json = false;
  bool per_frame = false;  ///< only where the command has a per-frame output
};

enum class Parsed { kTaken, kOther, kBad, kHelp };

// Takes args[i] (and its value) when it is one of the common options; with kBad, `error` says
// why. --per-frame is one of them only where `per_frame` allows it.
Parsed parseCommon(const std::vector<std::string>& args, std::size_t& i, bool per_frame,
                   CommonOptions& c, std::string& error) {
  const std::string& a = args[i];
  double x = 0.0;
  if (a == "--data" || a == "--masks") {
    if (!nextValue(args, i, a == "--data" ? c.data : c.masks)) {
      error = a + " needs a folder";
      return Parsed::kBad;
    }
  } else if (a == "--max-frames") {
    if (!nextNumber(args, i, x) || x < 0) {
      error = "--max-frames needs a count";
      return Parsed::kBad;
    }
    c.max_frames = static_cast<std::size_t>(x);
  } else if (a == "--json") {
    c.json = true;
  } else if (a == "--per-frame" && per_frame) {
    c.per_frame = true;
  } else if (a == "--help" || a == "-h") {
    return Parsed::kHelp;
  } else {
    return Parsed::kOther;
  }
  return Parsed::kTaken;
}

// The options of the recording formats other than the TUM layout, shared by exp1 and map.
Parsed parseRecording(const std::vector<std::string>& args, std::size_t& i,
                      semmap::recording::RecordingOptions& recording, std::string& error) {
  const std::string& a = args[i];
  std::string v;
  double x = 0.0;
  if (a == "--format") {
    if (!nextValue(args, i, v)) {
      error = "--format needs a name";
      return Parsed::kBad;
    }
    auto f = semmap::recording::parseFormat(v);
    if (!f) {
      error = f.error().message;
      return Parsed::kBad;
    }
    recording.format = *f;
  } else if (a == "--instances") {
    if (!nextValue(args, i, recording.instances_dir)) {
      error = "--instances needs a folder";
      return Parsed::kBad;
    }
  } else if (a == "--every") {
    if (!nextNumber(args, i, x) || x < 1 || x != std::floor(x)) {
      error = "--every needs a count >= 1";
      return Parsed::kBad;
    }
    recording.every = static_cast<std::size_t>(x);
  } else if (a == "--labels") {
    if (!nextValue(args, i, v) || (v != "nyu40" && v != "scannet")) {
      error = "--labels needs scannet or nyu40";
      return Parsed::kBad;
    }
    recording.nyu40_labels = v == "nyu40";
  } else {
    return Parsed::kOther;
  }
  return Parsed::kTaken;
}

// Takes args[i] when it is one of the options the commands share (the recording's too where
// `recording` is given). Answers whether the loop goes on (kTaken) or reads the command's own
// option (kOther); otherwise `code` is the command's exit code (help printed, or a bad value).
Parsed takeShared(const std::vector<std::string>& args, std::size_t& i, bool per_frame,
                  const char* usage, CommonOptions& common,
                  semmap::recording::RecordingOptions* recording, int& code) {
  std::string error;
  Parsed parsed = parseCommon(args, i, per_frame, common, error);
  if (parsed == Parsed::kOther && recording != nullptr) {
    parsed = parseRecording(args, i, *recording, error);
  }
  if (parsed == Parsed::kHelp) {
    std::cout << usage;
    code = 0;
  } else if (parsed == Parsed::kBad) {
    code = fail(error);
  }
  return parsed;
}

int runExp1(const std::vector<std::string>& args) {
  semmap::eval::Exp1Options options;
  CommonOptions common;
  semmap::recording::RecordingOptions recording;
  for (std::size_t i = 1; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&](std::string& out) { return nextValue(args, i, out); };
    int code = 0;
    const Parsed parsed = takeShared(args, i, true, kExp1Usage, common, &recording, code);
    if (parsed == Parsed::kTaken) continue;
    if (parsed != Parsed::kOther) return code;
    auto number = [&](double& out) { return nextNumber(args, i, out); };
    double x = 0.0;
    std::string v;
    if (a == "--boxes") {
      if (!value(options.boxes_dir)) return fail("--boxes needs a folder");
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
    } else {
      return fail("unknown option \"" + a + "\"\n" + kExp1Usage);
    }
  }
  if (common.data.empty()) return fail("--data is required\n" + std::string(kExp1Usage));
  options.max_frames = common.max_frames;
  auto format = semmap::recording::formatOf(common.data, recording);
  if (!format) return fail(format.error().message);
  if (*format != semmap::recording::RecordingFormat::kTum) {
    if (!common.masks.empty()) return fail("--masks is the TUM layout's; give --instances DIR");
    // The recording's boxes are read by the recording, by frame position.
    recording.boxes_dir = options.boxes_dir;
    options.boxes_dir.clear();
  }
  auto report = semmap::eval::runExp1(common.data, recording, options, common.masks);
  if (!report) return fail(report.error().message);
  if (common.json) {
    std::cout << semmap::eval::toJson(*report, common.per_frame) << "\n";
  } else {
    std::cout << semmap::eval::toTable(*report);
  }
  return 0;
}

int runMap(const std::vector<std::string>& args) {
  semmap::eval::MapEvalOptions options;
  CommonOptions common;
  std::string export_path;
  semmap::recording::RecordingOptions recording;
  for (std::size_t i = 1; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&](std::string& out) { return nextValue(args, i, out); };
    int code = 0;
    const Parsed parsed = takeShared(args, i, false, kMapUsage, common, &recording, code);
    if (parsed == Parsed::kTaken) continue;
    if (parsed != Parsed::kOther) return code;
    auto number = [&](double& out) { return nextNumber(args, i, out); };
    double x = 0.0;
    std::string v;
    semmap::SessionConfig& c = options.session;
    if (a == "--voxel-m") {
      if (!number(c.fusion.voxel_m)) return fail("--voxel-m needs a number");
    } else if (a == "--segment-voxel-m") {
      if (!number(c.segmenter.voxel_m)) return fail("--segment-voxel-m needs a number");
    } else if (a == "--method") {
      if (!value(c.method)) return fail("--method needs a name");
    } else if (a == "--contact-voxels") {
      if (!number(x)) return fail("--contact-voxels needs a number");
      c.segmenter.expansion.contact_voxels = static_cast<int>(x);
    } else if (a == "--k") {
      if (!number(c.fusion.k)) return fail("--k needs a number");
    } else if (a == "--samples") {
      if (!number(x)) return fail("--samples needs a count");
      c.samples = static_cast<int>(x);
    } else if (a == "--min-probability") {
      if (!number(c.fusion.min_probability)) return fail("--min-probability needs a number");
    } else if (a == "--core-probability") {
      if (!number(c.fusion.core_probability)) return fail("--core-probability needs a number");
    } else if (a == "--no-decay") {
      c.fusion.decay = false;
    } else if (a == "--diagonal") {
      c.noise_model = semmap::NoiseModel::kDiagonal;
    } else if (a == "--noise-at-odom") {
      c.noise_at = semmap::NoiseAt::kOdomFrame;
    } else if (a == "--pose-noise-m") {
      if (!number(options.pose_noise_m)) return fail("--pose-noise-m needs a number");
    } else if (a == "--pose-noise-rad") {
      if (!number(options.pose_noise_rad)) return fail("--pose-noise-rad needs a number");
    } else if (a == "--full-dof-noise") {
      options.full_dof_noise = true;
    } else if (a == "--declare-sigma") {
      double m = 0.0, r = 0.0;
      if (!value(v)) return fail("--declare-sigma needs M,R");
      const auto comma = v.find(',');
      if (comma == std::string::npos || !parseDouble(v.substr(0, comma), m) ||
          !parseDouble(v.substr(comma + 1), r)) {
        return fail("--declare-sigma needs M,R");
      }
      semmap::Covariance6d cov = semmap::Covariance6d::Zero();
      cov.diagonal() << m * m, m * m, m * m, r * r, r * r, r * r;
      options.declared_covariance = cov;
    } else if (a == "--seed") {
      if (!number(x) || x < 0) return fail("--seed needs a number");
      options.noise_seed = static_cast<std::uint64_t>(x);
    } else if (a == "--min-agreement") {
      if (!number(options.min_pose_agreement)) return fail("--min-agreement needs a number");
    } else if (a == "--export") {
      if (!value(export_path)) return fail("--export needs a file name");
    } else {
      return fail("unknown option \"" + a + "\"\n" + kMapUsage);
    }
  }
  if (common.data.empty()) return fail("--data is required\n" + std::string(kMapUsage));
  options.max_frames = common.max_frames;
  if (options.pose_noise_m < 0 || options.pose_noise_rad < 0) {
    return fail("pose noise must not be negative");
  }
  if (!common.masks.empty() && recording.format &&
      *recording.format != semmap::recording::RecordingFormat::kTum) {
    return fail("--masks is the TUM layout's; give --instances DIR");
  }
  auto report = semmap::eval::runMapEval(common.data, recording, options, common.masks);
  if (!report) return fail(report.error().message);
  if (!export_path.empty()) {
    const semmap::SemanticMap& map = report->session->map();
    const std::string ext = std::filesystem::path(export_path).extension().string();
    semmap::ExportResult out;
    if (ext == ".ot") {
      out = semmap::exportColorOcTree(map);
    } else if (ext == ".bt") {
      out = semmap::exportBinaryOcTree(map);
    } else if (ext == ".ply") {
      out = semmap::exportPly(map);
    } else if (ext == ".json") {
      out = semmap::exportJson(map);
    } else {
      return fail("--export: the file must end in .ot, .bt, .ply or .json");
    }
    std::ofstream file(export_path, std::ios::binary);
    if (!(file << out.bytes)) return fail("cannot write " + export_path);
    std::cerr << "semmap-eval: wrote " << out.cells << " cells to " << export_path << "\n";
  }
  std::cout << (common.json ? semmap::eval::toJson(*report) + "\n"
                            : semmap::eval::toTable(*report));
  return 0;
}

int runLocalize(const std::vector<std::string>& args) {
  semmap::eval::LocalizeEvalOptions options;
  CommonOptions common;
  bool prior_m = false, prior_deg = false;
  for (std::size_t i = 1; i < args.size(); ++i) {
    const std::string& a = args[i];
    int code = 0;
    const Parsed parsed = takeShared(args, i, true, kLocalizeUsage, common, nullptr, code);
    if (parsed == Parsed::kTaken) continue;
    if (parsed != Parsed::kOther) return code;
    auto number = [&](double& out) { return nextNumber(args, i, out); };
    double x = 0.0;
    if (a == "--all-frames") {
      options.first_half = false;
    } else if (a == "--six-dof") {
      options.planar = false;
    } else if (a == "--prior-m") {
      if (!number(options.prior_m) || options.prior_m < 0) return fail("--prior-m needs metres");
      prior_m = true;
    } else if (a == "--prior-deg") {
      if (!number(options.prior_deg) || options.prior_deg < 0) {
        return fail("--prior-deg needs degrees");
      }
      prior_deg = true;
    } else if (a == "--prior-exact") {
      options.prior_exact = true;
    } else if (a == "--prior-sigma-share") {
      if (!number(options.prior_sigma_share) || options.prior_sigma_share <= 0) {
        return fail("--prior-sigma-share needs a positive number");
      }
    } else if (a == "--wrong-m") {
      if (!number(options.wrong_m)) return fail("--wrong-m needs metres");
    } else if (a == "--wrong-deg") {
      if (!number(options.wrong_deg)) return fail("--wrong-deg needs degrees");
    } else if (a == "--k") {
      if (!number(x)) return fail("--k needs a count");
      options.localize.max_hypotheses = static_cast<int>(x);
    } else if (a == "--accept") {
      if (!number(options.localize.accept_score)) return fail("--accept needs a score");
    } else if (a == "--icp-iterations") {
      if (!number(x) || x < 1) return fail("--icp-iterations needs a count");
      options.localize.refine.iterations = static_cast<int>(x);
    } else if (a == "--icp-passes") {
      if (!number(x) || x < 1) return fail("--icp-passes needs a count");
      options.localize.refine.passes = static_cast<int>(x);
    } else if (a == "--icp-fine-m") {
      if (!number(options.localize.refine.fine_distance_m))
        return fail("--icp-fine-m needs metres");
    } else if (a == "--icp-convergence-m") {
      if (!number(options.localize.refine.convergence_m))
        return fail("--icp-convergence-m needs metres");
    } else if (a == "--icp-coarse-voxel-m") {
      if (!number(options.localize.refine.coarse_voxel_m))
        return fail("--icp-coarse-voxel-m needs metres");
    } else if (a == "--seed") {
      if (!number(x) || x < 0) return fail("--seed needs a number");
      options.seed = static_cast<std::uint64_t>(x);
    } else {
      return fail("unknown option \"" + a + "\"\n" + kLocalizeUsage);
    }
  }
  if (common.data.empty()) return fail("--data is required\n" + std::string(kLocalizeUsage));
  options.max_frames = common.max_frames;
  if (prior_m != prior_deg) return fail("--prior-m and --prior-deg go together");
  options.with_prior = prior_m;
  if (semmap::Status s = semmap::validate(options.localize); !s.ok())
    return fail(s.error().message);
  auto seq = semmap::dataset::openSequence(common.data, common.masks);
  if (!seq) return fail(seq.error().message);
  auto report = semmap::eval::runLocalizeEval(*seq, options);
  if (!report) return fail(report.error().message);
  std::cout << (common.json ? semmap::eval::toJson(*report) + "\n"
                            : semmap::eval::toTable(*report, common.per_frame));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return semmap::tools::dispatch(argc, argv, "semmap-eval", kUsage,
                                 {{"exp1", runExp1}, {"map", runMap}, {"localize", runLocalize}});
}
