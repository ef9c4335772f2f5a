#include "service.h"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <future>
#include <random>
#include <sstream>
#include <thread>
#include <unordered_map>

#include "semmap/mapping/navigation.h"
#include "semmap/nav/occupancy_grid.h"

namespace semmap::server {

using namespace proto;  // the API's JSON forms

namespace {

using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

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

// Changes of one session apply in the order their tickets were taken.
class Turnstile {
 public:
  std::uint64_t take() {
    std::lock_guard lock(mutex_);
    return next_++;
  }
  void wait(std::uint64_t ticket) {
    std::unique_lock lock(mutex_);
    cv_.wait(lock, [&] { return serving_ == ticket; });
  }
  void done() {
    {
      std::lock_guard lock(mutex_);
      ++serving_;
    }
    cv_.notify_all();
  }

 private:
  std::mutex mutex_;
  std::condition_variable cv_;
  std::uint64_t next_ = 0;
  std::uint64_t serving_ = 0;
};

// One ticket: wait() for the turn; the destructor waits too if needed, then passes the turn on.
class Turn {
 public:
  explicit Turn(Turnstile& t) : t_(t), ticket_(t.take()) {}
  ~Turn() {
    wait();
    t_.done();
  }
  Turn(const Turn&) = delete;
  Turn& operator=(const Turn&) = delete;
  void wait() {
    if (!waited_) t_.wait(ticket_);
    waited_ = true;
  }

 private:
  Turnstile& t_;
  std::uint64_t ticket_;
  bool waited_ = false;
};

}  // namespace

// The threads frames are processed on, at a lower CPU priority than the request threads, so that
// queries are answered at once even when frames keep every core busy.
class FramePool {
 public:
  FramePool(int threads, int nice) {
    for (int i = 0; i < threads; ++i) {
      workers_.emplace_back([this, nice] {
        // Per thread on Linux; a failure (not permitted) leaves the default priority.
        if (nice != 0) ::setpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()), nice);
        run();
      });
    }
  }
  ~FramePool() {
    {
      std::lock_guard lock(mutex_);
      stopping_ = true;
    }
    cv_.notify_all();
    for (std::thread& t : workers_) t.join();
  }
  /// Queues `job`; `on_start` runs under the queue's lock just before the job, in queue order.
  void post(std::function<void()> on_start, std::function<void()> job) {
    {
      std::lock_guard lock(mutex_);
      jobs_.push_back({std::move(on_start), std::move(job)});
    }
    cv_.notify_one();
  }

 private:
  void run() {
    for (;;) {
      std::function<void()> job;
      {
        std::unique_lock lock(mutex_);
        cv_.wait(lock, [&] { return stopping_ || !jobs_.empty(); });
        if (jobs_.empty()) return;
        jobs_.front().first();
        job = std::move(jobs_.front().second);
        jobs_.pop_front();
      }
      job();
    }
  }
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<std::pair<std::function<void()>, std::function<void()>>> jobs_;
  std::vector<std::thread> workers_;
  bool stopping_ = false;
};

// What queries read without waiting for a frame: replaced as a whole after every change.
struct Snapshot {
  std::vector<SemanticObject> objects;
  std::optional<Eigen::Isometry3d> robot_pose;
  std::shared_ptr<const GridPlanner> planner;
  std::uint32_t frames = 0;
  std::size_t cells = 0;
  double last_stamp = 0.0;
};

struct Service::Session {
  std::string id;
  std::string name;
  double created = 0.0;
  SessionSpec spec;
  json spec_json;
  std::unique_ptr<MappingSession> mapping;
  std::shared_ptr<const ImageSegmenter> segmenter_2d;  ///< null without one
  mutable std::shared_mutex map_mutex;
  Turnstile turns;
  std::shared_ptr<const Snapshot> snapshot_;
  std::shared_ptr<EventLog> events = std::make_shared<EventLog>();
  std::atomic<bool> deleted{false};
  std::atomic<bool> broken{false};  // a failed commit could not be undone in memory
  double last_stamp = 0.0;
  // The stamps of the frame log: a frame whose stamp is there is a repeat (409). Read and
  // changed only by the frame holding the session's turn.
  std::unordered_map<double, std::uint32_t> stamps;  // stamp -> sequence

  std::shared_ptr<const Snapshot> snapshot() const { return std::atomic_load(&snapshot_); }
  // Call with map_mutex held (shared is enough).
  void publish() {
    auto s = std::make_shared<Snapshot>();
    s->objects = mapping->objects().objects();
    s->robot_pose = mapping->lastRobotPose();
    s->planner = mapping->sharedPlanner();
    s->frames = mapping->frames();
    s->cells = mapping->map().size();
    s->last_stamp = last_stamp;
    std::atomic_store(&snapshot_, std::shared_ptr<const Snapshot>(std::move(s)));
  }
};

// ---------------------------------------------------------------------------------------------
// Events

void EventLog::publish(const std::string& type, const json& data) {
  {
    std::lock_guard lock(mutex_);
    events_.push_back({next_id_++, type, data.dump()});
    if (events_.size() > kKept) events_.pop_front();
  }
  cv_.notify_all();
}

