#include "semmap/eval/exp1.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <functional>
#include <limits>
#include <map>
#include <sstream>
#include <unordered_map>
#include <unordered_set>

#include <nlohmann/json.hpp>

#include "semmap/dataset/replay.h"

namespace semmap::eval {

namespace {

// A voxel of one instance on the world grid.
using InstanceVoxel = std::pair<std::uint32_t, std::uint64_t>;
struct InstanceVoxelHash {
  std::size_t operator()(const InstanceVoxel& v) const noexcept {
    return std::hash<std::uint64_t>{}(v.second * 31 + v.first);
  }
};
using VoxelSet = std::unordered_set<InstanceVoxel, InstanceVoxelHash>;

// The ground-truth boxes of the instances: by instance id, or one box for every instance.
struct BoxTruth {
  std::map<std::uint32_t, dataset::GtBox> by_id;
  std::optional<dataset::GtBox> every;

  bool empty() const { return by_id.empty() && !every; }
  const dataset::GtBox* boxOf(std::uint32_t id) const {
    if (every) return &*every;
    const auto it = by_id.find(id);
    return it == by_id.end() ? nullptr : &it->second;
  }
};

// The TUM layout's boxes: the box on the same line of truth_objects.txt as the instance's place
// in masks.json (a single box serves every instance).
BoxTruth sequenceBoxes(const dataset::Sequence& seq) {
  BoxTruth out;
  if (seq.gt_boxes.size() == 1) {
    out.every = seq.gt_boxes[0];
    return out;
  }
  for (std::size_t k = 0; k < seq.instances.size() && k < seq.gt_boxes.size(); ++k) {
    out.by_id.emplace(seq.instances[k].id, seq.gt_boxes[k]);  // the first of an id counts
  }
  return out;
}

// Truth of one point of instance `id`: per-pixel labels when the frame has them, else the
// instance's box. Instances without a box are never true.
struct Truth {
  const BoxTruth& boxes;
  const std::vector<std::uint32_t>& gt_ids;
  double margin_m;

