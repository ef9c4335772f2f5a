#pragma once
// One session as the service holds it: its mapping pipeline, its turn-taking, its events, and
// the immutable snapshot that queries read without waiting for a frame.

#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <shared_mutex>
#include <string>
#include <unordered_map>
#include <vector>

#include "event_log.h"
#include "semmap/core/result.h"
#include "semmap/language/region.h"
#include "semmap/mapping/session.h"
#include "semmap/segmentation/image_segmenter.h"
#include "session_settings.h"
#include "turnstile.h"

namespace semmap::server {

/// What queries read without waiting for a frame: replaced as a whole after every change.
struct Snapshot {
  std::vector<SemanticObject> objects;
  std::optional<Eigen::Isometry3d> T_map_base;  ///< the robot's last pose
  std::shared_ptr<const GridPlanner> planner;
  std::shared_ptr<const std::vector<Region>> regions;  ///< never null
  std::uint32_t frames = 0;
  std::size_t cells = 0;
  double last_stamp_s = 0.0;
};

struct Session {
  std::string id;
  double created_s = 0.0;
  SessionSettings settings;
  proto::SessionSpec spec;  ///< every field set
  std::unique_ptr<MappingSession> mapping;
  /// Named regions (PUT .../regions); replaced whole under the turn and map_mutex.
  std::shared_ptr<const std::vector<Region>> regions = std::make_shared<std::vector<Region>>();
  std::shared_ptr<const ImageSegmenter> segmenter_2d;  ///< null without one
  mutable std::shared_mutex map_mutex;
  Turnstile turns;
  std::shared_ptr<EventLog> events = std::make_shared<EventLog>();
  std::atomic<bool> deleted{false};
  std::atomic<bool> broken{false};  ///< a failed commit could not be undone in memory
  /// Cluster: another replica serves the session now; changes still queued here are refused.
  std::atomic<bool> moved{false};
  /// Cluster: the epoch of the claim this copy was loaded under.
  std::int64_t lease_epoch = 0;
  /// Cluster: until when (steady clock, ns) this replica's lease surely lasts.
  std::atomic<std::int64_t> lease_until_ns{0};
  double last_stamp_s = 0.0;
  /// The stamps of the frame log: a frame whose stamp is there is a repeat (409). Read and
  /// changed only by the change holding the session's turn.
  std::unordered_map<double, std::uint32_t> stamps;  // stamp -> sequence

  std::shared_ptr<const Snapshot> snapshot() const { return std::atomic_load(&snapshot_); }
  /// For a change that got its turn: whether the session still takes changes here (kNotFound
  /// once deleted, kUnavailable once moved to another replica).
  Status takesChanges() const {
    if (deleted) return makeError(ErrorCode::kNotFound, "no session with id \"" + id + "\"");
    if (moved) {
      return makeError(ErrorCode::kUnavailable,
                       "session " + id + " moved to another replica; retry");
    }
    return {};
  }
  /// Publishes a new snapshot; call with map_mutex held (shared is enough).
  void publish();

 private:
  std::shared_ptr<const Snapshot> snapshot_;
};

}  // namespace semmap::server