std::vector<EventLog::Event> EventLog::waitAfter(std::uint64_t after,
                                                 std::chrono::milliseconds timeout) {
  const json resync = {{"reason", "events were missed; fetch the session's state again"}};
  std::unique_lock lock(mutex_);
  if (after > next_id_ - 1) {
    // Newer than any id of this process (a clock set back across a restart).
    return {{next_id_ - 1, "resync", resync.dump()}};
  }
  cv_.wait_for(lock, timeout, [&] { return closed_ || next_id_ - 1 > after; });
  std::vector<Event> out;
  // Older than what is kept, which includes every id of an earlier run of the server: ids start
  // from the clock, so they grow across restarts.
  const std::uint64_t oldest = events_.empty() ? next_id_ : events_.front().id;
  if (after + 1 < oldest) out.push_back({oldest - 1, "resync", resync.dump()});
  for (const Event& e : events_) {
    if (e.id > after) out.push_back(e);
  }
  return out;
}

std::uint64_t EventLog::startId() {
  return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::microseconds>(
                                        std::chrono::system_clock::now().time_since_epoch())
                                        .count());
}

std::uint64_t EventLog::lastId() const {
  std::lock_guard lock(mutex_);
  return next_id_ - 1;
}

void EventLog::close() {
  {
    std::lock_guard lock(mutex_);
    closed_ = true;
  }
  cv_.notify_all();
}

bool EventLog::closed() const {
  std::lock_guard lock(mutex_);
  return closed_;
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
  if (service->options_.limits.temp_dir == ".")
    service->options_.limits.temp_dir = options.data_dir;
  // The models before the store: a model that cannot serve is an error at start, not at the
  // first frame.
  // OpenCV's pool is process wide: it is only resized when there are models to run in it.
  if (!options.segmenters_2d.empty()) setImageSegmenterThreads(options.dnn_threads);
  for (const auto& [name, o] : options.segmenters_2d) {
    auto segmenter = createOnnxSegmenter(o);
    if (!segmenter.ok()) {
      return makeError(segmenter.error().code,
                       "2D segmenter \"" + name + "\": " + segmenter.error().message);
    }
    service->segmenters_2d_[name] = std::move(*segmenter);
  }
  auto store = Store::open(options.data_dir + "/semmap.db", options.sync);
  if (!store.ok()) return store.error();
  service->store_ = std::move(*store);
  service->pool_ = std::make_unique<FramePool>(options.frame_workers, options.frame_nice);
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
  Metrics& m = service->metrics_;
  m.describe("semmap_frames_total", "counter", "Frames posted, by result (ok, rejected, failed).");
  m.describe("semmap_frame_stage_seconds", "histogram", "Time per stage of an accepted frame.");
  m.describe("semmap_http_requests_total", "counter", "HTTP requests by route and status.");
  m.describe("semmap_http_request_seconds", "histogram", "HTTP request latency by route.");
  m.describe("semmap_errors_total", "counter", "Error answers by error code.");
  m.describe("semmap_queue_rejections_total", "counter", "Frames refused with 503 (queue full).");
  m.describe("semmap_segment_2d_instances_total", "counter",
             "Instances found by the server's 2D segmenters, by segmenter.");
  for (const auto& [name, seg] : service->segmenters_2d_) {
    m.add("semmap_segment_2d_instances_total", "segmenter=\"" + labelValue(name) + "\"", 0.0);
  }
  m.add("semmap_frames_total", "result=\"ok\"", 0.0);
  m.add("semmap_queue_rejections_total", "", 0.0);
  return service;
}

Service::Service(ServiceOptions options) : options_(std::move(options)) {}

Service::~Service() {
  stop();
  pool_.reset();  // finishes the frames already admitted, before the store closes
}