  bool operator()(std::uint32_t id, std::int32_t pixel, const Eigen::Vector3d& p_W) const {
    if (!gt_ids.empty() && pixel >= 0) return gt_ids[static_cast<std::size_t>(pixel)] == id;
    const dataset::GtBox* box = boxes.boxOf(id);
    return box != nullptr && box->contains(p_W, margin_m);
  }
};

// Voxelizes a frame's kept points in the world; returns all voxels and the true ones. A voxel is
// true when at least half of its points are.
void scoreFrame(const FrameSegmentation& seg, const Eigen::Isometry3d& T_W_C, const Truth& truth,
                VoxelTruth rule, float voxel_m, VoxelSet& all, VoxelSet& true_voxels) {
  for (std::size_t k = 0; k < seg.detections.size(); ++k) {
    const Detection3D& det = seg.detections[k];
    std::unordered_map<std::uint64_t, std::pair<int, int>> votes;  // key -> (true, total)
    for (std::size_t j = 0; j < det.points_C.size(); ++j) {
      const Eigen::Vector3d p_W = T_W_C * det.points_C[j].cast<double>();
      const std::uint64_t key = packVoxelKey(voxelKeyOf(p_W.cast<float>(), voxel_m));
      auto& v = votes[key];
      v.first += truth(det.instance.id, det.pixels[j], p_W) ? 1 : 0;
      v.second += 1;
    }
    for (const auto& [key, v] : votes) {
      all.insert({det.instance.id, key});
      bool is_true = false;
      switch (rule) {
        case VoxelTruth::kMajority:
          is_true = 2 * v.first >= v.second;
          break;
        case VoxelTruth::kAllPoints:
          is_true = v.first == v.second;
          break;
        case VoxelTruth::kCentre:
          is_true =
              truth(det.instance.id, -1, voxelCentre(unpackVoxelKey(key), voxel_m).cast<double>());
          break;
      }
      if (is_true) true_voxels.insert({det.instance.id, key});
    }
  }
}

}  // namespace

namespace {

// A frame to score: its decoded images, its labels when it has any, and its camera pose.
struct ScoredFrame {
  int index = 0;
  dataset::LoadedFrame data;
  Eigen::Isometry3d T_W_C = Eigen::Isometry3d::Identity();
};

// The next frame that passes the source's filters (each one it passes over counted in
// `skipped`), or nullopt after the last.
using NextFrame = std::function<Result<std::optional<ScoredFrame>>(std::size_t& skipped)>;

// The experiment's frame loop, whatever the frames come from: every method on every frame,
// scored against per-pixel labels where the frame has them, else against `boxes`.
Result<Exp1Report> scoreFrames(const NextFrame& next, const BoxTruth& boxes,
                               const Exp1Options& options, Exp1Report report) {
  if (options.methods.empty())
    return makeError(ErrorCode::kInvalidArgument, "no method to evaluate");

  // Every method, plus direct for the recall reference.
  std::vector<std::string> names = options.methods;
  if (std::find(names.begin(), names.end(), "direct") == names.end())
    names.insert(names.begin(), "direct");
  SegmenterOptions base = options.segmenter;
  base.voxel_m = options.voxel_m;
  base.support_plane.mode = SupportPlaneOptions::Mode::kOff;
  std::map<std::string, std::unique_ptr<Segmenter>> segmenters;
  for (const auto& n : names) {
    // Only `expansion` removes the floor; the baselines and the reference stay the paper's.
    SegmenterOptions o = base;
    if (n == "expansion" && options.floor == FloorSource::kPose) {
      o.support_plane.mode = SupportPlaneOptions::Mode::kGiven;  // the plane comes per frame
    } else if (n == "expansion" && options.floor == FloorSource::kRansac) {
      o.support_plane.mode = SupportPlaneOptions::Mode::kRansac;
    }
    auto s = createSegmenter(n, o);
    if (!s) return s.error();
    segmenters[n] = std::move(*s);
  }

  report.voxel_m = options.voxel_m;
  std::map<std::string, MethodScore> scores;
  std::map<std::string, std::size_t> shared_true;
  std::map<std::string, std::size_t> gt_hits;
  std::size_t direct_true_total = 0;
  std::size_t gt_total = 0;
  bool labels = false;
  const ClassRegistry classes;
  const float vm = static_cast<float>(options.voxel_m);

  for (;;) {
    if (options.max_frames > 0 && report.frames_used >= options.max_frames) break;
    auto next_frame = next(report.frames_skipped);
    if (!next_frame) return next_frame.error();
    if (!*next_frame) break;
    ScoredFrame& sf = **next_frame;
    dataset::LoadedFrame* frame = &sf.data;
    if (frame->gt_ids.empty() && boxes.empty()) {  // nothing to score this frame against
      ++report.frames_skipped;
      continue;
    }
    labels = labels || !frame->gt_ids.empty();
    const Truth truth{boxes, frame->gt_ids, options.truth_margin_m};
    const Eigen::Isometry3d& T_W_C = sf.T_W_C;
    ++report.frames_used;

    VoxelSet direct_true;
    std::map<std::string, VoxelSet> method_true;
    for (const auto& n : names) {
      const Segmenter& s = *segmenters[n];
      const auto t0 = std::chrono::steady_clock::now();
      auto seg = segmentFrame(s, frame->cloud, frame->mask, classes, floorPlaneInCamera(T_W_C));
      const auto t1 = std::chrono::steady_clock::now();
      if (!seg) return seg.error();
      VoxelSet all, tv;
      scoreFrame(*seg, T_W_C, truth, options.voxel_truth, vm, all, tv);
      FrameScore fs;
      fs.frame = sf.index;
      fs.voxels = all.size();
      fs.true_voxels = tv.size();
      fs.ms = std::chrono::duration<double, std::milli>(t1 - t0).count();
      for (const auto& d : seg->detections) fs.dropped += d.dropped() ? 1 : 0;
      auto& ms = scores[n];
      ms.method = n;
      ms.frames.push_back(fs);
      if (n == "direct") direct_true = tv;
      method_true[n] = std::move(tv);
    }
    direct_true_total += direct_true.size();
    for (const auto& [n, tv] : method_true) {
      std::size_t shared = 0;
      for (const auto& v : tv) shared += direct_true.count(v);
      shared_true[n] += shared;
    }
    if (!frame->gt_ids.empty()) {
      // Every visible voxel of each listed instance, from the exact labels.
      VoxelSet gt;
      for (std::size_t p = 0; p < frame->gt_ids.size(); ++p) {
        const std::uint32_t id = frame->gt_ids[p];
        if (id == 0 || !frame->cloud.validAt(p)) continue;
        const Eigen::Vector3d p_W = T_W_C * frame->cloud.points_C[p].cast<double>();
        gt.insert({id, packVoxelKey(voxelKeyOf(p_W.cast<float>(), vm))});
      }
      gt_total += gt.size();
      for (const auto& [n, tv] : method_true) {
        std::size_t hit = 0;
        for (const auto& v : tv) hit += gt.count(v);
        gt_hits[n] += hit;
      }
    }
  }
  if (report.frames_used == 0) {
    return makeError(ErrorCode::kInvalidArgument, "no frame of the sequence passed the filters");
  }
  if (report.truth.empty()) report.truth = labels ? "labels" : "boxes";

  for (const auto& n : options.methods) {
    MethodScore ms = scores[n];
    std::size_t voxels = 0, true_voxels = 0;
    double ms_sum = 0.0;
    ms.ms_min = std::numeric_limits<double>::infinity();
    for (const auto& fs : ms.frames) {
      voxels += fs.voxels;
      true_voxels += fs.true_voxels;
      ms_sum += fs.ms;
      ms.ms_max = std::max(ms.ms_max, fs.ms);
      ms.ms_min = std::min(ms.ms_min, fs.ms);
    }
    const double frames = static_cast<double>(ms.frames.size());
    ms.voxels_total = voxels;
    ms.voxels_mean = static_cast<double>(voxels) / frames;
    ms.ms_mean = ms_sum / frames;
    ms.precision =
        voxels > 0 ? static_cast<double>(true_voxels) / static_cast<double>(voxels) : 0.0;
    ms.recall = direct_true_total > 0
                    ? static_cast<double>(shared_true[n]) / static_cast<double>(direct_true_total)
                    : 0.0;
    if (labels && gt_total > 0)
      ms.recall_gt = static_cast<double>(gt_hits[n]) / static_cast<double>(gt_total);
    report.methods.push_back(std::move(ms));
  }
  return report;
}

// The pose of `to` in `from` along the frame's edges (each edge's parent to its child), walked
// from `to` up to `from`: in a tree each frame has one parent.
Result<Eigen::Isometry3d> chainPose(const std::vector<FrameEdge>& edges, const std::string& from,
                                    const std::string& to) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  std::string at = to;
  for (std::size_t step = 0; step <= edges.size() && at != from; ++step) {
    const auto e =
        std::find_if(edges.begin(), edges.end(), [&](const FrameEdge& x) { return x.child == at; });
    if (e == edges.end()) break;
    T = e->T_parent_child * T;
    at = e->parent;
  }
  if (at != from) {
    return makeError(ErrorCode::kInvalidArgument,
                     "the frame's transforms do not chain " + from + " to " + to);
  }
  return T;
}

}  // namespace

