#pragma once
// The service behind the HTTP routes: the sessions, each with its mapping pipeline, kept in a
// SessionStore, and the queries on them. Knows nothing of HTTP or of the store's backend; every
// call returns a wire form of proto/ or an Error whose code the routes turn into a status.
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
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <shared_mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "event_log.h"
#include "frame_decoder.h"
#include "metrics.h"
#include "phrase_failure.h"
#include "semmap/mapping/map_io.h"
#include "semmap/proto/event.h"
#include "semmap/proto/frame.h"
#include "semmap/proto/localize.h"
#include "semmap/proto/query.h"
#include "semmap/proto/session.h"
#include "semmap/segmentation/image_segmenter.h"
#include "store/session_store.h"

namespace semmap::server {

struct Session;
class FramePool;

/// A replica of a fleet sharing one PostgreSQL store (README, "Running a fleet").
struct ClusterOptions {
  std::string replica_id;  ///< empty: one server that owns every session of its store
  std::string url;         ///< where the other replicas reach this one (http://host:port)
  double lease_s = 10.0;   ///< a lease's lifetime from its last renewal
  double renew_s = 2.0;    ///< how often the leases are renewed
  int max_sessions = 0;    ///< beyond this, take-overs go to a less loaded replica; 0: no limit
};

/// Where a request about a session is served.
struct Placement {
  bool local = true;
  std::string url;  ///< when not local: the replica to forward it to
};

struct ServiceOptions {
  std::string data_dir = "semmap-data";  ///< holds semmap.db
  /// Where sessions are kept: "sqlite:PATH" or a postgresql:// URI; empty is data_dir/semmap.db.
  std::string store;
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
  ClusterOptions cluster;
};

/// Exported map bytes with their media type.
struct MapExport {
  std::string bytes;
  std::string content_type;
  std::size_t cells = 0;
};

class Service {
 public:
  /// Opens the store in options.data_dir and brings back every session in it.
  static Result<std::unique_ptr<Service>> open(const ServiceOptions& options);
  ~Service();

  Result<proto::SessionDetails> createSession(const proto::SessionSpec& spec);
  /// Creates a session from `spec` and feeds it the raw frames, static transforms and grid of
  /// session `id` (which must keep raw frames): the same recording fused with other parameters.
  Result<proto::SessionDetails> replaySession(const std::string& id,
                                              const proto::SessionSpec& spec);
  proto::SessionList listSessions() const;
  Result<proto::SessionDetails> session(const std::string& id) const;
  Status deleteSession(const std::string& id);

  Result<proto::Transforms> putStatics(const std::string& id, const proto::Transforms& edges);
  Result<proto::Transforms> statics(const std::string& id) const;

  /// A ROS map_server grid: YAML text and the image it names.
  Result<proto::GridInfo> putGrid(const std::string& id, const std::string& yaml,
                                  const std::string& image);
  /// The grid as map_server YAML (its image named grid.pgm) and PGM bytes.
  Result<GridRow> grid(const std::string& id) const;

  /// Decodes, segments, fuses and stores one frame; the answer lists its detections and times.
  Result<proto::FrameAnswer> postFrame(const std::string& id, const proto::FrameParts& parts);
  Result<proto::FrameLog> frames(const std::string& id, std::uint32_t after,
                                 std::uint32_t limit) const;
  Result<proto::FrameRecord> frame(const std::string& id, std::uint32_t sequence) const;
  /// Where a frame (the parts /frames takes) was taken in the session's map, from the objects
  /// it sees; `prior` is the JSON of a LocalizePrior, or empty. The map is not changed.
  Result<proto::Localization> localize(const std::string& id, const proto::FrameParts& parts,
                                       const std::string& prior);
  /// The robot's poses, one per frame.
  Result<proto::Trajectory> trajectory(const std::string& id) const;

  /// format: ot, bt, ply or json.
  Result<MapExport> exportMap(const std::string& id, const std::string& format,
                              const ExportFilter& filter) const;
  /// One page of the viewer's binary voxels (exportVoxelPage): at most `limit` cells after the
  /// cursor `after`.
  Result<MapExport> exportVoxels(const std::string& id, const ExportFilter& filter,
                                 std::optional<std::uint64_t> after, std::size_t limit) const;
  /// Replaces the session's map with a .ot/.bt tree; its objects are regrouped. Runs on a frame
  /// worker in the session's order of changes, and takes a place in the frame queue.
  Result<proto::ImportAnswer> importMap(const std::string& id, const std::string& bytes,
                                        const std::string& default_class);

  Result<proto::ObjectList> objects(const std::string& id, const ObjectFilter& filter) const;
  Result<proto::Object> object(const std::string& id, std::uint32_t object) const;
  /// From `from`, or the robot's latest pose when unset.
  Result<proto::Nearest> nearest(const std::string& id, const std::string& class_name,
                                 const std::optional<Eigen::Vector3f>& from,
                                 float min_confidence) const;
  /// A goal next to object `object`, or next to the nearest of `class_name` when object is 0.
  Result<proto::Goal> goal(const std::string& id, const std::string& class_name,
                           std::uint32_t object, const std::optional<Eigen::Vector3f>& from) const;
  Result<proto::PointAnswer> at(const std::string& id, const Eigen::Vector3f& p) const;