Result<std::shared_ptr<Service::Session>> Service::load(const SessionRow& row) {
  const json spec_json = json::parse(row.spec, nullptr, false);
  auto spec = parseSessionSpec(spec_json);
  if (!spec.ok()) return spec.error();
  auto s = std::make_shared<Session>();
  s->id = row.id;
  s->name = row.name;
  s->created = row.created;
  s->spec = *spec;
  s->spec_json = toJson(*spec);
  auto mapping = MappingSession::create(spec->config, registryOf(*spec));
  if (!mapping.ok()) return mapping.error();
  s->mapping = std::move(*mapping);
  auto segmenter = segmenter2d(spec->segmenter_2d);
  if (!segmenter.ok()) return segmenter.error();
  s->segmenter_2d = *segmenter;
  auto statics = store_->statics(row.id);
  if (!statics.ok()) return statics.error();
  for (const FrameEdge& e : *statics) {
    if (Status st = s->mapping->setStatic(e.parent, e.child, e.T_parent_child); !st.ok()) {
      return st.error();
    }
  }
  auto grid = store_->grid(row.id);
  if (!grid.ok()) return grid.error();
  if (*grid) {
    auto g = parseMapServer((*grid)->first, (*grid)->second);
    if (!g.ok()) return g.error();
    s->mapping->setGrid(std::move(*g), spec->nav);
  }
  SemanticMap& map = s->mapping->map();
  if (Status st = store_->loadMap(row.id, map); !st.ok()) return st.error();
  map.restoreSequence(row.frames);
  auto objects = store_->objects(row.id);
  if (!objects.ok()) return objects.error();
  s->mapping->objects().restore(std::move(*objects), row.next_object_id);
  if (!row.robot_pose.empty()) {
    auto T = parseMatrix(json::parse(row.robot_pose, nullptr, false));
    if (!T.ok()) return T.error();
    s->mapping->restoreRobotPose(*T);
  }
  auto log = store_->frames(row.id, row.frames > 0 ? row.frames - 1 : 0, 1);
  if (log.ok() && !log->empty()) s->last_stamp = log->back().stamp;
  auto poses = store_->trajectory(row.id);
  if (!poses.ok()) return poses.error();
  for (const Store::Pose& p : *poses) s->stamps.emplace(p.stamp, p.sequence);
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

Result<std::shared_ptr<Service::Session>> Service::find(const std::string& id) const {
  std::shared_lock lock(sessions_mutex_);
  const auto it = sessions_.find(id);
  if (it == sessions_.end()) return notFound("no session with id \"" + id + "\"");
  return it->second;
}

// ---------------------------------------------------------------------------------------------
// Sessions

namespace {

json summary(const std::string& id, const std::string& name, double created, const Snapshot& s) {
  return {{"id", id},
          {"name", name},
          {"created", created},
          {"frames", s.frames},
          {"cells", s.cells},
          {"objects", s.objects.size()},
          {"last_stamp", s.last_stamp}};
}

}  // namespace

Result<json> Service::createSession(const json& body) {
  auto spec = parseSessionSpec(body);
  if (!spec.ok()) return spec.error();
  auto mapping = MappingSession::create(spec->config, registryOf(*spec));
  if (!mapping.ok()) return mapping.error();
  auto segmenter = segmenter2d(spec->segmenter_2d);
  if (!segmenter.ok()) return segmenter.error();
  auto s = std::make_shared<Session>();
  s->segmenter_2d = *segmenter;
  s->id = newSessionId();
  s->name = spec->name;
  s->created = unixNow();
  s->spec = *spec;
  s->spec_json = toJson(*spec);
  s->mapping = std::move(*mapping);
  s->publish();
  // The store's unique name decides between two creations of one name; queries of other
  // sessions do not wait for the insert.
  SessionRow row{s->id, s->name, s->created, s->spec_json.dump(), 0, 1, ""};
  if (Status st = store_->createSession(row); !st.ok()) return st.error();
  {
    std::unique_lock lock(sessions_mutex_);
    sessions_[s->id] = s;
  }
  auto out = session(s->id);
  return out;
}

Result<json> Service::replaySession(const std::string& id, const json& spec) {
  auto source = find(id);
  if (!source.ok()) return source.error();
  if (!(*source)->spec.keep_raw_frames) {
    return makeError(ErrorCode::kConflict, "session " + id +
                                               " keeps no raw frames; create sessions with "
                                               "\"keep_raw_frames\": true to replay them");
  }
  auto created = createSession(spec);
  if (!created.ok()) return created.error();
  const std::string target = (*created)["id"];
  auto fail = [&](const Error& e) {
    (void)deleteSession(target);
    return makeError(e.code, "replaying session " + id + ": " + e.message);
  };
  auto statics_json = statics(id);
  if (!statics_json.ok()) return fail(statics_json.error());
  if (!(*statics_json)["transforms"].empty()) {
    if (auto r = putStatics(target, *statics_json); !r.ok()) return fail(r.error());
  }
  auto stored_grid = store_->grid(id);
  if (!stored_grid.ok()) return fail(stored_grid.error());
  if (*stored_grid) {
    if (auto r = putGrid(target, (*stored_grid)->first, (*stored_grid)->second); !r.ok()) {
      return fail(r.error());
    }
  }
  std::size_t replayed = 0;
  for (std::uint32_t after = 0;;) {
    auto page = store_->frames(id, after, 100);
    if (!page.ok()) return fail(page.error());
    if (page->empty()) break;
    for (const Store::FrameLogEntry& e : *page) {
      after = e.sequence;
      auto raw = store_->rawParts(id, e.sequence);
      if (!raw.ok()) return fail(raw.error());
      FrameParts parts;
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
  (*out)["replayed_from"] = id;
  (*out)["replayed_frames"] = replayed;
  return out;
}

json Service::listSessions() const {
  json list = json::array();
  std::shared_lock lock(sessions_mutex_);
  std::vector<std::shared_ptr<Session>> all;
  for (const auto& [id, s] : sessions_) all.push_back(s);
  std::sort(all.begin(), all.end(), [](const auto& a, const auto& b) {
    return a->created != b->created ? a->created < b->created : a->id < b->id;
  });
  for (const auto& s : all) list.push_back(summary(s->id, s->name, s->created, *s->snapshot()));
  return {{"sessions", list}};
}

Result<json> Service::session(const std::string& id) const {
  auto s = find(id);
  if (!s.ok()) return s.error();
  const Session& session = **s;
  const auto snap = session.snapshot();
  json out = summary(session.id, session.name, session.created, *snap);
  out["spec"] = session.spec_json;
  out["grid"] = snap->planner != nullptr;
  out["robot_pose"] = snap->robot_pose ? toJson(*snap->robot_pose) : json(nullptr);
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
  json classes = json::array();
  const ClassRegistry registry = registryOf(session.spec);
  for (const auto& [name, c] : counts) {
    classes.push_back({{"name", name},
                       {"colour", toHexColour(registry.colourOf(name))},
                       {"voxels", c.first},
                       {"objects", c.second}});
  }
  out["classes"] = classes;
  return out;
}

Status Service::deleteSession(const std::string& id) {
  auto s = find(id);
  if (!s.ok()) return s.error();
  Turn turn((*s)->turns);
  turn.wait();
  if ((*s)->deleted) return notFound("no session with id \"" + id + "\"");
  if (Status st = store_->deleteSession(id); !st.ok()) return st;
  (*s)->deleted = true;
  {
    std::unique_lock lock(sessions_mutex_);
    sessions_.erase(id);
  }
  (*s)->events->publish("deleted", json{{"session", id}});
  (*s)->events->close();
  return {};
}

// ---------------------------------------------------------------------------------------------
// Static transforms and grid

Result<json> Service::putStatics(const std::string& id, const json& body) {
  auto s = find(id);
  if (!s.ok()) return s.error();
  if (!body.is_object() || !body.contains("transforms") || !body["transforms"].is_array()) {
    return makeError(ErrorCode::kInvalidArgument,
                     "the body must be {\"transforms\": [{\"parent\", \"child\", "
                     "\"translation\", \"rotation\"}, ...]}");
  }
  const json& list = body["transforms"];
  if (list.size() > 64) return makeError(ErrorCode::kTooLarge, "more than 64 static transforms");
  std::vector<FrameEdge> edges;
  for (std::size_t i = 0; i < list.size(); ++i) {
    auto e = parseEdge(list[i], "transforms[" + std::to_string(i) + "]");
    if (!e.ok()) return e.error();
    edges.push_back(*e);
  }
  Session& session = **s;
  Turn turn(session.turns);
  turn.wait();
  if (session.deleted) return notFound("no session with id \"" + id + "\"");
  {
    // All or nothing: the edges go into a copy of the tree first.
    std::shared_lock lock(session.map_mutex);
    FrameTree trial = session.mapping->frameTree();
    for (const FrameEdge& e : edges) {
      if (Status st = trial.setStatic(e.parent, e.child, e.T_parent_child); !st.ok()) {
        return st.error();
      }
    }
  }
  if (Status st = store_->putStatics(id, edges); !st.ok()) return st.error();
  {
    std::unique_lock lock(session.map_mutex);
    for (const FrameEdge& e : edges) {
      // Checked on the trial tree above; the same edges cannot fail here.
      if (Status st = session.mapping->setStatic(e.parent, e.child, e.T_parent_child); !st.ok()) {
        return st.error();
      }
    }
  }
  return statics(id);
}

Result<json> Service::statics(const std::string& id) const {
  auto s = find(id);
  if (!s.ok()) return s.error();
  json list = json::array();
  std::shared_lock lock((*s)->map_mutex);
  for (const FrameEdge& e : (*s)->mapping->frameTree().edges()) {
    if (e.is_static) list.push_back(toJson(e));
  }
  return json{{"transforms", list}};
}

Result<json> Service::putGrid(const std::string& id, const std::string& yaml,
                              const std::string& image) {
  auto s = find(id);
  if (!s.ok()) return s.error();
  auto grid = parseMapServer(yaml, image);
  if (!grid.ok()) return makeError(ErrorCode::kInvalidArgument, "grid: " + grid.error().message);
  Session& session = **s;
  Turn turn(session.turns);
  turn.wait();
  if (session.deleted) return notFound("no session with id \"" + id + "\"");
  if (Status st = store_->putGrid(id, yaml, image); !st.ok()) return st.error();
  const json out = {{"width", grid->width},
                    {"height", grid->height},
                    {"resolution", grid->resolution_m},
                    {"origin", {grid->origin.x(), grid->origin.y(), grid->origin.z()}}};
  {
    std::unique_lock lock(session.map_mutex);
    session.mapping->setGrid(std::move(*grid), session.spec.nav);
    session.publish();
  }
  session.events->publish("grid", out);
  return out;
}

Result<std::pair<std::string, std::string>> Service::grid(const std::string& id) const {
  auto s = find(id);
  if (!s.ok()) return s.error();
  const auto snap = (*s)->snapshot();
  if (!snap->planner) return notFound("session " + id + " has no occupancy grid");
  return std::pair(mapServerYaml(snap->planner->grid(), "grid.pgm"),
                   encodePgm(snap->planner->grid()));
}

// ---------------------------------------------------------------------------------------------
// Frames

namespace {

// Decrements a counter on scope exit.
struct InFlight {
  std::atomic<int>& n;
  ~InFlight() { --n; }
};

json frameEvent(const FrameResult& r, double stamp, const Snapshot& snap) {
  json detections = json::array();
  for (const DetectionResult& d : r.detections) {
    if (!d.dropped_reason.empty()) continue;
    detections.push_back({{"class", d.class_name},
                          {"score", d.score},
                          {"centroid", toJson(d.centroid_map)},
                          {"box", toJson(d.box_map)}});
  }
  return {{"sequence", r.sequence},
          {"stamp", stamp},
          {"robot_pose", snap.robot_pose ? toJson(*snap.robot_pose) : json(nullptr)},
          {"T_map_sensor", toJson(r.T_map_sensor)},
          {"detections", detections},
          {"cells", snap.cells},
          {"objects", snap.objects.size()}};
}

// The cells a change touched, as the viewer draws them: set (at or above the export threshold)
// or removed.
json mapEvent(const SemanticMap& map, std::vector<std::uint64_t> keys, std::uint32_t sequence) {
  std::sort(keys.begin(), keys.end());
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
  json set = json::array();
  json removed = json::array();
  const auto threshold = static_cast<float>(map.options().min_probability);
  for (std::uint64_t packed : keys) {
    const VoxelKey k = unpackVoxelKey(packed);
    const MapCell* c = map.find(k);
    const int top = c ? c->topSlot() : -1;
    if (top >= 0 && c->p[top] >= threshold) {
      set.push_back({k.x, k.y, k.z, map.className(c->classes[top]), c->p[top]});
    } else {
      removed.push_back({k.x, k.y, k.z});
    }
  }
  return {{"sequence", sequence},
          {"voxel_m", map.options().voxel_m},
          {"set", set},
          {"removed", removed}};
}

json objectsJson(const std::vector<SemanticObject>& objects) {
  json list = json::array();
  for (const SemanticObject& o : objects) list.push_back(toJson(o));
  return list;
}

// A pose as the store keeps it, in the API's form.
json storedPose(const std::string& text) {
  auto T = parseMatrix(json::parse(text, nullptr, false));
  return T.ok() ? toJson(*T) : json(nullptr);
}

}  // namespace

Result<json> Service::postFrame(const std::string& id, const FrameParts& parts) {
  const auto start = Clock::now();
  auto reject = [&](const Error& e) {
    metrics_.add("semmap_frames_total", "result=\"rejected\"");
    return e;
  };
  auto s = find(id);
  if (!s.ok()) return reject(s.error());
  if (stopping_) return reject(makeError(ErrorCode::kUnavailable, "the server is stopping"));
  if (in_flight_.fetch_add(1) >= options_.queue_frames) {
    --in_flight_;
    metrics_.add("semmap_queue_rejections_total", "");
    return reject(makeError(ErrorCode::kUnavailable, "the frame queue is full (" +
                                                         std::to_string(options_.queue_frames) +
                                                         " frames); retry later"));
  }
  InFlight in_flight{in_flight_};
  Session& session = **s;
  // The frame runs on a frame worker: its ticket is taken in the order the workers start jobs,
  // so that no worker waits for a frame still queued behind it.
  std::unique_ptr<Turn> turn;
  auto work = [&]() -> Result<json> {
    // Decoding runs in parallel with the frames ahead of this one.
    auto decoded = decodeFrame(parts, options_.limits);
    const double decode_ms = msSince(start);
    if (!decoded.ok()) return reject(decoded.error());
    FrameInput* input = &decoded->input;
    // The session's 2D segmenter, for a frame without instances; in parallel with the frames
    // ahead of this one, like the decoding.
    json segmented_2d;
    double segment_2d_ms = -1.0;
    if (session.segmenter_2d && !decoded->has_instances) {
      if (input->cloud.colours.empty()) {
        return reject(makeError(ErrorCode::kInvalidArgument,
                                "session " + id + " segments frames without instances with \"" +
                                    session.spec.segmenter_2d +
                                    "\": such a frame needs the color part (or an RGB cloud)"));
      }
      const auto t0 = Clock::now();
      auto image_seg = session.segmenter_2d->segment(
          ColourImage{input->cloud.width, input->cloud.height, input->cloud.colours});
      segment_2d_ms = msSince(t0);
      if (!image_seg.ok()) {
        metrics_.add("semmap_frames_total", "result=\"failed\"");
        return makeError(ErrorCode::kInternal, "2D segmentation with \"" +
                                                   session.spec.segmenter_2d +
                                                   "\": " + image_seg.error().message);
      }
      if (image_seg->instances.size() > options_.limits.max_instances) {
        image_seg->instances.resize(options_.limits.max_instances);  // the highest scores
      }
      input->mask = toInstanceMask(*image_seg);
      json found = json::array();
      for (std::size_t k = 0; k < image_seg->instances.size(); ++k) {
        const ImageInstance& i = image_seg->instances[k];
        found.push_back({{"id", k + 1},
                         {"class", i.class_name},
                         {"score", i.score},
                         {"box",
                          {i.box.u_min, i.box.v_min, i.box.u_max - i.box.u_min + 1,
                           i.box.v_max - i.box.v_min + 1}},
                         {"pixels", i.area()}});
      }
      metrics_.add("semmap_segment_2d_instances_total",
                   "segmenter=\"" + labelValue(session.spec.segmenter_2d) + "\"",
                   static_cast<double>(found.size()));
      segmented_2d = {{"segmenter", session.spec.segmenter_2d}, {"instances", found}};
    }
    turn->wait();
    if (session.deleted) return reject(notFound("no session with id \"" + id + "\""));
    if (session.broken) {
      return reject(makeError(
          ErrorCode::kUnavailable,
          "session " + id + " could not be stored; it takes frames again after a restart"));
    }
    // A repeat, e.g. a frame sent again by a client that lost the first answer: taken once.
    if (const auto held = session.stamps.find(input->stamp); held != session.stamps.end()) {
      return reject(
          makeError(ErrorCode::kConflict, "session " + id + " already holds a frame with stamp " +
                                              dumpSafe(json(input->stamp)) + " (sequence " +
                                              std::to_string(held->second) + ")"));
    }

    // Segmentation reads the session only: readers go on meanwhile. This frame holds the
    // session's turn, so nothing changes the session between prepare and apply.
    std::shared_lock segmenting(session.map_mutex);
    auto prepared = session.mapping->prepare(*input);
    segmenting.unlock();
    if (!prepared.ok()) {
      // A frame naming frames the tree does not have is a bad frame, not a missing resource.
      Error e = prepared.error();
      if (e.code == ErrorCode::kNotFound) e.code = ErrorCode::kInvalidArgument;
      return reject(e);
    }
    std::unique_lock write(session.map_mutex);
    auto result = session.mapping->apply(std::move(*prepared));
    if (!result.ok()) return reject(result.error());
    const SemanticMap::Touched touched = session.mapping->map().takeTouched();
    write.unlock();

    // The store reads the map: shared, so that queries go on; no other change can start, as this
    // one still holds the session's turn.
    std::shared_lock read(session.map_mutex);
    json answer = toJson(*result);
    answer["stamp"] = input->stamp;
    answer["times_ms"] = {{"decode", decode_ms},
                          {"segmentation", result->times.segmentation_ms},
                          {"fusion", result->times.fusion_ms},
                          {"objects", result->times.objects_ms}};
    if (segment_2d_ms >= 0.0) {
      answer["times_ms"]["segment_2d"] = segment_2d_ms;
      answer["segmented_2d"] = segmented_2d;
    }
    FrameRecord record;
    record.sequence = result->sequence;
    record.stamp = input->stamp;
    record.received = unixNow();
    record.meta = parts.meta;
    record.result = answer.dump();
    record.robot_pose = matrixJson(*session.mapping->lastRobotPose()).dump();
    if (session.spec.keep_raw_frames) {
      for (const auto& [name, bytes] :
           {std::pair{"meta", &parts.meta}, std::pair{"color", &parts.colour},
            std::pair{"depth", &parts.depth}, std::pair{"cloud", &parts.cloud},
            std::pair{"masks", &parts.masks}}) {
        if (!bytes->empty()) record.raw_parts.emplace_back(name, *bytes);
      }
    }
    const auto store_start = Clock::now();
    const ObjectTracker& tracker = session.mapping->objects();
    Status stored = store_->commitFrame(id, record, session.mapping->map(), touched,
                                        tracker.objects(), tracker.nextId());
    const double store_ms = msSince(store_start);
    if (!stored.ok()) {
      // The map in memory is ahead of the disk: bring the session back as stored.
      read.unlock();
      metrics_.add("semmap_frames_total", "result=\"failed\"");
      bool restored = false;
      auto rows = store_->sessions();
      if (rows.ok()) {
        for (const SessionRow& row : *rows) {
          if (row.id != id) continue;
          auto again = load(row);
          if (!again.ok()) break;
          std::unique_lock lock(session.map_mutex);
          session.mapping = std::move((*again)->mapping);
          session.last_stamp = (*again)->last_stamp;
          session.stamps = std::move((*again)->stamps);
          session.publish();
          restored = true;
        }
      }
      // Memory that cannot be brought back to the disk's state takes no more changes: a later
      // frame would store only its own cells on top of this one's.
      if (!restored) session.broken = true;
      return makeError(ErrorCode::kIo, "the frame could not be stored: " + stored.error().message);
    }
    session.last_stamp = input->stamp;
    session.stamps.emplace(input->stamp, result->sequence);
    session.publish();
    const auto snap = session.snapshot();
    // Every frame has its events, so that a client resuming with Last-Event-ID learns of
    // each; the cells of a map event are listed only while someone listens (a resuming client
    // that finds "omitted" fetches the map).
    session.events->publish("frame", frameEvent(*result, input->stamp, *snap));
    if (session.events->listeners > 0) {
      session.events->publish("map",
                              mapEvent(session.mapping->map(), touched.keys, result->sequence));
    } else {
      session.events->publish("map", json{{"sequence", result->sequence}, {"omitted", true}});
    }
    session.events->publish(
        "objects", json{{"sequence", result->sequence}, {"objects", objectsJson(snap->objects)}});
    read.unlock();

    const double total_ms = msSince(start);
    answer["times_ms"]["store"] = store_ms;
    answer["times_ms"]["total"] = total_ms;
    answer["objects"] = snap->objects.size();
    metrics_.add("semmap_frames_total", "result=\"ok\"");
    for (const auto& [stage, ms] :
         {std::pair{"decode", decode_ms}, std::pair{"segmentation", result->times.segmentation_ms},
          std::pair{"fusion", result->times.fusion_ms},
          std::pair{"objects", result->times.objects_ms}, std::pair{"store", store_ms},
          std::pair{"total", total_ms}}) {
      metrics_.observe("semmap_frame_stage_seconds", std::string("stage=\"") + stage + "\"",
                       ms / 1000.0);
    }
    if (segment_2d_ms >= 0.0) {
      metrics_.observe("semmap_frame_stage_seconds", "stage=\"segment_2d\"",
                       segment_2d_ms / 1000.0);
    }
    return answer;
  };
  // Shared with the job: the worker may still be inside set_value when this thread returns.
  auto done = std::make_shared<std::promise<Result<json>>>();
  pool_->post([&] { turn = std::make_unique<Turn>(session.turns); },
              [&work, done] {
                try {
                  done->set_value(work());
                } catch (const std::exception& e) {
                  done->set_value(makeError(ErrorCode::kInternal, e.what()));
                }
              });
  return done->get_future().get();
}

Result<json> Service::frames(const std::string& id, std::uint32_t after,
                             std::uint32_t limit) const {
  if (!find(id).ok()) return find(id).error();
  auto log = store_->frames(id, after, std::min<std::uint32_t>(limit, 1000));
  if (!log.ok()) return log.error();
  json list = json::array();
  for (const Store::FrameLogEntry& e : *log) {
    list.push_back({{"sequence", e.sequence},
                    {"stamp", e.stamp},
                    {"received", e.received},
                    {"robot_pose", storedPose(e.robot_pose)},
                    {"raw", e.has_raw}});
  }
  return json{{"frames", list}};
}

Result<json> Service::frame(const std::string& id, std::uint32_t sequence) const {
  if (!find(id).ok()) return find(id).error();
  auto log = store_->frames(id, sequence - 1, 1);
  if (!log.ok()) return log.error();
  if (sequence == 0 || log->empty() || log->front().sequence != sequence) {
    return notFound("session " + id + " has no frame " + std::to_string(sequence));
  }
  const Store::FrameLogEntry& e = log->front();
  return json{{"sequence", e.sequence},
              {"stamp", e.stamp},
              {"received", e.received},
              {"meta", json::parse(e.meta, nullptr, false)},
              {"result", json::parse(e.result, nullptr, false)},
              {"robot_pose", storedPose(e.robot_pose)},
              {"raw", e.has_raw}};
}

Result<json> Service::trajectory(const std::string& id) const {
  if (!find(id).ok()) return find(id).error();
  auto poses = store_->trajectory(id);
  if (!poses.ok()) return poses.error();
  json list = json::array();
  for (const Store::Pose& p : *poses) {
    json pose = storedPose(p.robot_pose);
    pose["sequence"] = p.sequence;
    pose["stamp"] = p.stamp;
    list.push_back(pose);
  }
  return json{{"frame_id", "map"}, {"poses", list}};
}

// ---------------------------------------------------------------------------------------------
// Map export and import

Result<MapExport> Service::exportMap(const std::string& id, const std::string& format,
                                     const ExportFilter& filter) const {
  auto s = find(id);
  if (!s.ok()) return s.error();
  ExportResult (*exporter)(const SemanticMap&, const ExportFilter&) = nullptr;
  std::string type = "application/octet-stream";
  if (format == "ot") {
    exporter = exportColorOcTree;
  } else if (format == "bt") {
    exporter = exportBinaryOcTree;
  } else if (format == "ply") {
    exporter = exportPly;
  } else if (format == "json") {
    exporter = exportJson;
    type = "application/json";
  } else {
    return makeError(ErrorCode::kInvalidArgument, "format must be ot, bt, ply, json or voxels");
  }
  std::shared_lock lock((*s)->map_mutex);
  ExportResult r = exporter((*s)->mapping->map(), filter);
  return MapExport{std::move(r.bytes), type, r.cells};
}

Result<MapExport> Service::exportVoxels(const std::string& id, const ExportFilter& filter,
                                        std::optional<std::uint64_t> after,
                                        std::size_t limit) const {
  auto s = find(id);
  if (!s.ok()) return s.error();
  std::shared_lock lock((*s)->map_mutex);
  ExportResult r = exportVoxelPage((*s)->mapping->map(), filter, after, limit);
  return MapExport{std::move(r.bytes), "application/octet-stream", r.cells};
}

Result<json> Service::importMap(const std::string& id, const std::string& bytes,
                                const std::string& default_class) {
  auto s = find(id);
  if (!s.ok()) return s.error();
  Session& session = **s;
  Turn turn(session.turns);
  turn.wait();
  if (session.deleted) return notFound("no session with id \"" + id + "\"");
  SemanticMap fresh = [&] {
    std::shared_lock lock(session.map_mutex);
    const SemanticMap& old = session.mapping->map();
    SemanticMap m(old.options(), old.registry());
    // The session's classes first, so that their colours (configured or derived from the name)
    // name them again when an export of this session comes back.
    for (const std::string& name : old.classNames()) m.classId(name);
    return m;
  }();
  auto cells = importOcTree(fresh, bytes, default_class);
  if (!cells.ok()) return cells.error();
  std::unique_lock write(session.map_mutex);
  // The old state, kept until the store has the new one.
  SemanticMap old_map = session.mapping->map();
  const std::vector<SemanticObject> old_objects = session.mapping->objects().objects();
  const std::uint32_t old_next = session.mapping->objects().nextId();
  const std::uint32_t sequence = session.mapping->frames();
  fresh.restoreSequence(sequence);
  session.mapping->map() = std::move(fresh);
  session.mapping->objects().restore({}, old_next);
  session.mapping->objects().update(session.mapping->map(), sequence, session.last_stamp);
  session.mapping->map().takeTouched();
  const ObjectTracker& tracker = session.mapping->objects();
  if (Status st =
          store_->replaceMap(id, session.mapping->map(), tracker.objects(), tracker.nextId());
      !st.ok()) {
    session.mapping->map() = std::move(old_map);
    session.mapping->objects().restore(old_objects, old_next);
    session.mapping->map().takeTouched();
    return st.error();
  }
  session.publish();
  const auto snap = session.snapshot();
  write.unlock();
  session.events->publish("reset", json{{"reason", "map imported"}, {"cells", snap->cells}});
  session.events->publish("objects",
                          json{{"sequence", sequence}, {"objects", objectsJson(snap->objects)}});
  return json{{"cells", *cells}, {"objects", snap->objects.size()}};
}

// ---------------------------------------------------------------------------------------------
// Queries

Result<json> Service::objects(const std::string& id, const ObjectFilter& filter) const {
  auto s = find(id);
  if (!s.ok()) return s.error();
  const auto snap = (*s)->snapshot();
  return json{{"frame_id", "map"},
              {"sequence", snap->frames},
              {"objects", objectsJson(filterObjects(snap->objects, filter))}};
}

Result<json> Service::object(const std::string& id, std::uint32_t object) const {
  auto s = find(id);
  if (!s.ok()) return s.error();
  const auto snap = (*s)->snapshot();
  for (const SemanticObject& o : snap->objects) {
    if (o.id == object) return toJson(o);
  }
  return notFound("session " + id + " has no object " + std::to_string(object));
}

namespace {

Result<Eigen::Vector3f> startPoint(const Snapshot& snap,
                                   const std::optional<Eigen::Vector3f>& from) {
  if (from) return *from;
  if (!snap.robot_pose) {
    return makeError(ErrorCode::kInvalidArgument,
                     "the session has no robot pose yet; give from=x,y,z");
  }
  return Eigen::Vector3f(snap.robot_pose->translation().cast<float>());
}

}  // namespace

namespace {

// The nearest object of the class from `start`, by path on the grid when there is one.
Result<NearestAnswer> nearestFrom(const Snapshot& snap, const std::string& class_name,
                                  const Eigen::Vector3f& start, float min_confidence,
                                  const std::string& id) {
  NearestQuery q;
  q.class_name = class_name;
  q.from = start;
  q.min_confidence = min_confidence;
  q.planner = snap.planner.get();
  auto answer = semmap::nearest(snap.objects, q);
  if (!answer.ok()) return answer.error();
  if (!*answer) {
    return notFound("no " + std::string(q.planner ? "reachable " : "") + "object of class \"" +
                    normalizeClassName(class_name) + "\" in session " + id);
  }
  return **answer;
}

}  // namespace

Result<json> Service::nearest(const std::string& id, const std::string& class_name,
                              const std::optional<Eigen::Vector3f>& from,
                              float min_confidence) const {
  auto s = find(id);
  if (!s.ok()) return s.error();
  const auto snap = (*s)->snapshot();
  auto start = startPoint(*snap, from);
  if (!start.ok()) return start.error();
  auto answer = nearestFrom(*snap, class_name, *start, min_confidence, id);
  if (!answer.ok()) return answer.error();
  json out = {{"frame_id", "map"},
              {"from", toJson(*start)},
              {"object", toJson(answer->object)},
              {"distance_m", answer->distance_m},
              {"metric", snap->planner ? "path" : "euclidean"}};
  if (answer->path_length_m) out["path_length_m"] = *answer->path_length_m;
  return out;
}

Result<json> Service::goal(const std::string& id, const std::string& class_name,
                           std::uint32_t object, const std::optional<Eigen::Vector3f>& from) const {
  auto s = find(id);
  if (!s.ok()) return s.error();
  const auto snap = (*s)->snapshot();
  auto start = startPoint(*snap, from);
  if (!start.ok()) return start.error();
  std::optional<SemanticObject> target;
  if (object != 0) {
    for (const SemanticObject& o : snap->objects) {
      if (o.id == object) target = o;
    }
    if (!target) return notFound("session " + id + " has no object " + std::to_string(object));
  } else {
    auto answer = nearestFrom(*snap, class_name, *start, 0.0f, id);
    if (!answer.ok()) return answer.error();
    target = answer->object;
  }
  auto g = goalNear(*target, start->head<2>().cast<double>(), snap->planner.get(), (*s)->spec.nav);
  if (!g.ok()) return g.error();
  const Eigen::Quaterniond q(Eigen::AngleAxisd(g->yaw, Eigen::Vector3d::UnitZ()));
  return json{{"frame_id", "map"},
              {"object", toJson(*target)},
              {"goal",
               {{"position", {g->position.x(), g->position.y(), g->position.z()}},
                {"yaw", g->yaw},
                {"orientation", {q.x(), q.y(), q.z(), q.w()}},
                {"path_length_m", g->path_length_m},
                {"clearance_m", g->clearance_m}}},
              {"checked_against_grid", snap->planner != nullptr}};
}

Result<json> Service::at(const std::string& id, const Eigen::Vector3f& p) const {
  auto s = find(id);
  if (!s.ok()) return s.error();
  std::shared_lock lock((*s)->map_mutex);
  const PointQuery q = queryPoint((*s)->mapping->map(), p);
  json classes = json::array();
  for (const auto& [name, prob] : q.classes) classes.push_back({{"class", name}, {"p", prob}});
  json out = {{"frame_id", "map"},      {"point", toJson(p)}, {"key", {q.key.x, q.key.y, q.key.z}},
              {"occupied", q.occupied}, {"classes", classes}, {"object", nullptr}};
  if (q.object != 0) {
    if (const SemanticObject* o = (*s)->mapping->objects().find(q.object))
      out["object"] = toJson(*o);
  }
  return out;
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