Result<Exp1Report> runExp1(const dataset::Sequence& seq, const Exp1Options& options) {
  if (seq.gt_boxes.empty()) {
    bool any_labels = false;
    for (const auto& f : seq.frames) any_labels = any_labels || !f.gt_ids_path.empty();
    if (!any_labels) {
      return makeError(
          ErrorCode::kInvalidArgument,
          "the sequence has neither truth_objects.txt nor gt_ids/: nothing to score against");
    }
  }
  Exp1Report report;
  report.format = "tum";
  report.data_dir = seq.dir;
  report.masks_dir = seq.masks_dir;
  report.boxes_dir = options.boxes_dir;
  const BoxTruth boxes = sequenceBoxes(seq);
  std::size_t i = 0;
  const NextFrame next = [&](std::size_t& skipped) -> Result<std::optional<ScoredFrame>> {
    for (; i < seq.frames.size(); ++i) {
      const dataset::SequenceFrame& f = seq.frames[i];
      if (!f.T_world_camera || f.mask_path.empty() ||
          (f.gt_pose_agreement && *f.gt_pose_agreement < options.min_pose_agreement)) {
        ++skipped;
        continue;
      }
      auto frame = dataset::loadFrame(seq, i);
      if (!frame) return frame.error();
      if (!options.boxes_dir.empty()) {
        auto detected = dataset::readFrameBoxes(options.boxes_dir, f.index);
        if (!detected) return detected.error();
        const InstanceInfo first =
            seq.instances.empty() ? InstanceInfo{1, "object", 1.0f} : seq.instances.front();
        frame->mask = dataset::boxInstances(*detected, first.class_name, first.id,
                                            frame->cloud.width, frame->cloud.height);
      }
      ScoredFrame out{f.index, std::move(*frame), *f.T_world_camera};
      ++i;
      return std::optional<ScoredFrame>(std::move(out));
    }
    return std::optional<ScoredFrame>();
  };
  return scoreFrames(next, boxes, options, std::move(report));
}

