#include "semmap/mapping/session.h"

#include <chrono>
#include <cmath>
#include <random>
#include <utility>

#include "semmap/geometry/transform.h"

namespace semmap {
namespace {

double msSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

}  // namespace

SegmenterOptions SessionConfig::defaultSegmenterOptions() {
  SegmenterOptions o;
  o.voxel_m = kDefaultVoxelM;
  o.support_plane.mode = SupportPlaneOptions::Mode::kGiven;
  return o;
}

Status validate(const SessionConfig& config) {
  if (auto s = createSegmenter(config.method, config.segmenter); !s.ok()) return s.error();
  if (Status s = validate(config.fusion); !s.ok()) return s;
  if (Status s = validate(config.frames); !s.ok()) return s;
  if (config.segmenter.voxel_m > config.fusion.voxel_m) {
    // Coarser cells moved into a finer map would leave holes between them.
    return makeError(ErrorCode::kInvalidArgument,
                     "the segmentation voxel must not be larger than the map voxel");
  }
  if (config.samples < 1 || config.samples > 1000) {
    return makeError(ErrorCode::kOutOfRange, "samples (N) must be in [1, 1000]");
  }
  return {};
}

Result<std::unique_ptr<MappingSession>> MappingSession::create(const SessionConfig& config,
                                                               ClassRegistry classes) {
  if (Status s = validate(config); !s.ok()) return s.error();
  auto segmenter = createSegmenter(config.method, config.segmenter);
  if (!segmenter.ok()) return segmenter.error();
  return std::unique_ptr<MappingSession>(
      new MappingSession(config, std::move(classes), std::move(segmenter.value())));
}

MappingSession::MappingSession(SessionConfig config, ClassRegistry classes,
                               std::unique_ptr<Segmenter> segmenter)
    : config_(std::move(config)),
      segmenter_(std::move(segmenter)),
      map_(config_.fusion, std::move(classes)) {}

Status MappingSession::setStatic(const std::string& parent, const std::string& child,
                                 const Eigen::Isometry3d& T_parent_child) {
  return tree_.setStatic(parent, child, T_parent_child);
}

Result<FrameResult> MappingSession::ingest(const FrameInput& frame) {
  auto prepared = prepare(frame);
  if (!prepared.ok()) return prepared.error();
  return apply(std::move(*prepared));
}

Result<PreparedFrame> MappingSession::prepare(const FrameInput& frame) const {
  const FrameNames& names = config_.frames;
  // Transforms go into a copy of the tree, which replaces ours only when the frame is fused.
  // A robot's tree has a handful of frames; the limit keeps a hostile frame cheap to check.
  constexpr std::size_t kMaxTransforms = 64;
  if (frame.transforms.size() > kMaxTransforms) {
    return makeError(ErrorCode::kOutOfRange, "more than 64 transforms in one frame");
  }
  FrameTree tree = tree_;
  tree.clearDynamic();
  for (const FrameEdge& e : frame.transforms) {
    if (Status s = tree.setDynamic(e.parent, e.child, e.T_parent_child); !s.ok()) return s.error();
  }
  // Equation 1, split where equation 4 puts the noise. A tree without odom joins map to
  // base_footprint directly.
  Eigen::Isometry3d T_map_odom = Eigen::Isometry3d::Identity();
  Result<Eigen::Isometry3d> T_odom_base = Eigen::Isometry3d::Identity();
  if (tree.hasFrame(names.odom)) {
    auto m = tree.lookup(names.map, names.odom);
    if (!m.ok()) return m.error();
    T_map_odom = *m;
    T_odom_base = tree.lookup(names.odom, names.base_footprint);
  } else {
    T_odom_base = tree.lookup(names.map, names.base_footprint);
  }
  if (!T_odom_base.ok()) return T_odom_base.error();
  auto T_base_sensor = tree.lookup(names.base_footprint, names.sensor);
  if (!T_base_sensor.ok()) return T_base_sensor.error();
  auto sampler = PoseNoiseSampler::create(frame.covariance, config_.noise_model);
  if (!sampler.ok()) {
    return makeError(ErrorCode::kInvalidArgument, "covariance: " + sampler.error().message);
  }
  if (frame.intrinsics) {
    if (Status s = frame.intrinsics->validate(); !s.ok()) return s.error();
  }

  PreparedFrame prepared;
  FrameResult& result = prepared.result;
  result.sequence = map_.lastSequence() + 1;
  const Eigen::Isometry3d T_map_base = T_map_odom * *T_odom_base;
  result.T_map_sensor = T_map_base * *T_base_sensor;

  auto start = std::chrono::steady_clock::now();
  std::optional<Plane> floor_S;
  if (config_.segmenter.support_plane.mode == SupportPlaneOptions::Mode::kGiven) {
    floor_S = floorPlaneInCamera(*T_base_sensor);  // z = 0 of base_footprint
  }
  auto segmentation = segmentFrame(*segmenter_, frame.cloud, frame.mask, map_.registry(), floor_S);
  if (!segmentation.ok()) return segmentation.error();
  result.times.segmentation_ms = msSince(start);

  start = std::chrono::steady_clock::now();
  std::mt19937_64 rng(config_.seed ^ (0x9E3779B97F4A7C15ull * result.sequence));
  FrameUpdate& update = prepared.update;
  update.sequence = result.sequence;
  update.stamp = frame.stamp;
  update.T_map_sensor = result.T_map_sensor;
  update.samples_map_sensor = sampleSensorPoses(T_map_odom, *T_odom_base, *T_base_sensor, *sampler,
                                                config_.samples, config_.noise_at, rng);
  update.cloud = &frame.cloud;
  update.intrinsics = frame.intrinsics;
  const Eigen::Isometry3f T_map_sensor_f = result.T_map_sensor.cast<float>();
  for (const Detection3D& d : segmentation->detections) {
    DetectionResult r;
    r.class_name = d.instance.class_name;
    r.score = d.instance.score;
    r.instance = d.instance.id;
    r.points = d.points_C.size();
    r.voxels = d.voxels.size();
    r.box_sensor = d.box_C;
    r.centroid_sensor = d.centroid_C;
    r.box_map = transformedBox(d.box_C, T_map_sensor_f);
    r.centroid_map = T_map_sensor_f * d.centroid_C;
    r.dropped_reason = d.dropped_reason;
    result.detections.push_back(std::move(r));
    if (d.dropped()) continue;
    // O_t of the paper: the detection's voxels, as their centres.
    ObservedDetection o{d.instance.class_name, d.instance.score, {}};
    o.points_S.reserve(d.voxels.size());
    const auto seg_voxel = static_cast<float>(config_.segmenter.voxel_m);
    for (const VoxelKey& v : d.voxels) {
      const Eigen::Vector3f c = voxelCentre(v, seg_voxel);
      // The segmentation keeps the object's contact with the floor; the map keeps nothing below
      // the floor, which would otherwise grow every object by a layer of cells under z = 0.
      if (!floor_S || floor_S->signedDistance(c.cast<double>()) >= 0.0) o.points_S.push_back(c);
    }
    update.detections.push_back(std::move(o));
  }
  result.times.fusion_ms = msSince(start);  // the poses and O_t; apply() adds the update
  prepared.tree = std::move(tree);
  prepared.T_map_base = T_map_base;
  return prepared;
}

Result<FrameResult> MappingSession::apply(PreparedFrame prepared) {
  if (prepared.result.sequence != map_.lastSequence() + 1) {
    return makeError(ErrorCode::kInvalidArgument, "the frame was prepared for sequence " +
                                                      std::to_string(prepared.result.sequence) +
                                                      ", but the map is at " +
                                                      std::to_string(map_.lastSequence()));
  }
  FrameResult& result = prepared.result;
  auto start = std::chrono::steady_clock::now();
  auto fused = map_.integrate(prepared.update);
  if (!fused.ok()) return fused.error();
  result.fusion = *fused;
  result.times.fusion_ms += msSince(start);

  start = std::chrono::steady_clock::now();
  objects_.update(map_, result.sequence, prepared.update.stamp);
  result.times.objects_ms = msSince(start);
  tree_ = std::move(prepared.tree);
  last_robot_pose_ = prepared.T_map_base;
  return std::move(result);
}

void MappingSession::setGrid(OccupancyGrid grid, const NavOptions& options) {
  planner_ = std::make_unique<GridPlanner>(std::move(grid), options);
}

MappingSession::Saved MappingSession::save() const {
  return Saved{map_, objects_.objects(), objects_.nextId(), last_robot_pose_};
}

void MappingSession::restore(Saved saved) {
  restore(std::move(saved.map), std::move(saved.objects), saved.next_object_id, saved.T_map_base);
}

void MappingSession::restore(SemanticMap map, std::vector<SemanticObject> objects,
                             std::uint32_t next_object_id,
                             std::optional<Eigen::Isometry3d> T_map_base) {
  map_ = std::move(map);
  map_.takeTouched();
  objects_.restore(std::move(objects), next_object_id);
  last_robot_pose_ = T_map_base;
}

void MappingSession::replaceMap(SemanticMap map, double stamp_s) {
  const std::uint32_t sequence = map_.lastSequence();
  const std::uint32_t next_id = objects_.nextId();
  map_ = std::move(map);
  map_.restoreSequence(sequence);
  objects_.restore({}, next_id);
  objects_.update(map_, sequence, stamp_s);
  map_.takeTouched();
}

}  // namespace semmap