  /// Replaces the session's named regions: all or none (a bad polygon or a repeated name
  /// changes nothing).
  Result<proto::RegionList> putRegions(const std::string& id, const proto::RegionList& body);
  Result<proto::RegionList> regions(const std::string& id) const;
  /// The objects (or the region) `phrase` denotes, best first, with its parse; spoken from
  /// `from`, or the robot's latest pose when unset.
  Result<proto::PhraseAnswer, PhraseFailure> query(
      const std::string& id, const std::string& phrase,
      const std::optional<Eigen::Vector3f>& from) const;
  /// A goal next to the phrase's first object, or inside the region it names.
  Result<proto::PhraseGoal, PhraseFailure> phraseGoal(
      const std::string& id, const std::string& phrase,
      const std::optional<Eigen::Vector3f>& from) const;

  /// The session's event log, or nullptr for an unknown session.
  std::shared_ptr<EventLog> events(const std::string& id) const;

  Metrics& metrics() { return metrics_; }
  /// The limits every posted frame is decoded within.
  const FrameLimits& limits() const { return options_.limits; }
  /// /metrics: the counters plus the current gauges.
  std::string renderMetrics();

  /// Refuses new frames (kUnavailable) and wakes every event stream; frames already admitted
  /// finish.
  void stop();
  bool stopping() const { return stopping_; }
  /// Waits until no frame is in flight (at most `timeout`).
  void drain(std::chrono::milliseconds timeout);

  /// Whether the store answers (kUnavailable when it does not).
  Status storeHealth() { return store_->ping(); }
  /// The store's consistency check.
  Result<std::string> integrityCheck() { return store_->integrityCheck(); }

  // A replica of a fleet (cluster.cpp). Without ClusterOptions::replica_id every session is
  // local and these do nothing.
  bool clustered() const { return leases_ != nullptr; }
  const ClusterOptions& cluster() const { return options_.cluster; }
  /// Where a request about session `id` is served: here when this replica holds its lease or
  /// takes it over now (loading it from the store), else at its live owner or, beyond
  /// max_sessions, at a less loaded replica. `forwarded`: the request came from another replica
  /// and is never sent on again (kUnavailable instead).
  Result<Placement> place(const std::string& id, bool forwarded);
  /// Every session of the store and the replica holding it ("" for none); cluster only.
  Result<std::vector<std::pair<std::string, LeaseRow>>> owners();
  /// After stop() and drain(): ends this replica's leases at once and lets go of its sessions,
  /// so that the next request for one, at any replica, takes it over.
  void handOff();

 private:
  explicit Service(ServiceOptions options);
  Result<std::shared_ptr<Session>> find(const std::string& id) const;
  Result<std::shared_ptr<Session>> load(const SessionRow& row);
  /// The configured 2D segmenter `name` (null for ""); an unknown name is a bad request.
  Result<std::shared_ptr<const ImageSegmenter>> segmenter2d(const std::string& name) const;
  void describeMetrics();
  /// Lets go of a session held here (cluster): it is served elsewhere from now on.
  /// Returns the copy let go, or null when it was not held.
  std::shared_ptr<Session> unload(const std::string& id, const std::string& why);
  bool holdsLocally(const std::string& id) const;
  /// The epoch of the claim the loaded copy of `id` was loaded under (0: none loaded).
  std::int64_t leaseEpochOf(const std::string& id) const;
  /// Waits until no change of a copy of `id` let go here is in flight.
  void awaitDrained(const std::string& id);
  std::shared_ptr<std::mutex> claimLock(const std::string& id);
  /// Until when a lease claimed or renewed now surely lasts (steady clock, ns).
  std::int64_t leaseDeadlineFromNow() const;
  void renewLeases();
  Status startRenewing();
  void stopRenewing();

  // The stages of postFrame (frames.cpp), in order.
  struct FrameJob;
  Status admitFrame();
  Status decodeStage(FrameJob& job);
  Status segment2dStage(FrameJob& job);
  Status fuseStage(FrameJob& job);
  /// Part of fuseStage for a frame posted with "pose": "localize": finds its pose and puts it
  /// into the frame (map -> base_footprint and its covariance), or refuses it.
  Status localizeStage(FrameJob& job);
  Status commitStage(FrameJob& job);
  void announceStage(FrameJob& job);
  /// After a failed commit: brings the session's memory back to what the store holds.
  void reloadAfterFailedCommit(Session& session);
  /// importMap's work, on a frame worker in the session's turn (map_transfer.cpp).
  Result<proto::ImportAnswer> importNow(Session& session, const std::string& id,
                                        const std::string& bytes, const std::string& default_class);

  ServiceOptions options_;
  std::unique_ptr<SessionStore> store_;
  std::unique_ptr<FramePool> pool_;  // after store_: stops first
  mutable std::shared_mutex sessions_mutex_;
  std::map<std::string, std::shared_ptr<Session>> sessions_;
  std::map<std::string, std::shared_ptr<const ImageSegmenter>> segmenters_2d_;
  std::atomic<int> in_flight_{0};
  std::atomic<bool> stopping_{false};
  Metrics metrics_;
  // Cluster (cluster.cpp).
  LeaseStore* leases_ = nullptr;  // the store's, when a replica
  std::mutex claim_locks_mutex_;
  std::map<std::string, std::weak_ptr<std::mutex>> claim_locks_;  // one take-over a session
  std::mutex draining_mutex_;
  std::map<std::string, std::vector<std::weak_ptr<Session>>> draining_;  // copies let go
  std::thread renewer_;
  std::mutex renew_mutex_;
  std::condition_variable renew_cv_;
  bool renew_stop_ = false;
  std::mutex handoff_mutex_;
  std::condition_variable handoff_cv_;
  bool handed_off_ = false;
};

}  // namespace semmap::server