Result<Exp1Report> runExp1(recording::Recording& rec, const Exp1Options& options,
                           const ScanNetTruth* scannet) {
  const recording::RecordingInfo& info = rec.info();
  Exp1Report report;
  report.format = recording::formatName(info.format);
  report.data_dir = info.path;
  report.frames_skipped = info.skipped_no_pose + info.skipped_no_depth;
  BoxTruth boxes;
  if (scannet != nullptr) {
    for (const ScanNetInstance& inst : scannet->instances) {
      dataset::GtBox box;
      box.centre_W = (0.5f * (inst.box.min + inst.box.max)).cast<double>();
      box.half_extents_m = (0.5f * (inst.box.max - inst.box.min)).cast<double>();
      boxes.by_id.emplace(inst.instance_id, box);
    }
    report.truth = "scannet-aggregation";
    report.truth_file = scannet->aggregation_file;
  } else {
    report.truth = "masks";
  }
  const FrameNames& names = info.frame_names;
  const NextFrame next = [&](std::size_t& skipped) -> Result<std::optional<ScoredFrame>> {
    for (;;) {
      auto recorded = rec.next();
      if (!recorded) return recorded.error();
      if (!*recorded) return std::optional<ScoredFrame>();
      const recording::RecordedFrame& f = **recorded;
      auto input = dataset::frameInput(f);
      if (!input) return input.error();
      if (input->mask.instances.empty()) {  // nothing detected in this frame
        ++skipped;
        continue;
      }
      auto T_W_C = chainPose(input->transforms, names.map, names.sensor);
      if (!T_W_C) return makeError(T_W_C.error().code, f.source + ": " + T_W_C.error().message);
      ScoredFrame out;
      out.index = static_cast<int>(f.position);
      out.T_W_C = *T_W_C;
      out.data.cloud = std::move(input->cloud);
      out.data.mask = std::move(input->mask);
      // Without boxes the frame's own masks are its labels, where they have per-pixel ids.
      const auto& ids = out.data.mask.ids;
      if (boxes.empty() && std::any_of(ids.begin(), ids.end(), [](auto id) { return id != 0; }))
        out.data.gt_ids = ids;
      return std::optional<ScoredFrame>(std::move(out));
    }
  };
  return scoreFrames(next, boxes, options, std::move(report));
}

