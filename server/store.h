#pragma once
// The server's SQLite database: one file in the data directory, in WAL mode, holding every
// session's specification, static transforms, occupancy grid, frame log, map and objects.
//
// The map is kept in blocks of 8 x 8 x 8 cells, one row per block; a frame rewrites only the
// blocks whose cells it changed, in the same transaction as its frame-log row, its objects and
// the session's counters, so that a frame is either wholly on disk or not at all.
// Thread-safe: every call holds the store's lock.

#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "semmap/core/result.h"
#include "semmap/geometry/frame_tree.h"
#include "semmap/mapping/objects.h"
#include "semmap/mapping/semantic_map.h"

struct sqlite3;

namespace semmap::server {

/// How hard a commit waits for the disk. kFull survives power loss; kNormal survives a crash
/// or kill of the process (SQLite's WAL guarantee) but may lose the last commits on power loss.
enum class SyncMode { kFull, kNormal };

struct SessionRow {
  std::string id;
  std::string name;
  double created = 0.0;  ///< Unix time (s)
  std::string spec;      ///< the session specification, JSON
  std::uint32_t frames = 0;
  std::uint32_t next_object_id = 1;
  std::string robot_pose;  ///< the robot's last pose, JSON, or empty
};

/// One frame-log entry.
struct FrameRecord {
  std::uint32_t sequence = 0;
  double stamp = 0.0;
  double received = 0.0;   ///< Unix time (s) the server got it
  std::string meta;        ///< the posted metadata, JSON
  std::string result;      ///< the answer, JSON
  std::string robot_pose;  ///< JSON
  /// The posted parts (name, bytes), when the session keeps raw frames; else empty.
  std::vector<std::pair<std::string, std::string>> raw_parts;
};

/// Blocks of the map: a block key packs the block's coordinates like a VoxelKey.
inline constexpr int kBlockBits = 3;  // 8 cells per side
std::uint64_t blockOf(const VoxelKey& key);

/// The cells of one block as stored (see store.cpp for the layout); empty when the block holds
/// no cell.
std::string encodeBlock(const SemanticMap& map, std::uint64_t block);
/// Puts a stored block's cells back into the map; fails, changing nothing, on bytes that are not
/// a block of this map (bad length, class ids the map does not have, probabilities outside
/// [0, 1]).
Status decodeBlock(std::uint64_t block, std::string_view bytes, SemanticMap& map);

class Store {
 public:
  /// Opens (creating when needed) the database at `path` and migrates it to the current schema.
  static Result<std::unique_ptr<Store>> open(const std::string& path, SyncMode sync);
  ~Store();
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;

  /// The schema version this build writes.
  static constexpr int kSchemaVersion = 1;

  Status createSession(const SessionRow& row);
  Status deleteSession(const std::string& id);
  Result<std::vector<SessionRow>> sessions();

  /// Sets (or replaces) the static transforms to each edge's child, in one transaction.
  Status putStatics(const std::string& session, const std::vector<FrameEdge>& edges);
  Result<std::vector<FrameEdge>> statics(const std::string& session);

  /// The session's occupancy grid as ROS map_server YAML and image bytes.
  Status putGrid(const std::string& session, const std::string& yaml, const std::string& image);
  Result<std::optional<std::pair<std::string, std::string>>> grid(const std::string& session);

  /// Writes one fused frame in one transaction: its frame-log row, the map blocks holding the
  /// touched cells (every block when touched.all), the classes the map gained, the objects and
  /// the session's counters.
  Status commitFrame(const std::string& session, const FrameRecord& frame, const SemanticMap& map,
                     const SemanticMap::Touched& touched,
                     const std::vector<SemanticObject>& objects, std::uint32_t next_object_id);
  /// Replaces the session's whole map and objects (after an import), in one transaction.
  Status replaceMap(const std::string& session, const SemanticMap& map,
                    const std::vector<SemanticObject>& objects, std::uint32_t next_object_id);

  /// Reads the session's classes (in the map's order) and cells into an empty map.
  Status loadMap(const std::string& session, SemanticMap& map);
  Result<std::vector<SemanticObject>> objects(const std::string& session);

  struct FrameLogEntry {
    std::uint32_t sequence = 0;
    double stamp = 0.0;
    double received = 0.0;
    std::string meta;
    std::string result;
    std::string robot_pose;
    bool has_raw = false;
  };
  /// Frames with sequence > after, in order, at most `limit`.
  Result<std::vector<FrameLogEntry>> frames(const std::string& session, std::uint32_t after,
                                            std::uint32_t limit);
  /// (sequence, stamp, robot pose JSON) of every frame, in order.
  struct Pose {
    std::uint32_t sequence = 0;
    double stamp = 0.0;
    std::string robot_pose;
  };
  Result<std::vector<Pose>> trajectory(const std::string& session);
  /// The stored parts of one frame (empty when the session keeps no raw frames).
  Result<std::vector<std::pair<std::string, std::string>>> rawParts(const std::string& session,
                                                                    std::uint32_t sequence);

  /// PRAGMA integrity_check: "ok" on a sound database.
  Result<std::string> integrityCheck();

 private:
  explicit Store(sqlite3* db) : db_(db) {}
  Status exec(const char* sql);
  Status writeBlocks(const std::string& session, const SemanticMap& map,
                     std::vector<std::uint64_t> blocks);
  Status rewriteBlocks(const std::string& session, const SemanticMap& map);
  Status writeClasses(const std::string& session, const SemanticMap& map);
  Status writeObjects(const std::string& session, const std::vector<SemanticObject>& objects);

  std::mutex mutex_;
  sqlite3* db_ = nullptr;
  std::unordered_map<std::string, std::size_t> stored_classes_;  // session -> classes on disk
};

}  // namespace semmap::server
