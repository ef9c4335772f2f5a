#pragma once
// The service behind the HTTP routes: the sessions, each with its mapping pipeline, kept in the
// store, and the queries on them. Knows nothing of HTTP; every call returns JSON or an Error
// whose code the routes turn into a status.
//
// Concurrency. Sessions are independent. Within one session every change (frame, static
// transform, grid, import, deletion) takes a ticket when it arrives and applies when its turn
// comes, so that changes apply in arrival order while the decoding of posted images runs in
// parallel. A change holds the session's map exclusively only while it fuses, and shared while it
// is written to the store; queries of objects and nearest read an immutable snapshot published
// after each change and never wait for a frame. Frames beyond the queue limit are refused with
// kUnavailable (503) at once.

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <shared_mutex>
#include <string>
#include <vector>

#include "frame_request.h"
#include "metrics.h"
#include "semmap/mapping/map_io.h"
#include "semmap/proto/wire.h"
#include "semmap/segmentation/image_segmenter.h"
#include "store.h"

namespace semmap::server {

using nlohmann::json;

struct ServiceOptions {
  std::string data_dir = "semmap-data";  ///< holds semmap.db
  SyncMode sync = SyncMode::kFull;
  int queue_frames = 16;  ///< frames accepted but not answered, over all sessions
  int frame_workers = 2;  ///< threads that decode and fuse frames (sessions run in parallel)
  /// Nice value of the frame workers: above the request threads', so that queries never wait
  /// for a core while frames are being fused.
  int frame_nice = 10;
  FrameLimits limits;
  /// The 2D segmenters sessions may name (SessionSpec::segmenter_2d), by name; every model is
  /// loaded and checked when the service opens.
  std::map<std::string, OnnxSegmenterOptions> segmenters_2d;
  /// Threads one 2D segmentation may use (OpenCV's pool, process wide, set only when there are
  /// segmenters); with frame_workers, this bounds the cores the models take from queries. 0
  /// lets OpenCV take every core.
  int dnn_threads = 1;
};

/// A session's server-sent events: the last ones kept, each with an increasing id.
class EventLog {
 public:
  struct Event {
    std::uint64_t id = 0;
    std::string type;
    std::string data;  ///< JSON
  };
  void publish(const std::string& type, const json& data);
  /// Waits up to `timeout` for events after `after`; returns them (empty on timeout). When
  /// `after` is older than the events kept, the first one returned has type "resync".
  std::vector<Event> waitAfter(std::uint64_t after, std::chrono::milliseconds timeout);
  std::uint64_t lastId() const;
  /// Wakes every waiter for good (the session was deleted or the server stops).
  void close();
  bool closed() const;
  /// Whether anyone listens: events with large payloads are built only then.
  std::atomic<int> listeners{0};

 private:
  static constexpr std::size_t kKept = 256;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<Event> events_;
  // Ids start at the clock's microseconds when the log is made, so that ids of a later run of
  // the server are above every id of an earlier one (and stay below 2^53, exact in JavaScript).
  std::uint64_t next_id_ = startId();
  static std::uint64_t startId();
  bool closed_ = false;
};

/// Exported map bytes with their media type.
struct MapExport {
  std::string bytes;
  std::string content_type;
  std::size_t cells = 0;
};

class FramePool;

class Service {
 public:
  /// Opens the store in options.data_dir and brings back every session in it.
  static Result<std::unique_ptr<Service>> open(const ServiceOptions& options);
  ~Service();

  Result<json> createSession(const json& spec);
  /// Creates a session from `spec` and feeds it the raw frames, static transforms and grid of
  /// session `id` (which must keep raw frames): the same recording fused with other parameters.
  Result<json> replaySession(const std::string& id, const json& spec);
  json listSessions() const;
  Result<json> session(const std::string& id) const;
  Status deleteSession(const std::string& id);

  /// body: {"transforms": [{"parent", "child", "translation", "rotation"}, ...]}.
  Result<json> putStatics(const std::string& id, const json& body);
  Result<json> statics(const std::string& id) const;

  /// A ROS map_server grid: YAML text and the image it names.
  Result<json> putGrid(const std::string& id, const std::string& yaml, const std::string& image);
  /// {yaml (its image named grid.pgm), PGM bytes}.
  Result<std::pair<std::string, std::string>> grid(const std::string& id) const;

  /// Decodes, segments, fuses and stores one frame; the answer lists its detections and times.
  Result<json> postFrame(const std::string& id, const FrameParts& parts);
  Result<json> frames(const std::string& id, std::uint32_t after, std::uint32_t limit) const;
  Result<json> frame(const std::string& id, std::uint32_t sequence) const;
  /// The robot's poses, one per frame.
  Result<json> trajectory(const std::string& id) const;

  /// format: ot, bt, ply or json.
  Result<MapExport> exportMap(const std::string& id, const std::string& format,
                              const ExportFilter& filter) const;
  /// One page of the viewer's binary voxels (exportVoxelPage): at most `limit` cells after the
  /// cursor `after`.
  Result<MapExport> exportVoxels(const std::string& id, const ExportFilter& filter,
                                 std::optional<std::uint64_t> after, std::size_t limit) const;
  /// Replaces the session's map with a .ot/.bt tree; its objects are regrouped.
  Result<json> importMap(const std::string& id, const std::string& bytes,
                         const std::string& default_class);

  Result<json> objects(const std::string& id, const ObjectFilter& filter) const;
  Result<json> object(const std::string& id, std::uint32_t object) const;
  /// From `from`, or the robot's latest pose when unset.
  Result<json> nearest(const std::string& id, const std::string& class_name,
                       const std::optional<Eigen::Vector3f>& from, float min_confidence) const;
  /// A goal next to object `object`, or next to the nearest of `class_name` when object is 0.
  Result<json> goal(const std::string& id, const std::string& class_name, std::uint32_t object,
                    const std::optional<Eigen::Vector3f>& from) const;
  Result<json> at(const std::string& id, const Eigen::Vector3f& p) const;

  /// The session's event log, or nullptr for an unknown session.
  std::shared_ptr<EventLog> events(const std::string& id) const;

  Metrics& metrics() { return metrics_; }
  /// /metrics: the counters plus the current gauges.
  std::string renderMetrics();

  /// Refuses new frames (kUnavailable) and wakes every event stream; frames already admitted
  /// finish.
  void stop();
  /// Waits until no frame is in flight (at most `timeout`).
  void drain(std::chrono::milliseconds timeout);

  /// PRAGMA integrity_check of the database.
  Result<std::string> integrityCheck() { return store_->integrityCheck(); }

  struct Session;

 private:
  explicit Service(ServiceOptions options);
  Result<std::shared_ptr<Session>> find(const std::string& id) const;
  Result<std::shared_ptr<Session>> load(const SessionRow& row);
  /// The configured 2D segmenter `name` (null for ""); an unknown name is a bad request.
  Result<std::shared_ptr<const ImageSegmenter>> segmenter2d(const std::string& name) const;

  ServiceOptions options_;
  std::unique_ptr<Store> store_;
  std::unique_ptr<FramePool> pool_;  // after store_: stops first
  mutable std::shared_mutex sessions_mutex_;
  std::map<std::string, std::shared_ptr<Session>> sessions_;
  std::map<std::string, std::shared_ptr<const ImageSegmenter>> segmenters_2d_;
  std::atomic<int> in_flight_{0};
  std::atomic<bool> stopping_{false};
  Metrics metrics_;
};

}  // namespace semmap::server