Result<Exp1Report> runExp1(const std::string& path, const recording::RecordingOptions& recording,
                           const Exp1Options& options, const std::string& masks_dir) {
  auto format = recording::formatOf(path, recording);
  if (!format) return format.error();
  if (*format == recording::RecordingFormat::kTum) {
    auto seq = dataset::openSequence(path, masks_dir);
    if (!seq) return seq.error();
    return runExp1(*seq, options);
  }
  if (!options.boxes_dir.empty()) {
    return makeError(ErrorCode::kInvalidArgument,
                     "Exp1Options::boxes_dir is the TUM layout's; give the recording's boxes "
                     "as RecordingOptions::boxes_dir");
  }
  std::optional<ScanNetTruth> scannet;
  if (*format == recording::RecordingFormat::kScanNet) {
    auto t = readScanNetTruth(path, recording.nyu40_labels);
    if (!t) return t.error();
    scannet = std::move(*t);
  }
  if (!scannet && recording.instances_dir.empty() && !recording.boxes_dir.empty()) {
    return makeError(ErrorCode::kInvalidArgument,
                     path + ": box-only instances and no ground truth: nothing to score against");
  }
  auto rec = recording::openRecording(path, recording);
  if (!rec) return rec.error();
  return runExp1(**rec, options, scannet ? &*scannet : nullptr);
}

std::string toJson(const Exp1Report& r, bool per_frame) {
  nlohmann::json methods = nlohmann::json::object();
  for (const auto& m : r.methods) {
    nlohmann::json j = {{"precision", m.precision}, {"recall", m.recall},
                        {"voxels", m.voxels_mean},  {"voxels_total", m.voxels_total},
                        {"ms_mean", m.ms_mean},     {"ms_max", m.ms_max},
                        {"ms_min", m.ms_min}};
    if (m.recall_gt) j["recall_gt"] = *m.recall_gt;
    if (per_frame) {
      nlohmann::json frames = nlohmann::json::array();
      for (const auto& f : m.frames) {
        frames.push_back({{"frame", f.frame},
                          {"voxels", f.voxels},
                          {"true_voxels", f.true_voxels},
                          {"dropped", f.dropped},
                          {"ms", f.ms}});
      }
      j["frames"] = frames;
    }
    methods[m.method] = j;
  }
  nlohmann::json out = {{"format", r.format},
                        {"data", r.data_dir},
                        {"masks", r.masks_dir},
                        {"boxes", r.boxes_dir},
                        {"truth", r.truth},
                        {"truth_file", r.truth_file},
                        {"voxel_m", r.voxel_m},
                        {"frames_used", r.frames_used},
                        {"frames_skipped", r.frames_skipped},
                        {"methods", methods}};
  return out.dump();
}

std::string toTable(const Exp1Report& r) {
  std::ostringstream s;
  char buf[256];
  s << "frames: " << r.frames_used << " used, " << r.frames_skipped
    << " skipped; truth: " << r.truth << (r.truth_file.empty() ? "" : " (" + r.truth_file + ")")
    << "; voxel " << r.voxel_m * 100.0 << " cm\n\n";
  const bool gt = !r.methods.empty() && r.methods[0].recall_gt.has_value();
  s << "| method | precision | recall vs direct |" << (gt ? " recall vs labels |" : "")
    << " voxels/frame | ms max | ms mean | ms min |\n";
  s << "| --- | --- | --- |" << (gt ? " --- |" : "") << " --- | --- | --- | --- |\n";
  for (const auto& m : r.methods) {
    std::snprintf(buf, sizeof(buf), "| %s | %.3f | %.3f |", m.method.c_str(), m.precision,
                  m.recall);
    s << buf;
    if (gt) {
      std::snprintf(buf, sizeof(buf), " %.3f |", m.recall_gt.value_or(0.0));
      s << buf;
    }
    std::snprintf(buf, sizeof(buf), " %.0f | %.2f | %.2f | %.2f |\n", m.voxels_mean, m.ms_max,
                  m.ms_mean, m.ms_min);
    s << buf;
  }
  return s.str();
}

}  // namespace semmap::eval
