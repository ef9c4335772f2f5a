#pragma once
// Where sessions are kept: the interface the service writes through, and the rows it reads
// back. One implementation per backend (sqlite_store.h, pg_store.h); every backend keeps the
// same rows in its own tables, behind its own migrations, and none holds the API's JSON forms:
// a session's settings are rows of their own (settings_rows.h). The frame log is the exception
// by design: it keeps the metadata a client posted and the answer it was given as those
// documents were, because GET .../frames hands them back verbatim as the record of what was
// said.
//
// Every call is one transaction: a frame's commit holds its frame-log row, the map blocks of
// the cells it touched, the classes the map gained, the objects and the session's counters, so
// that a frame is either wholly stored or not at all. Implementations are thread-safe.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

#include "lease_store.h"
#include "semmap/core/result.h"
#include "semmap/geometry/frame_tree.h"
#include "semmap/language/region.h"
#include "semmap/mapping/objects.h"
#include "semmap/mapping/semantic_map.h"
#include "settings_rows.h"

namespace semmap::server {

/// How hard a commit waits for the disk. kFull survives power loss; kNormal survives a crash
/// or kill of the process but may lose the last commits on power loss.
enum class SyncMode { kFull, kNormal };

/// A session as stored.
struct SessionRow {
  std::string id;
  std::string name;
  double created_s = 0.0;    ///< Unix time
  SessionSettings settings;  ///< as created; settings.name is `name`
  std::uint32_t frames = 0;
  std::uint32_t next_object_id = 1;
  std::optional<Eigen::Isometry3d> T_map_base;  ///< the robot's last pose
};

/// One frame to store with its commit.
struct FrameRow {
  std::uint32_t sequence = 0;
  double stamp_s = 0.0;
  double received_s = 0.0;  ///< Unix time the server got it
  std::string meta;         ///< the posted metadata (JSON)
  std::string result;       ///< the answer given (JSON)
  Eigen::Isometry3d T_map_base = Eigen::Isometry3d::Identity();
  /// The posted parts (name, bytes) when the session keeps raw frames; else empty.
  std::vector<std::pair<std::string, std::string>> raw_parts;
};

/// One frame of the log as read back.
struct FrameLogRow {
  std::uint32_t sequence = 0;
  double stamp_s = 0.0;
  double received_s = 0.0;
  std::string meta;
  std::string result;
  Eigen::Isometry3d T_map_base = Eigen::Isometry3d::Identity();
  bool has_raw = false;
};

/// The robot's pose at one frame.
struct PoseRow {
  std::uint32_t sequence = 0;
  double stamp_s = 0.0;
  Eigen::Isometry3d T_map_base = Eigen::Isometry3d::Identity();
};

/// A stored occupancy grid: ROS map_server YAML and the image it names.
struct GridRow {
  std::string yaml;
  std::string image;
};

class SessionStore {
 public:
  virtual ~SessionStore() = default;

  /// kConflict when the name is taken.
  virtual Status createSession(const SessionRow& row) = 0;
  virtual Status deleteSession(const std::string& id) = 0;
  /// Every session, oldest first.
  virtual Result<std::vector<SessionRow>> sessions() = 0;

  /// Sets (or replaces) the static transforms to each edge's child.
  virtual Status putStatics(const std::string& session, const std::vector<FrameEdge>& edges) = 0;
  /// In the order they were first set.
  virtual Result<std::vector<FrameEdge>> statics(const std::string& session) = 0;

  /// Replaces the session's named regions (kept in the given order); none removes them all.
  virtual Status putRegions(const std::string& session, const std::vector<Region>& regions) = 0;
  virtual Result<std::vector<Region>> regions(const std::string& session) = 0;

  virtual Status putGrid(const std::string& session, const GridRow& grid) = 0;
  virtual Result<std::optional<GridRow>> grid(const std::string& session) = 0;

  /// Writes one fused frame: its log row, the blocks holding the touched cells (every block
  /// when touched.all), the classes the map gained, the objects and the session's counters.
  virtual Status commitFrame(const std::string& session, const FrameRow& frame,
                             const SemanticMap& map, const SemanticMap::Touched& touched,
                             const std::vector<SemanticObject>& objects,
                             std::uint32_t next_object_id) = 0;
  /// Replaces the session's whole map and objects (after an import).
  virtual Status replaceMap(const std::string& session, const SemanticMap& map,
                            const std::vector<SemanticObject>& objects,
                            std::uint32_t next_object_id) = 0;

  /// Reads the session's classes (in the map's order) and cells into an empty map.
  virtual Status loadMap(const std::string& session, SemanticMap& map) = 0;
  virtual Result<std::vector<SemanticObject>> objects(const std::string& session) = 0;

  /// Frames with sequence > after, in order, at most `limit`.
  virtual Result<std::vector<FrameLogRow>> frames(const std::string& session, std::uint32_t after,
                                                  std::uint32_t limit) = 0;
  /// Every frame's pose, in order.
  virtual Result<std::vector<PoseRow>> trajectory(const std::string& session) = 0;
  /// The stored parts of one frame (empty when the session keeps no raw frames).
  virtual Result<std::vector<std::pair<std::string, std::string>>> rawParts(
      const std::string& session, std::uint32_t sequence) = 0;

  /// The backend's own consistency check: "ok" when sound.
  virtual Result<std::string> integrityCheck() = 0;
  /// Whether the store answers at all (a cheap round trip); kUnavailable when it does not.
  virtual Status ping() = 0;

  /// The leases of a store shared by replicas (lease_store.h); null for a store one process
  /// owns alone. With leases, every write to a session is fenced by this replica's claim.
  virtual LeaseStore* leases() { return nullptr; }
};

}  // namespace semmap::server
