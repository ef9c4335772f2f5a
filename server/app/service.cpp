#include "service.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <random>
#include <thread>

#include "frame_pool.h"
#include "metered_store.h"
#include "semmap/nav/occupancy_grid.h"
#include "session.h"
#include "store/open_store.h"
#include "wire.h"

namespace semmap::server {

using nlohmann::json;

namespace {

using Clock = std::chrono::steady_clock;

double unixNow() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

Error notFound(const std::string& what) { return makeError(ErrorCode::kNotFound, what); }

std::string newSessionId() {
  static std::mutex m;
  static std::mt19937_64 rng(std::random_device{}() ^
                             static_cast<std::uint64_t>(Clock::now().time_since_epoch().count()));
  std::lock_guard lock(m);
  static const char* hex = "0123456789abcdef";
  std::string id;
  std::uint64_t v = rng();
  for (int i = 0; i < 12; ++i) {
    id += hex[v & 15];
    v >>= 4;
  }
  return id;
}

proto::SessionSummary summaryOf(const Session& s, const Snapshot& snap) {
  return {s.id,
          s.settings.name,
          s.created_s,
          snap.frames,
          snap.cells,
          static_cast<std::uint32_t>(snap.objects.size()),
          snap.last_stamp_s,
          std::nullopt};
}

}  // namespace

void Session::publish() {
  auto s = std::make_shared<Snapshot>();
  s->objects = mapping->objects().objects();
  s->T_map_base = mapping->lastRobotPose();
  s->planner = mapping->sharedPlanner();
  s->regions = regions;
  s->frames = mapping->frames();
  s->cells = mapping->map().size();
  s->last_stamp_s = last_stamp_s;
  std::atomic_store(&snapshot_, std::shared_ptr<const Snapshot>(std::move(s)));
}

// ---------------------------------------------------------------------------------------------
// Opening and loading

Result<std::unique_ptr<Service>> Service::open(const ServiceOptions& options) {
  std::unique_ptr<Service> service(new Service(options));
  std::error_code ec;
  std::filesystem::create_directories(options.data_dir, ec);
  if (!std::filesystem::is_directory(options.data_dir, ec)) {
    return makeError(ErrorCode::kIo, "the data directory " + options.data_dir +
                                         " does not exist and cannot be created");
  }
  if (service->options_.limits.temp_dir == ".") {
    service->options_.limits.temp_dir = options.data_dir;
  }
  // The models before the store: a model that cannot serve is an error at start, not at the
  // first frame. OpenCV's pool is process wide: it is only resized when there are models.
  if (!options.segmenters_2d.empty()) setImageSegmenterThreads(options.dnn_threads);
  for (const auto& [name, o] : options.segmenters_2d) {
    auto segmenter = createOnnxSegmenter(o);
    if (!segmenter.ok()) {
      return makeError(segmenter.error().code,
                       "2D segmenter \"" + name + "\": " + segmenter.error().message);
    }
    service->segmenters_2d_[name] = std::move(*segmenter);
  }
  std::optional<ReplicaIdentity> replica;
  if (!options.cluster.replica_id.empty()) {
    replica =
        ReplicaIdentity{options.cluster.replica_id, options.cluster.url, options.cluster.lease_s};
  }
  auto store = openStore(options.store, options.data_dir, options.sync, replica);
  if (!store.ok()) return store.error();
  service->store_ = meteredStore(std::move(*store), service->metrics_);
  service->pool_ = std::make_unique<FramePool>(options.frame_workers, options.frame_nice);
  service->leases_ = service->store_->leases();
  if (service->leases_ != nullptr) {
    // A replica loads a session when it takes it over, not at start.
    service->describeMetrics();
    if (Status st = service->startRenewing(); !st.ok()) return st.error();
    return service;
  }
  auto rows = service->store_->sessions();
  if (!rows.ok()) return rows.error();
  for (const SessionRow& row : *rows) {
    auto s = service->load(row);
    if (!s.ok()) {
      return makeError(ErrorCode::kIo,
                       "cannot restore session " + row.id + ": " + s.error().message);
    }
    service->sessions_[row.id] = *s;
  }
  service->describeMetrics();
  return service;
}

void Service::describeMetrics() {
  Metrics& m = metrics_;
  m.describe("semmap_frames_total", "counter", "Frames posted, by result (ok, rejected, failed).");
  m.describe("semmap_frame_stage_seconds", "histogram", "Time per stage of an accepted frame.");
  m.describe("semmap_http_requests_total", "counter", "HTTP requests by route and status.");
  m.describe("semmap_http_request_seconds", "histogram", "HTTP request latency by route.");
  m.describe("semmap_errors_total", "counter", "Error answers by error code.");
  m.describe("semmap_queue_rejections_total", "counter", "Frames refused with 503 (queue full).");
  if (leases_ != nullptr) {
    m.describe("semmap_cluster_takeovers_total", "counter", "Sessions this replica took over.");
    m.describe("semmap_cluster_sessions_released_total", "counter",
               "Sessions this replica let go (lease lost, refused write, hand-off).");
    m.describe("semmap_cluster_renewal_failures_total", "counter",
               "Lease renewals the store did not answer.");
    m.add("semmap_cluster_takeovers_total", "", 0.0);
  }
  m.describe("semmap_localize_total", "counter",
             "Localizations (POST .../localize, and frames posted with \"pose\": \"localize\"), "
             "by result (ok, refused).");
  m.describe("semmap_segment_2d_instances_total", "counter",
             "Instances found by the server's 2D segmenters, by segmenter.");
  for (const auto& [name, seg] : segmenters_2d_) {
    m.add("semmap_segment_2d_instances_total", "segmenter=\"" + labelValue(name) + "\"", 0.0);
  }
  m.add("semmap_frames_total", "result=\"ok\"", 0.0);
  describeStoreMetrics(m);
  m.add("semmap_queue_rejections_total", "", 0.0);
}

Service::Service(ServiceOptions options) : options_(std::move(options)) {}

Service::~Service() {
  stop();
  pool_.reset();  // finishes the frames already admitted, before the store closes
  stopRenewing();
}

Result<std::shared_ptr<Session>> Service::load(const SessionRow& row) {
  const SessionSettings* settings = &row.settings;
  auto s = std::make_shared<Session>();
  s->id = row.id;
  s->created_s = row.created_s;
  s->events = std::make_shared<EventLog>(row.frames);
  s->settings = *settings;
  s->spec = specOf(*settings);
  auto mapping = MappingSession::create(settings->config, registryOf(*settings));
  if (!mapping.ok()) return mapping.error();
  s->mapping = std::move(*mapping);
  auto segmenter = segmenter2d(settings->segmenter_2d);
  if (!segmenter.ok()) return segmenter.error();
  s->segmenter_2d = *segmenter;
  auto statics = store_->statics(row.id);
  if (!statics.ok()) return statics.error();
  for (const FrameEdge& e : *statics) {
    if (Status st = s->mapping->setStatic(e.parent, e.child, e.T_parent_child); !st.ok()) {
      return st.error();
    }
  }
  auto regions = store_->regions(row.id);
  if (!regions.ok()) return regions.error();
  s->regions = std::make_shared<const std::vector<Region>>(std::move(*regions));
  auto grid = store_->grid(row.id);
  if (!grid.ok()) return grid.error();
  if (*grid) {
    auto g = parseMapServer((*grid)->yaml, (*grid)->image);
    if (!g.ok()) return g.error();
    s->mapping->setGrid(std::move(*g), settings->nav);
  }
  SemanticMap map(s->mapping->map().options(), s->mapping->map().registry());
  if (Status st = store_->loadMap(row.id, map); !st.ok()) return st.error();
  map.restoreSequence(row.frames);
  auto objects = store_->objects(row.id);
  if (!objects.ok()) return objects.error();
  s->mapping->restore(std::move(map), std::move(*objects), row.next_object_id, row.T_map_base);
  auto log = store_->frames(row.id, row.frames > 0 ? row.frames - 1 : 0, 1);
  if (log.ok() && !log->empty()) s->last_stamp_s = log->back().stamp_s;
  auto poses = store_->trajectory(row.id);
  if (!poses.ok()) return poses.error();
  for (const PoseRow& p : *poses) s->stamps.emplace(p.stamp_s, p.sequence);
  s->publish();
  return s;
}

Result<std::shared_ptr<const ImageSegmenter>> Service::segmenter2d(const std::string& name) const {
  if (name.empty()) return std::shared_ptr<const ImageSegmenter>();
  const auto it = segmenters_2d_.find(name);
  if (it != segmenters_2d_.end()) return it->second;
  std::string known;
  for (const auto& [n, seg] : segmenters_2d_) known += (known.empty() ? "" : ", ") + n;
  return makeError(ErrorCode::kInvalidArgument,
                   "segmenter_2d \"" + name + "\" is not one of the server's 2D segmenters (" +
                       (known.empty() ? std::string("it has none; see \"segmenters\" in the "
                                                    "configuration")
                                      : "known: " + known) +
                       ")");
}

Result<std::shared_ptr<Session>> Service::find(const std::string& id) const {
  std::shared_lock lock(sessions_mutex_);
  const auto it = sessions_.find(id);
  if (it != sessions_.end()) return it->second;
  // A replica reaches here only for a session it placed: one it no longer holds moved away.
  if (leases_) {
    return makeError(ErrorCode::kUnavailable,
                     "session " + id + " moved to another replica while asked; retry");
  }
  return notFound("no session with id \"" + id + "\"");
}

// ---------------------------------------------------------------------------------------------
// Sessions

Result<proto::SessionDetails> Service::createSession(const proto::SessionSpec& spec) {
  auto settings = settingsOf(spec);
  if (!settings.ok()) return settings.error();
  auto mapping = MappingSession::create(settings->config, registryOf(*settings));
  if (!mapping.ok()) return mapping.error();
  auto segmenter = segmenter2d(settings->segmenter_2d);
  if (!segmenter.ok()) return segmenter.error();
  auto s = std::make_shared<Session>();
  s->segmenter_2d = *segmenter;
  s->id = newSessionId();
  s->created_s = unixNow();
  s->settings = *settings;
  s->spec = specOf(*settings);
  s->mapping = std::move(*mapping);
  s->publish();
  // The store's unique name decides between two creations of one name; queries of other
  // sessions do not wait for the insert.
  SessionRow row{s->id, s->settings.name, s->created_s, s->settings, 0, 1, {}};
  if (Status st = store_->createSession(row); !st.ok()) return st.error();
  if (leases_) {
    s->lease_epoch = 1;  // the new session's lease, claimed with its row
    s->lease_until_ns = leaseDeadlineFromNow();
  }
  {
    std::unique_lock lock(sessions_mutex_);
    sessions_[s->id] = s;
  }
  return session(s->id);
}

Result<proto::SessionDetails> Service::replaySession(const std::string& id,
                                                     const proto::SessionSpec& spec) {
  auto source = find(id);
  if (!source.ok()) return source.error();
  if (!(*source)->settings.keep_raw_frames) {
    return makeError(ErrorCode::kConflict, "session " + id +
                                               " keeps no raw frames; create sessions with "
                                               "\"keep_raw_frames\": true to replay them");
  }
  auto created = createSession(spec);
  if (!created.ok()) return created.error();
  const std::string target = created->id;
  auto fail = [&](const Error& e) {
    (void)deleteSession(target);
    return makeError(e.code, "replaying session " + id + ": " + e.message);
  };
  auto edges = statics(id);
  if (!edges.ok()) return fail(edges.error());
  if (!edges->transforms.empty()) {
    if (auto r = putStatics(target, *edges); !r.ok()) return fail(r.error());
  }
  auto stored_grid = store_->grid(id);
  if (!stored_grid.ok()) return fail(stored_grid.error());
  if (*stored_grid) {
    if (auto r = putGrid(target, (*stored_grid)->yaml, (*stored_grid)->image); !r.ok()) {
      return fail(r.error());
    }
  }
  if (const auto regions = (*source)->snapshot()->regions; !regions->empty()) {
    if (auto r = putRegions(target, proto::RegionList{regionsOf(*regions)}); !r.ok()) {
      return fail(r.error());
    }
  }
  std::uint32_t replayed = 0;
  for (std::uint32_t after = 0;;) {
    auto page = store_->frames(id, after, 100);
    if (!page.ok()) return fail(page.error());
    if (page->empty()) break;
    for (const FrameLogRow& e : *page) {
      after = e.sequence;
      auto raw = store_->rawParts(id, e.sequence);
      if (!raw.ok()) return fail(raw.error());
      proto::FrameParts parts;
      for (const auto& [name, bytes] : *raw) {
        if (name == "meta") parts.meta = bytes;
        if (name == "color") parts.colour = bytes;
        if (name == "depth") parts.depth = bytes;
        if (name == "cloud") parts.cloud = bytes;
        if (name == "masks") parts.masks = bytes;
      }
      // Frames of other clients may fill the queue for a moment: wait for room.
      for (;;) {
        auto r = postFrame(target, parts);
        if (r.ok()) break;
        if (r.error().code != ErrorCode::kUnavailable || stopping_) {
          return fail(makeError(r.error().code,
                                "frame " + std::to_string(e.sequence) + ": " + r.error().message));
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
      ++replayed;
    }
  }
  auto out = session(target);
  if (!out.ok()) return out.error();
  out->replayed_from = id;
  out->replayed_frames = replayed;
  return out;
}

proto::SessionList Service::listSessions() const {
  std::shared_lock lock(sessions_mutex_);
  std::vector<std::shared_ptr<Session>> all;
  for (const auto& [id, s] : sessions_) all.push_back(s);
  std::sort(all.begin(), all.end(), [](const auto& a, const auto& b) {
    return a->created_s != b->created_s ? a->created_s < b->created_s : a->id < b->id;
  });
  proto::SessionList list;
  for (const auto& s : all) {
    list.sessions.push_back(summaryOf(*s, *s->snapshot()));
    if (leases_) list.sessions.back().owner = options_.cluster.replica_id;
  }
  return list;
}

Result<proto::SessionDetails> Service::session(const std::string& id) const {
  auto s = find(id);
  if (!s.ok()) return s.error();
  const Session& session = **s;
  const auto snap = session.snapshot();
  proto::SessionDetails out;
  static_cast<proto::SessionSummary&>(out) = summaryOf(session, *snap);
  if (leases_) out.owner = options_.cluster.replica_id;
  out.spec = session.spec;
  out.grid = snap->planner != nullptr;
  out.robot_pose = snap->T_map_base;
  out.regions = regionsOf(*snap->regions);
  // Per-class counts for the legend: cells whose most likely class it is, at the export
  // threshold, and objects.
  std::map<std::string, std::pair<std::size_t, std::size_t>> counts;
  {
    std::shared_lock lock(session.map_mutex);
    const SemanticMap& map = session.mapping->map();
    std::vector<std::size_t> per_class(map.classNames().size(), 0);
    const auto threshold = static_cast<float>(map.options().min_probability);
    map.forEach([&](const VoxelKey&, const MapCell& c) {
      const int top = c.topSlot();
      if (top >= 0 && c.p[top] >= threshold) ++per_class[c.classes[top]];
    });
    for (std::size_t i = 0; i < per_class.size(); ++i) {
      if (per_class[i] > 0) counts[map.classNames()[i]].first = per_class[i];
    }
  }
  for (const SemanticObject& o : snap->objects) ++counts[o.class_name].second;
  const ClassRegistry registry = registryOf(session.settings);
  for (const auto& [name, c] : counts) {
    out.classes.push_back({name, toHexColour(registry.colourOf(name)), c.first,
                           static_cast<std::uint32_t>(c.second)});
  }
  return out;
}

Status Service::deleteSession(const std::string& id) {
  auto s = find(id);
  if (!s.ok()) return s.error();
  Turn turn((*s)->turns);
  turn.wait();
  if (Status st = (*s)->takesChanges(); !st.ok()) return st;
  if (Status st = store_->deleteSession(id); !st.ok()) return st;
  (*s)->deleted = true;
  {
    std::unique_lock lock(sessions_mutex_);
    sessions_.erase(id);
  }
  proto::NoticeEvent deleted;
  deleted.session = id;
  (*s)->events->publish("deleted", proto::toJson(deleted));
  (*s)->events->close();
  return {};
}

// ---------------------------------------------------------------------------------------------
// Static transforms and grid

Result<proto::Transforms> Service::putStatics(const std::string& id,
                                              const proto::Transforms& body) {
  auto s = find(id);
  if (!s.ok()) return s.error();
  Session& session = **s;
  Turn turn(session.turns);
  turn.wait();
  if (Status st = session.takesChanges(); !st.ok()) return st.error();
  {
    // All or nothing: the edges go into a copy of the tree first.
    std::shared_lock lock(session.map_mutex);
    FrameTree trial = session.mapping->frameTree();
    for (const FrameEdge& e : body.transforms) {
      if (Status st = trial.setStatic(e.parent, e.child, e.T_parent_child); !st.ok()) {
        return st.error();
      }
    }
  }
  if (Status st = store_->putStatics(id, body.transforms); !st.ok()) return st.error();
  {
    std::unique_lock lock(session.map_mutex);
    for (const FrameEdge& e : body.transforms) {
      // Checked on the trial tree above; the same edges cannot fail here.
      if (Status st = session.mapping->setStatic(e.parent, e.child, e.T_parent_child); !st.ok()) {
        return st.error();
      }
    }
  }
  return statics(id);
}

Result<proto::Transforms> Service::statics(const std::string& id) const {
  auto s = find(id);
  if (!s.ok()) return s.error();
  proto::Transforms out;
  std::shared_lock lock((*s)->map_mutex);
  for (const FrameEdge& e : (*s)->mapping->frameTree().edges()) {
    if (e.is_static) out.transforms.push_back(e);
  }
  return out;
}

Result<proto::GridInfo> Service::putGrid(const std::string& id, const std::string& yaml,
                                         const std::string& image) {
  auto s = find(id);
  if (!s.ok()) return s.error();
  auto grid = parseMapServer(yaml, image);
  if (!grid.ok()) return makeError(ErrorCode::kInvalidArgument, "grid: " + grid.error().message);
  Session& session = **s;
  Turn turn(session.turns);
  turn.wait();
  if (Status st = session.takesChanges(); !st.ok()) return st.error();
  if (Status st = store_->putGrid(id, GridRow{yaml, image}); !st.ok()) return st.error();
  const proto::GridInfo out{grid->width, grid->height, grid->resolution_m, grid->origin};
  {
    std::unique_lock lock(session.map_mutex);
    session.mapping->setGrid(std::move(*grid), session.settings.nav);
    session.publish();
  }
  session.events->publish("grid", proto::toJson(out));
  return out;
}

Result<GridRow> Service::grid(const std::string& id) const {
  auto s = find(id);
  if (!s.ok()) return s.error();
  const auto snap = (*s)->snapshot();
  if (!snap->planner) return notFound("session " + id + " has no occupancy grid");
  return GridRow{mapServerYaml(snap->planner->grid(), "grid.pgm"),
                 encodePgm(snap->planner->grid())};
}

std::shared_ptr<EventLog> Service::events(const std::string& id) const {
  auto s = find(id);
  return s.ok() ? (*s)->events : nullptr;
}

std::string Service::renderMetrics() {
  std::size_t cells = 0;
  std::size_t objects = 0;
  std::size_t sessions = 0;
  {
    std::shared_lock lock(sessions_mutex_);
    sessions = sessions_.size();
    for (const auto& [id, s] : sessions_) {
      const auto snap = s->snapshot();
      cells += snap->cells;
      objects += snap->objects.size();
    }
  }
  metrics_.set("semmap_sessions", "", static_cast<double>(sessions));
  metrics_.set("semmap_map_cells", "", static_cast<double>(cells));
  metrics_.set("semmap_objects", "", static_cast<double>(objects));
  metrics_.set("semmap_frames_in_flight", "", in_flight_.load());
  metrics_.set("semmap_frame_queue_limit", "", options_.queue_frames);
  return metrics_.render();
}

void Service::stop() {
  stopping_ = true;
  std::shared_lock lock(sessions_mutex_);
  for (const auto& [id, s] : sessions_) s->events->close();
}

void Service::drain(std::chrono::milliseconds timeout) {
  const auto until = Clock::now() + timeout;
  while (in_flight_ > 0 && Clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

}  // namespace semmap::server
