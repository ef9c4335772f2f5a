// The frame pipeline of Service::postFrame, as its stages: admit, decode, segment 2D, fuse,
// commit, announce. A frame runs on a frame worker; its ticket is taken in the order the workers
// start jobs, so that no worker waits for a frame still queued behind it.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "frame_job.h"
#include "frame_pool.h"
#include "service.h"
#include "session.h"
#include "wire.h"

namespace semmap::server {

using nlohmann::json;
using pipeline::Clock;
using pipeline::InFlight;
using pipeline::localizedEvent;
using pipeline::msSince;

namespace {

double unixNow() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

proto::FrameEvent frameEvent(const FrameResult& r, double stamp_s, const Snapshot& snap) {
  proto::FrameEvent e;
  e.sequence = r.sequence;
  e.stamp_s = stamp_s;
  e.robot_pose = snap.T_map_base;
  e.T_map_sensor = r.T_map_sensor;
  for (const DetectionResult& d : r.detections) {
    if (!d.dropped_reason.empty()) continue;
    e.detections.push_back({d.class_name, d.score, d.centroid_map, d.box_map});
  }
  e.cells = snap.cells;
  e.objects = static_cast<std::uint32_t>(snap.objects.size());
  return e;
}

// The cells a change touched, as the viewer draws them: set (at or above the export threshold)
// or removed.
proto::MapEvent mapEvent(const SemanticMap& map, std::vector<std::uint64_t> keys,
                         std::uint32_t sequence) {
  std::sort(keys.begin(), keys.end());
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
  proto::MapEvent e;
  e.sequence = sequence;
  e.voxel_m = map.options().voxel_m;
  const auto threshold = static_cast<float>(map.options().min_probability);
  for (std::uint64_t packed : keys) {
    const VoxelKey k = unpackVoxelKey(packed);
    const MapCell* c = map.find(k);
    const int top = c ? c->topSlot() : -1;
    if (top >= 0 && c->p[top] >= threshold) {
      e.set.push_back({k.x, k.y, k.z, map.className(c->classes[top]), c->p[top]});
    } else {
      e.removed.emplace_back(k.x, k.y, k.z);
    }
  }
  return e;
}

}  // namespace

Status Service::admitFrame() {
  if (stopping_) return makeError(ErrorCode::kUnavailable, "the server is stopping");
  if (in_flight_.fetch_add(1) >= options_.queue_frames) {
    --in_flight_;
    metrics_.add("semmap_queue_rejections_total", "");
    return makeError(ErrorCode::kUnavailable,
                     "the frame queue is full (" + std::to_string(options_.queue_frames) +
                         " frames, imports and localizations at once); retry later");
  }
  return {};
}

Status Service::decodeStage(FrameJob& job) {
  // In parallel with the frames ahead of this one.
  // The colour is decoded only for the session's 2D segmenter or for raw frames kept to replay.
  auto decoded = decodeFrame(
      job.parts, options_.limits,
      job.session.settings.keep_raw_frames ? ColourDecode::kAlways : ColourDecode::kWhenSegmenting);
  job.answer.times_ms["decode"] = msSince(job.start);
  if (!decoded.ok()) return decoded.error();
  job.decoded = std::move(*decoded);
  return {};
}

Status Service::segment2dStage(FrameJob& job) {
  Session& session = job.session;
  if (!session.segmenter_2d || job.decoded.has_instances) return {};
  FrameInput& input = job.decoded.input;
  const std::string& name = session.settings.segmenter_2d;
  if (input.cloud.colours.empty()) {
    return makeError(ErrorCode::kInvalidArgument,
                     "session " + session.id + " segments frames without instances with \"" + name +
                         "\": such a frame needs the color part (or an RGB cloud)");
  }
  const auto t0 = Clock::now();
  auto found = session.segmenter_2d->segment(
      ColourImage{input.cloud.width, input.cloud.height, input.cloud.colours});
  job.answer.times_ms["segment_2d"] = msSince(t0);
  if (!found.ok()) {
    metrics_.add("semmap_frames_total", "result=\"failed\"");
    return makeError(ErrorCode::kInternal,
                     "2D segmentation with \"" + name + "\": " + found.error().message);
  }
  if (found->instances.size() > options_.limits.max_instances) {
    found->instances.resize(options_.limits.max_instances);  // the highest scores
  }
  input.mask = toInstanceMask(*found);
  job.answer.segmenter_2d = name;
  for (std::size_t k = 0; k < found->instances.size(); ++k) {
    const ImageInstance& i = found->instances[k];
    job.answer.segmented_2d.push_back(
        {static_cast<std::uint32_t>(k + 1),
         i.class_name,
         i.score,
         {i.box.u_min, i.box.v_min, i.box.u_max - i.box.u_min + 1, i.box.v_max - i.box.v_min + 1},
         static_cast<std::uint64_t>(i.area())});
  }
  metrics_.add("semmap_segment_2d_instances_total", "segmenter=\"" + labelValue(name) + "\"",
               static_cast<double>(found->instances.size()));
  return {};
}

Status Service::fuseStage(FrameJob& job) {
  Session& session = job.session;
  const FrameInput& input = job.decoded.input;
  job.turn->wait();
  if (Status st = session.takesChanges(); !st.ok()) return st;
  if (session.broken) {
    // The store could not be read when a commit failed (a lost connection, a database
    // restarting): bring the session back now, if it answers again.
    reloadAfterFailedCommit(session);
    if (session.broken) {
      return makeError(ErrorCode::kUnavailable,
                       "session " + session.id +
                           " could not be brought back from the store; it takes frames again "
                           "once the store answers");
    }
  }
  // A repeat, e.g. a frame sent again by a client that lost the first answer: taken once.
  if (const auto held = session.stamps.find(input.stamp); held != session.stamps.end()) {
    return makeError(ErrorCode::kConflict, "session " + session.id +
                                               " already holds a frame with stamp " +
                                               proto::dumpSafe(json(input.stamp)) + " (sequence " +
                                               std::to_string(held->second) + ")");
  }
  // After the repeat check, so that a frame sent again is not localized again; with the turn
  // held, so that the frame is fused into the map it was localized in.
  if (job.decoded.localize_pose) {
    if (Status st = localizeStage(job); !st.ok()) return st;
  }
  // Segmentation reads the session only: readers go on meanwhile. This frame holds the
  // session's turn, so nothing changes the session between prepare and apply.
  std::shared_lock segmenting(session.map_mutex);
  auto prepared = session.mapping->prepare(input);
  segmenting.unlock();
  if (!prepared.ok()) {
    // A frame naming frames the tree does not have is a bad frame, not a missing resource.
    Error e = prepared.error();
    if (e.code == ErrorCode::kNotFound) e.code = ErrorCode::kInvalidArgument;
    return e;
  }
  std::unique_lock write(session.map_mutex);
  auto result = session.mapping->apply(std::move(*prepared));
  if (!result.ok()) return result.error();
  job.touched = session.mapping->takeTouched();
  job.result = std::move(*result);
  return {};
}

Status Service::commitStage(FrameJob& job) {
  Session& session = job.session;
  // The store reads the map: shared, so that queries go on; no other change can start, as this
  // one still holds the session's turn.
  std::shared_lock read(session.map_mutex);
  proto::FrameAnswer& answer = job.answer;
  {
    auto times = std::move(answer.times_ms);
    auto by_2d = std::move(answer.segmented_2d);
    auto name_2d = std::move(answer.segmenter_2d);
    answer = frameAnswerOf(job.result, job.decoded.input.stamp);
    answer.times_ms = std::move(times);
    answer.segmented_2d = std::move(by_2d);
    answer.segmenter_2d = std::move(name_2d);
  }
  if (job.localization) {
    const proto::Localization wire = localizationOf(*job.localization);
    answer.localized = proto::FrameLocalization{wire.frame, wire.hypotheses.front()};
  }
  answer.times_ms["segmentation"] = job.result.times.segmentation_ms;
  answer.times_ms["fusion"] = job.result.times.fusion_ms;
  answer.times_ms["objects"] = job.result.times.objects_ms;
  FrameRow row;
  row.sequence = job.result.sequence;
  row.stamp_s = job.decoded.input.stamp;
  row.received_s = unixNow();
  row.meta = job.parts.meta;
  row.result = proto::toJson(answer).dump();
  row.T_map_base = *session.mapping->lastRobotPose();
  if (session.settings.keep_raw_frames) {
    proto::FrameParts p = job.parts;
    if (job.localization) {
      // A replay fuses the frame where it was fused now, rather than localizing it again in
      // another map: its kept meta holds the found pose and covariance instead of the request.
      json meta = proto::parseRequestJson(p.meta);
      meta.erase("pose");
      meta.erase("localize_prior");
      json edges = json::array();
      for (const FrameEdge& e : job.decoded.input.transforms) edges.push_back(proto::toJson(e));
      meta["transforms"] = edges;
      const Covariance6d& c = job.decoded.input.covariance;
      json covariance = json::array();
      for (int i = 0; i < 36; ++i) covariance.push_back(c(i / 6, i % 6));
      meta["covariance"] = covariance;
      p.meta = meta.dump();
    }
    for (const auto& [name, bytes] :
         {std::pair{"meta", &p.meta}, std::pair{"color", &p.colour}, std::pair{"depth", &p.depth},
          std::pair{"cloud", &p.cloud}, std::pair{"masks", &p.masks}}) {
      if (!bytes->empty()) row.raw_parts.emplace_back(name, *bytes);
    }
  }
  const auto store_start = Clock::now();
  const ObjectTracker& tracker = session.mapping->objects();
  Status stored = store_->commitFrame(session.id, row, session.mapping->map(), job.touched,
                                      tracker.objects(), tracker.nextId());
  answer.times_ms["store"] = msSince(store_start);
  if (!stored.ok()) {
    read.unlock();
    metrics_.add("semmap_frames_total", "result=\"failed\"");
    reloadAfterFailedCommit(session);
    return makeError(ErrorCode::kUnavailable,
                     "the frame could not be stored: " + stored.error().message);
  }
  session.last_stamp_s = row.stamp_s;
  session.stamps.emplace(row.stamp_s, row.sequence);
  session.publish();
  return {};
}

void Service::reloadAfterFailedCommit(Session& session) {
  // A replica whose claim the store no longer honours lets the session go: its new owner has it.
  if (leases_ && !leases_->holds(session.id)) {
    session.moved = true;
    unload(session.id, "the store refused a write: another replica took it over");
    return;
  }
  // The map in memory is ahead of the disk: bring the session back as stored.
  bool restored = false;
  auto rows = store_->sessions();
  if (rows.ok()) {
    for (const SessionRow& row : *rows) {
      if (row.id != session.id) continue;
      auto again = load(row);
      if (!again.ok()) break;
      std::unique_lock lock(session.map_mutex);
      session.mapping = std::move((*again)->mapping);
      session.last_stamp_s = (*again)->last_stamp_s;
      session.stamps = std::move((*again)->stamps);
      session.publish();
      restored = true;
    }
  }
  // Memory that cannot be brought back to the store's state takes no more changes until it can
  // (fuseStage tries again): a later frame would store only its own cells on top of this one's.
  session.broken = !restored;
}

void Service::announceStage(FrameJob& job) {
  Session& session = job.session;
  std::shared_lock read(session.map_mutex);
  const auto snap = session.snapshot();
  const std::uint32_t sequence = job.result.sequence;
  // Every frame has its events, so that a client resuming with Last-Event-ID learns of each;
  // the cells of a map event are listed only while someone listens (a resuming client that
  // finds "omitted" fetches the map).
  session.events->beginFrame(sequence);
  session.events->publish("frame",
                          proto::toJson(frameEvent(job.result, job.decoded.input.stamp, *snap)));
  proto::MapEvent map_event;
  if (session.events->listeners > 0) {
    map_event = mapEvent(session.mapping->map(), job.touched.keys, sequence);
  } else {
    map_event.sequence = sequence;
    map_event.omitted = true;
  }
  session.events->publish("map", proto::toJson(map_event));
  session.events->publish("objects",
                          proto::toJson(proto::ObjectsEvent{sequence, objectsOf(snap->objects)}));
  if (job.localization) {
    proto::LocalizedEvent e =
        localizedEvent("frame", job.decoded.input.stamp, &*job.localization, "");
    e.sequence = sequence;
    e.fused = true;
    session.events->publish("localized", proto::toJson(e));
  }
  read.unlock();

  proto::FrameAnswer& answer = job.answer;
  answer.times_ms["total"] = msSince(job.start);
  answer.objects = static_cast<std::uint32_t>(snap->objects.size());
  metrics_.add("semmap_frames_total", "result=\"ok\"");
  for (const auto& [stage, ms] : answer.times_ms) {
    metrics_.observe("semmap_frame_stage_seconds", "stage=\"" + stage + "\"", ms / 1000.0);
  }
}

Result<proto::FrameAnswer> Service::postFrame(const std::string& id,
                                              const proto::FrameParts& parts) {
  auto reject = [&](const Error& e) {
    metrics_.add("semmap_frames_total", "result=\"rejected\"");
    return e;
  };
  auto s = find(id);
  if (!s.ok()) return reject(s.error());
  if (Status st = admitFrame(); !st.ok()) return reject(st.error());
  InFlight in_flight{in_flight_};
  FrameJob job{**s, parts, Clock::now(), nullptr, {}, std::nullopt, {}, {}, {}, std::nullopt};
  auto work = [&]() -> Result<proto::FrameAnswer> {
    if (Status st = decodeStage(job); !st.ok()) return reject(st.error());
    if (Status st = segment2dStage(job); !st.ok()) {
      return st.error().code == ErrorCode::kInternal ? st.error() : reject(st.error());
    }
    if (Status st = fuseStage(job); !st.ok()) return reject(st.error());
    if (Status st = commitStage(job); !st.ok()) return st.error();
    announceStage(job);
    return job.answer;
  };
  return runOnPool<proto::FrameAnswer>(
      *pool_, [&] { job.turn = std::make_unique<Turn>(job.session.turns); }, work);
}

}  // namespace semmap::server
