#include "semmap/eval/map_eval.h"

#include <cmath>
#include <iomanip>
#include <limits>
#include <random>
#include <sstream>

#include <nlohmann/json.hpp>

#include "semmap/dataset/replay.h"
#include "semmap/geometry/transform.h"

namespace semmap::eval {
namespace {

using nlohmann::json;

json vec(const Eigen::Vector3f& v) { return json::array({v.x(), v.y(), v.z()}); }

// Adds one frame's stage times to the report's sums.
void addTimes(MapEvalReport& report, const StageTimes& times) {
  ++report.frames;
  report.segmentation_ms_mean += times.segmentation_ms;
  report.fusion_ms_mean += times.fusion_ms;
  report.objects_ms_mean += times.objects_ms;
}

// Turns the sums into means and takes the finished map's objects and size.
void finish(MapEvalReport& report, const MappingSession& session) {
  if (report.frames > 0) {
    report.segmentation_ms_mean /= static_cast<double>(report.frames);
    report.fusion_ms_mean /= static_cast<double>(report.frames);
    report.objects_ms_mean /= static_cast<double>(report.frames);
  }
  report.objects = session.objects().objects();
  report.cells = session.map().size();
  report.memory_bytes = session.map().memoryBytes();
}

}  // namespace

SessionConfig MapEvalOptions::defaultSession() {
  SessionConfig c;
  c.fusion.voxel_m = 0.05;
  c.samples = 10;
  return c;
}

Aabb alignedBox(const dataset::GtBox& box) {
  Aabb out;
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(box.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  for (int corner = 0; corner < 8; ++corner) {
    const Eigen::Vector3d h((corner & 1) ? box.half_extents_m.x() : -box.half_extents_m.x(),
                            (corner & 2) ? box.half_extents_m.y() : -box.half_extents_m.y(),
                            (corner & 4) ? box.half_extents_m.z() : -box.half_extents_m.z());
    out.extend((box.centre_W + R * h).cast<float>());
  }
  return out;
}

Result<MapEvalReport> runMapEval(const dataset::Sequence& sequence, const MapEvalOptions& options) {
  auto session = MappingSession::create(options.session);
  if (!session.ok()) return session.error();
  MappingSession& s = **session;
  const FrameNames& names = options.session.frames;
  if (Status st = s.setStatic(names.map, names.odom, Eigen::Isometry3d::Identity()); !st.ok()) {
    return st.error();
  }
  if (Status st = s.setStatic(names.base_footprint, names.base_link, Eigen::Isometry3d::Identity());
      !st.ok()) {
    return st.error();
  }

  // The noise added to each pose, and the covariance declared for it.
  Covariance6d added = Covariance6d::Zero();
  const double vm = options.pose_noise_m * options.pose_noise_m;
  const double vr = options.pose_noise_rad * options.pose_noise_rad;
  added(0, 0) = added(1, 1) = vm;
  added(5, 5) = vr;
  if (options.full_dof_noise) {
    added(2, 2) = vm;
    added(3, 3) = added(4, 4) = vr;
  }
  auto noise = PoseNoiseSampler::create(added, NoiseModel::kFull);
  if (!noise.ok()) return noise.error();
  const Covariance6d declared = options.declared_covariance.value_or(added);
  std::mt19937_64 rng(options.noise_seed);

  MapEvalReport report;
  report.data_dir = sequence.dir;
  const std::size_t n = options.max_frames > 0
                            ? std::min(options.max_frames, sequence.frames.size())
                            : sequence.frames.size();
  for (std::size_t i = 0; i < n; ++i) {
    const dataset::SequenceFrame& f = sequence.frames[i];
    if (!f.T_world_camera) {
      return makeError(ErrorCode::kInvalidArgument,
                       "frame " + std::to_string(f.index) + " has no ground-truth pose");
    }
    if (f.gt_pose_agreement && *f.gt_pose_agreement < options.min_pose_agreement) {
      ++report.frames_skipped;
      continue;
    }
    auto loaded = dataset::loadFrame(sequence, i);
    if (!loaded.ok()) return loaded.error();
    auto [T_map_base, T_base_sensor] = splitCameraPose(*f.T_world_camera);
    if (!noise->exact()) {
      const Vector6d d = noise->draw(rng);
      // The perturbation of NoiseAt::kRobotPose: translation in map axes, rotation about the
      // robot's position, so the declared covariance describes it exactly.
      Eigen::Isometry3d noisy = Eigen::Isometry3d::Identity();
      noisy.linear() = perturbationTransform(d).linear() * T_map_base.linear();
      noisy.translation() = T_map_base.translation() + d.head<3>();
      T_map_base = noisy;
    }
    FrameInput in;
    in.stamp = 0.1 * static_cast<double>(f.index);
    in.cloud = std::move(loaded->cloud);
    in.mask = std::move(loaded->mask);
    in.intrinsics = sequence.intrinsics;
    in.intrinsics->width = in.cloud.width;
    in.intrinsics->height = in.cloud.height;
    in.transforms = {{names.odom, names.base_footprint, T_map_base, false},
                     {names.base_link, names.sensor, T_base_sensor, false}};
    in.covariance = declared;
    auto r = s.ingest(in);
    if (!r.ok()) {
      return makeError(r.error().code,
                       "frame " + std::to_string(f.index) + ": " + r.error().message);
    }
    addTimes(report, r->times);
  }
  finish(report, s);
  report.session = std::move(*session);

  // Boxes are listed in the order of the instances when the sequence names one per box.
  const bool named = sequence.instances.size() == sequence.gt_boxes.size();
  std::vector<Aabb> boxes;
  std::vector<std::string> classes;
  for (std::size_t b = 0; b < sequence.gt_boxes.size(); ++b) {
    boxes.push_back(alignedBox(sequence.gt_boxes[b]));
    classes.push_back(named ? normalizeClassName(sequence.instances[b].class_name) : "");
  }
  if (!boxes.empty()) report.truth_source = sequence.dir + "/truth_objects.txt";
  report.truth = matchTruth(report.objects, boxes, classes);
  return report;
}

std::vector<TruthMatch> matchTruth(const std::vector<SemanticObject>& objects,
                                   const std::vector<Aabb>& boxes,
                                   const std::vector<std::string>& classes) {
  std::vector<TruthMatch> out;
  for (std::size_t b = 0; b < boxes.size(); ++b) {
    TruthMatch m;
    m.truth_index = b;
    m.class_name = b < classes.size() ? classes[b] : "";
    const Aabb& truth = boxes[b];
    const Eigen::Vector3f centre = 0.5f * (truth.min + truth.max);
    double best = std::numeric_limits<double>::infinity();
    for (const SemanticObject& o : objects) {
      if (!m.class_name.empty() && o.class_name != m.class_name) continue;
      const double d = (0.5f * (o.box.min + o.box.max) - centre).cast<double>().norm();
      if (d < best) {
        best = d;
        m.object = o.id;
        m.centre_error_m = d;
        m.max_side_error_m = std::max((o.box.min - truth.min).cwiseAbs().maxCoeff(),
                                      (o.box.max - truth.max).cwiseAbs().maxCoeff());
      }
    }
    out.push_back(m);
  }
  return out;
}

Result<MapEvalReport> runMapEval(recording::Recording& rec, const MapEvalOptions& options,
                                 const ScanNetTruth* scannet) {
  const recording::RecordingInfo& info = rec.info();
  SessionConfig config = options.session;
  config.frames = info.frame_names;
  auto session = MappingSession::create(config);
  if (!session) return session.error();
  recording::DeclaredNoise noise;
  if (options.declared_covariance) {
    noise.sigma_m = std::sqrt((*options.declared_covariance)(0, 0));
    noise.sigma_rad = std::sqrt((*options.declared_covariance)(3, 3));
  }
  MapEvalReport report;
  report.data_dir = info.path;
  report.frames_skipped = info.skipped_no_pose + info.skipped_no_depth;
  for (;;) {
    if (options.max_frames > 0 && report.frames >= options.max_frames) break;
    auto frame = rec.next();
    if (!frame) return frame.error();
    if (!*frame) break;
    auto input = dataset::frameInput(**frame, noise);
    if (!input) return input.error();
    auto r = (*session)->ingest(*input);
    if (!r) return makeError(r.error().code, (*frame)->source + ": " + r.error().message);
    addTimes(report, r->times);
  }
  finish(report, **session);
  report.session = std::move(*session);
  if (scannet != nullptr) {
    std::vector<Aabb> boxes;
    std::vector<std::string> classes;
    for (const ScanNetInstance& inst : scannet->instances) {
      boxes.push_back(inst.box);
      classes.push_back(inst.class_name);
    }
    report.truth = matchTruth(report.objects, boxes, classes);
    for (std::size_t k = 0; k < report.truth.size(); ++k) {
      report.truth[k].instance_id = scannet->instances[k].instance_id;
    }
    report.truth_source = scannet->aggregation_file;
  }
  return report;
}

Result<MapEvalReport> runMapEval(const std::string& path, recording::RecordingOptions recording,
                                 const MapEvalOptions& options, const std::string& masks_dir) {
  auto format = recording::formatOf(path, recording);
  if (!format) return format.error();
  if (*format == recording::RecordingFormat::kTum) {
    auto seq = dataset::openSequence(path, masks_dir);
    if (!seq) return seq.error();
    return runMapEval(*seq, options);
  }
  if (options.pose_noise_m > 0 || options.pose_noise_rad > 0) {
    return makeError(ErrorCode::kInvalidArgument,
                     "pose noise (--pose-noise-m/-rad) is added for the TUM layout only");
  }
  std::optional<ScanNetTruth> scannet;
  if (*format == recording::RecordingFormat::kScanNet) {
    auto t = readScanNetTruth(path, recording.nyu40_labels);
    if (!t) return t.error();
    scannet = std::move(*t);
  }
  recording.allow_empty = recording.allow_empty || !recording.instances_dir.empty();
  auto rec = recording::openRecording(path, recording);
  if (!rec) return rec.error();
  return runMapEval(**rec, options, scannet ? &*scannet : nullptr);
}

std::string toJson(const MapEvalReport& report) {
  json objects = json::array();
  for (const SemanticObject& o : report.objects) {
    objects.push_back({{"id", o.id},
                       {"class", o.class_name},
                       {"centroid", vec(o.centroid)},
                       {"min", vec(o.box.min)},
                       {"max", vec(o.box.max)},
                       {"confidence", o.confidence},
                       {"observations", o.observations},
                       {"voxels", o.voxels}});
  }
  json truth = json::array();
  for (const TruthMatch& m : report.truth) {
    json t = {{"index", m.truth_index}, {"class", m.class_name}};
    if (m.instance_id != 0) t["instance"] = m.instance_id;
    if (m.object) {
      t["object"] = *m.object;
      t["centre_error_m"] = m.centre_error_m;
      t["max_side_error_m"] = m.max_side_error_m;
    } else {
      t["object"] = nullptr;
    }
    truth.push_back(t);
  }
  return json{{"data", report.data_dir},
              {"frames", report.frames},
              {"frames_skipped", report.frames_skipped},
              {"cells", report.cells},
              {"memory_bytes", report.memory_bytes},
              {"ms_per_frame",
               {{"segmentation", report.segmentation_ms_mean},
                {"fusion", report.fusion_ms_mean},
                {"objects", report.objects_ms_mean}}},
              {"objects", objects},
              {"truth_source", report.truth_source},
              {"truth", truth}}
      .dump(2);
}

std::string toTable(const MapEvalReport& report) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(3);
  out << report.frames << " frames fused (" << report.frames_skipped << " skipped), "
      << report.cells << " cells, " << report.memory_bytes / 1024 << " KiB; ms per frame: "
      << "segmentation " << report.segmentation_ms_mean << ", fusion " << report.fusion_ms_mean
      << ", objects " << report.objects_ms_mean << "\n\n";
  out << "| id | class | centroid | min | max | confidence | observations | voxels |\n"
         "| --- | --- | --- | --- | --- | --- | --- | --- |\n";
  auto v = [](const Eigen::Vector3f& p) {
    std::ostringstream s;
    s << std::fixed << std::setprecision(3) << p.x() << ", " << p.y() << ", " << p.z();
    return s.str();
  };
  for (const SemanticObject& o : report.objects) {
    out << "| " << o.id << " | " << o.class_name << " | " << v(o.centroid) << " | " << v(o.box.min)
        << " | " << v(o.box.max) << " | " << o.confidence << " | " << o.observations << " | "
        << o.voxels << " |\n";
  }
  if (!report.truth.empty()) {
    out << "\ntruth: " << report.truth_source << "\n";
    out << "\n| truth | class | object | centre error (m) | largest side error (m) |\n"
           "| --- | --- | --- | --- | --- |\n";
    for (const TruthMatch& m : report.truth) {
      out << "| " << m.truth_index << " | " << m.class_name << " | ";
      if (m.object) {
        out << *m.object << " | " << m.centre_error_m << " | " << m.max_side_error_m << " |\n";
      } else {
        out << "none | | |\n";
      }
    }
  }
  return out.str();
}

}  // namespace semmap::eval
