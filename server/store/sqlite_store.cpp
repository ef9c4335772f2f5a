#include "sqlite_store.h"

#include <sqlite3.h>

#include <algorithm>
#include <map>
#include <mutex>
#include <unordered_map>

#include "semmap/mapping/block_codec.h"
#include "sqlite_util.h"

namespace semmap::server {

namespace {

using sqlite::dbError;
using sqlite::insertObject;
using sqlite::insertSettings;
using sqlite::poseBytes;
using sqlite::poseOf;
using sqlite::Stmt;
using sqlite::Transaction;
using store::polygonBytes;
using store::polygonOf;

class SqliteStore final : public SessionStore {
 public:
  explicit SqliteStore(sqlite3* db) : db_(db) {}
  ~SqliteStore() override { sqlite3_close(db_); }
  SqliteStore(const SqliteStore&) = delete;
  SqliteStore& operator=(const SqliteStore&) = delete;

  Status exec(const char* sql) {
    char* message = nullptr;
    if (sqlite3_exec(db_, sql, nullptr, nullptr, &message) != SQLITE_OK) {
      const std::string m = message ? message : "unknown error";
      sqlite3_free(message);
      return makeError(ErrorCode::kIo, m);
    }
    return {};
  }
  sqlite3* db() const { return db_; }

  Status createSession(const SessionRow& row) override {
    std::lock_guard lock(mutex_);
    Transaction t(db_);
    if (Status st = t.begun(); !st.ok()) return st;
    Stmt s(db_,
           "INSERT INTO sessions(id, name, created, frames, next_object_id, pose) "
           "VALUES(?, ?, ?, ?, ?, ?)");
    s.bind(1, row.id).bind(2, row.name).bind(3, row.created_s);
    s.bind(4, std::int64_t{row.frames}).bind(5, std::int64_t{row.next_object_id});
    if (row.T_map_base) s.blob(6, poseBytes(*row.T_map_base));
    if (!s.ok()) return dbError(db_, "creating a session");
    const int rc = s.step();
    if (rc == SQLITE_CONSTRAINT) {
      return makeError(ErrorCode::kConflict, "a session named \"" + row.name + "\" exists already");
    }
    if (rc != SQLITE_DONE) return dbError(db_, "creating a session");
    if (Status st = insertSettings(db_, row.id, settingRows(row.settings)); !st.ok()) return st;
    if (Status st = t.commit(); !st.ok()) return st;
    stored_classes_[row.id] = 0;
    return {};
  }

  Status deleteSession(const std::string& id) override {
    std::lock_guard lock(mutex_);
    Stmt s(db_, "DELETE FROM sessions WHERE id = ?");
    s.bind(1, id);
    stored_classes_.erase(id);
    return s.run("deleting a session");
  }

  Result<std::vector<SessionRow>> sessions() override {
    std::lock_guard lock(mutex_);
    std::map<std::string, SettingRows> settings;
    Stmt rows(db_, "SELECT session, key, value FROM session_settings ORDER BY session, ord");
    if (Status st = rows.eachRow("reading session settings",
                                 [&]() -> Status {
                                   settings[rows.text(0)].emplace_back(rows.text(1), rows.text(2));
                                   return {};
                                 });
        !st.ok()) {
      return st.error();
    }
    Stmt s(db_,
           "SELECT id, name, created, frames, next_object_id, pose FROM sessions "
           "ORDER BY created, id");
    std::vector<SessionRow> out;
    const Status read = s.eachRow("listing sessions", [&]() -> Status {
      SessionRow r;
      r.id = s.text(0);
      r.name = s.text(1);
      r.created_s = s.real(2);
      auto st = settingsOfRows(r.name, settings[r.id]);
      if (!st.ok()) return st.error();
      r.settings = std::move(*st);
      r.frames = static_cast<std::uint32_t>(s.integer(3));
      r.next_object_id = static_cast<std::uint32_t>(s.integer(4));
      if (const std::string pose = s.text(5); !pose.empty()) {
        auto T = poseOf(pose);
        if (!T.ok()) return T.error();
        r.T_map_base = *T;
      }
      out.push_back(std::move(r));
      return {};
    });
    if (!read.ok()) return read.error();
    return out;
  }

  Status putStatics(const std::string& session, const std::vector<FrameEdge>& edges) override {
    std::lock_guard lock(mutex_);
    Transaction t(db_);
    if (Status s = t.begun(); !s.ok()) return s;
    Stmt s(db_,
           "INSERT OR REPLACE INTO static_edges(session, child, parent, pose) VALUES(?, ?, ?, ?)");
    for (const FrameEdge& edge : edges) {
      s.bind(1, session).bind(2, edge.child).bind(3, edge.parent);
      s.blob(4, poseBytes(edge.T_parent_child));
      if (Status st = s.run("storing a static transform"); !st.ok()) return st;
    }
    return t.commit();
  }

  Result<std::vector<FrameEdge>> statics(const std::string& session) override {
    std::lock_guard lock(mutex_);
    Stmt s(db_, "SELECT parent, child, pose FROM static_edges WHERE session = ? ORDER BY rowid");
    s.bind(1, session);
    std::vector<FrameEdge> out;
    const Status read = s.eachRow("reading static transforms", [&]() -> Status {
      auto T = poseOf(s.text(2));
      if (!T.ok()) return T.error();
      out.push_back(FrameEdge{s.text(0), s.text(1), *T, true});
      return {};
    });
    if (!read.ok()) return read.error();
    return out;
  }

  Status putRegions(const std::string& session, const std::vector<Region>& regions) override {
    std::lock_guard lock(mutex_);
    Transaction t(db_);
    if (Status s = t.begun(); !s.ok()) return s;
    Stmt clear(db_, "DELETE FROM regions WHERE session = ?");
    clear.bind(1, session);
    if (Status st = clear.run("replacing regions"); !st.ok()) return st;
    Stmt s(db_,
           "INSERT INTO regions(session, ord, name, polygon, floor_z, ceiling_z) "
           "VALUES(?, ?, ?, ?, ?, ?)");
    for (std::size_t i = 0; i < regions.size(); ++i) {
      const Region& r = regions[i];
      s.bind(1, session).bind(2, static_cast<std::int64_t>(i)).bind(3, r.name);
      s.blob(4, polygonBytes(r.polygon)).bind(5, r.floor_z_m).bind(6, r.ceiling_z_m);
      if (Status st = s.run("storing a region"); !st.ok()) return st;
    }
    return t.commit();
  }

  Result<std::vector<Region>> regions(const std::string& session) override {
    std::lock_guard lock(mutex_);
    Stmt s(db_,
           "SELECT name, polygon, floor_z, ceiling_z FROM regions WHERE session = ? ORDER BY ord");
    s.bind(1, session);
    std::vector<Region> out;
    const Status read = s.eachRow("reading regions", [&]() -> Status {
      auto polygon = polygonOf(s.text(1));
      if (!polygon.ok()) return polygon.error();
      out.push_back(Region{s.text(0), std::move(*polygon), s.optionalReal(2), s.optionalReal(3)});
      return {};
    });
    if (!read.ok()) return read.error();
    return out;
  }

  Status putGrid(const std::string& session, const GridRow& grid) override {
    std::lock_guard lock(mutex_);
    Stmt s(db_, "INSERT OR REPLACE INTO grids(session, yaml, image) VALUES(?, ?, ?)");
    s.bind(1, session).bind(2, grid.yaml).blob(3, grid.image);
    return s.run("storing a grid");
  }

  Result<std::optional<GridRow>> grid(const std::string& session) override {
    std::lock_guard lock(mutex_);
    Stmt s(db_, "SELECT yaml, image FROM grids WHERE session = ?");
    s.bind(1, session);
    if (!s.ok()) return dbError(db_, "reading a grid");
    const int rc = s.step();
    if (rc == SQLITE_DONE) return std::optional<GridRow>();
    if (rc != SQLITE_ROW) return dbError(db_, "reading a grid");
    return std::optional<GridRow>(GridRow{s.text(0), s.text(1)});
  }

  Status commitFrame(const std::string& session, const FrameRow& frame, const SemanticMap& map,
                     const SemanticMap::Touched& touched,
                     const std::vector<SemanticObject>& objects,
                     std::uint32_t next_object_id) override {
    std::lock_guard lock(mutex_);
    const std::string pose = poseBytes(frame.T_map_base);
    return mapTransaction(session, [&]() -> Status {
      Stmt log(db_,
               "INSERT INTO frames(session, sequence, stamp, received, meta, result, pose) "
               "VALUES(?, ?, ?, ?, ?, ?, ?)");
      log.bind(1, session).bind(2, std::int64_t{frame.sequence}).bind(3, frame.stamp_s);
      log.bind(4, frame.received_s).bind(5, frame.meta).bind(6, frame.result).blob(7, pose);
      if (Status s = log.run("writing the frame log"); !s.ok()) return s;
      Stmt raw(db_, "INSERT INTO raw_parts(session, sequence, name, bytes) VALUES(?, ?, ?, ?)");
      for (const auto& [name, bytes] : frame.raw_parts) {
        raw.bind(1, session).bind(2, std::int64_t{frame.sequence}).bind(3, name).blob(4, bytes);
        if (Status s = raw.run("writing a raw frame"); !s.ok()) return s;
      }
      if (Status s = writeClasses(session, map); !s.ok()) return s;
      if (touched.all) {
        if (Status s = rewriteBlocks(session, map); !s.ok()) return s;
      } else {
        std::vector<std::uint64_t> blocks;
        blocks.reserve(touched.keys.size());
        for (std::uint64_t k : touched.keys) blocks.push_back(blockOf(unpackVoxelKey(k)));
        if (Status s = writeBlocks(session, map, std::move(blocks)); !s.ok()) return s;
      }
      if (Status s = writeObjects(session, objects); !s.ok()) return s;
      Stmt counters(db_,
                    "UPDATE sessions SET frames = ?, next_object_id = ?, pose = ? WHERE id = ?");
      counters.bind(1, std::int64_t{frame.sequence}).bind(2, std::int64_t{next_object_id});
      counters.blob(3, pose).bind(4, session);
      if (Status s = counters.run("updating the session"); !s.ok()) return s;
      return {};
    });
  }

  Status replaceMap(const std::string& session, const SemanticMap& map,
                    const std::vector<SemanticObject>& objects,
                    std::uint32_t next_object_id) override {
    std::lock_guard lock(mutex_);
    return mapTransaction(session, [&]() -> Status {
      Stmt forget(db_, "DELETE FROM classes WHERE session = ?");
      forget.bind(1, session);
      if (Status s = forget.run("clearing classes"); !s.ok()) return s;
      stored_classes_[session] = 0;
      if (Status s = writeClasses(session, map); !s.ok()) return s;
      if (Status s = rewriteBlocks(session, map); !s.ok()) return s;
      if (Status s = writeObjects(session, objects); !s.ok()) return s;
      Stmt counters(db_, "UPDATE sessions SET next_object_id = ? WHERE id = ?");
      counters.bind(1, std::int64_t{next_object_id}).bind(2, session);
      return counters.run("updating the session");
    });
  }

  Status loadMap(const std::string& session, SemanticMap& map) override {
    std::lock_guard lock(mutex_);
    Stmt classes(db_, "SELECT id, name FROM classes WHERE session = ? ORDER BY id");
    classes.bind(1, session);
    std::size_t n = 0;
    Status read = classes.eachRow("reading classes", [&]() -> Status {
      if (classes.integer(0) != static_cast<std::int64_t>(n) ||
          map.classId(classes.text(1)) != static_cast<ClassId>(n)) {
        return makeError(ErrorCode::kIo,
                         "the stored classes of session " + session + " do not form a sequence");
      }
      ++n;
      return {};
    });
    if (!read.ok()) return read;
    stored_classes_[session] = n;
    Stmt blocks(db_, "SELECT block, cells FROM blocks WHERE session = ?");
    blocks.bind(1, session);
    read = blocks.eachRow("reading map blocks", [&]() -> Status {
      return decodeBlock(static_cast<std::uint64_t>(blocks.integer(0)), blocks.text(1), map);
    });
    if (!read.ok()) return read;
    map.takeTouched();
    return {};
  }

  Result<std::vector<SemanticObject>> objects(const std::string& session) override {
    std::lock_guard lock(mutex_);
    Stmt s(db_,
           "SELECT id, class, cx, cy, cz, min_x, min_y, min_z, max_x, max_y, max_z, confidence, "
           "voxels, observations, first_seen, last_seen FROM object_rows WHERE session = ? "
           "ORDER BY id");
    s.bind(1, session);
    std::vector<SemanticObject> out;
    const Status read = s.eachRow("reading objects", [&]() -> Status {
      SemanticObject o;
      o.id = static_cast<std::uint32_t>(s.integer(0));
      o.class_name = s.text(1);
      for (int i = 0; i < 3; ++i) {
        o.centroid[i] = static_cast<float>(s.real(2 + i));
        o.box.min[i] = static_cast<float>(s.real(5 + i));
        o.box.max[i] = static_cast<float>(s.real(8 + i));
      }
      o.confidence = static_cast<float>(s.real(11));
      o.voxels = static_cast<std::size_t>(s.integer(12));
      o.observations = static_cast<std::uint32_t>(s.integer(13));
      o.first_seen = s.real(14);
      o.last_seen = s.real(15);
      out.push_back(std::move(o));
      return {};
    });
    if (!read.ok()) return read.error();
    return out;
  }

  Result<std::vector<FrameLogRow>> frames(const std::string& session, std::uint32_t after,
                                          std::uint32_t limit) override {
    std::lock_guard lock(mutex_);
    Stmt s(db_,
           "SELECT sequence, stamp, received, meta, result, pose, "
           "EXISTS(SELECT 1 FROM raw_parts r WHERE r.session = f.session AND r.sequence = "
           "f.sequence) FROM frames f WHERE session = ? AND sequence > ? ORDER BY sequence LIMIT "
           "?");
    s.bind(1, session).bind(2, std::int64_t{after}).bind(3, std::int64_t{limit});
    std::vector<FrameLogRow> out;
    const Status read = s.eachRow("reading the frame log", [&]() -> Status {
      FrameLogRow e;
      e.sequence = static_cast<std::uint32_t>(s.integer(0));
      e.stamp_s = s.real(1);
      e.received_s = s.real(2);
      e.meta = s.text(3);
      e.result = s.text(4);
      auto T = poseOf(s.text(5));
      if (!T.ok()) return T.error();
      e.T_map_base = *T;
      e.has_raw = s.integer(6) != 0;
      out.push_back(std::move(e));
      return {};
    });
    if (!read.ok()) return read.error();
    return out;
  }

  Result<std::vector<PoseRow>> trajectory(const std::string& session) override {
    std::lock_guard lock(mutex_);
    Stmt s(db_, "SELECT sequence, stamp, pose FROM frames WHERE session = ? ORDER BY sequence");
    s.bind(1, session);
    std::vector<PoseRow> out;
    const Status read = s.eachRow("reading the trajectory", [&]() -> Status {
      auto T = poseOf(s.text(2));
      if (!T.ok()) return T.error();
      out.push_back({static_cast<std::uint32_t>(s.integer(0)), s.real(1), *T});
      return {};
    });
    if (!read.ok()) return read.error();
    return out;
  }

  Result<std::vector<std::pair<std::string, std::string>>> rawParts(
      const std::string& session, std::uint32_t sequence) override {
    std::lock_guard lock(mutex_);
    Stmt s(db_,
           "SELECT name, bytes FROM raw_parts WHERE session = ? AND sequence = ? ORDER BY name");
    s.bind(1, session).bind(2, std::int64_t{sequence});
    std::vector<std::pair<std::string, std::string>> out;
    const Status read = s.eachRow("reading a raw frame", [&]() -> Status {
      out.emplace_back(s.text(0), s.text(1));
      return {};
    });
    if (!read.ok()) return read.error();
    return out;
  }

  Status ping() override {
    std::lock_guard lock(mutex_);
    Stmt s(db_, "SELECT count(*) FROM sessions");
    if (!s.ok() || s.step() != SQLITE_ROW) return dbError(db_, "reading the sessions");
    return {};
  }

  Result<std::string> integrityCheck() override {
    std::lock_guard lock(mutex_);
    Stmt s(db_, "PRAGMA integrity_check");
    if (!s.ok() || s.step() != SQLITE_ROW) return dbError(db_, "checking integrity");
    return s.text(0);
  }

 private:
  // Runs body() in one transaction, the mutex held. The count of stored classes is the
  // transaction's too: a rolled-back change writes its classes anew.
  template <class F>
  Status mapTransaction(const std::string& session, F&& body) {
    const std::size_t classes_before = stored_classes_[session];
    Transaction t(db_);
    Status s = t.begun();
    if (s.ok()) s = body();
    if (s.ok()) s = t.commit();
    if (!s.ok()) stored_classes_[session] = classes_before;
    return s;
  }

  Status writeBlocks(const std::string& session, const SemanticMap& map,
                     std::vector<std::uint64_t> blocks) {
    std::sort(blocks.begin(), blocks.end());
    blocks.erase(std::unique(blocks.begin(), blocks.end()), blocks.end());
    Stmt put_block(db_, "INSERT OR REPLACE INTO blocks(session, block, cells) VALUES(?, ?, ?)");
    Stmt drop_block(db_, "DELETE FROM blocks WHERE session = ? AND block = ?");
    if (!put_block.ok() || !drop_block.ok()) return dbError(db_, "writing map blocks");
    for (std::uint64_t b : blocks) {
      const std::string cells = encodeBlock(map, b);
      Stmt& s = cells.empty() ? drop_block : put_block;
      s.bind(1, session).bind(2, static_cast<std::int64_t>(b));
      if (!cells.empty()) s.blob(3, cells);
      if (Status st = s.run("writing a map block"); !st.ok()) return st;
    }
    return {};
  }

  Status rewriteBlocks(const std::string& session, const SemanticMap& map) {
    Stmt clear(db_, "DELETE FROM blocks WHERE session = ?");
    clear.bind(1, session);
    if (Status s = clear.run("clearing map blocks"); !s.ok()) return s;
    std::vector<std::uint64_t> blocks;
    map.forEach([&](const VoxelKey& k, const MapCell&) { blocks.push_back(blockOf(k)); });
    return writeBlocks(session, map, std::move(blocks));
  }

  Status writeClasses(const std::string& session, const SemanticMap& map) {
    std::size_t& stored = stored_classes_[session];
    if (stored >= map.classNames().size()) return {};
    Stmt s(db_, "INSERT OR REPLACE INTO classes(session, id, name) VALUES(?, ?, ?)");
    for (std::size_t i = stored; i < map.classNames().size(); ++i) {
      s.bind(1, session).bind(2, static_cast<std::int64_t>(i)).bind(3, map.classNames()[i]);
      if (Status st = s.run("writing classes"); !st.ok()) return st;
    }
    stored = map.classNames().size();  // a failed transaction puts the old count back
    return {};
  }

  Status writeObjects(const std::string& session, const std::vector<SemanticObject>& objects) {
    Stmt clear(db_, "DELETE FROM object_rows WHERE session = ?");
    clear.bind(1, session);
    if (Status st = clear.run("writing objects"); !st.ok()) return st;
    for (const SemanticObject& o : objects) {
      if (Status st = insertObject(db_, session, o); !st.ok()) return st;
    }
    return {};
  }

  std::mutex mutex_;
  sqlite3* db_ = nullptr;
  std::unordered_map<std::string, std::size_t> stored_classes_;  // session -> classes on disk
};

}  // namespace

Result<std::unique_ptr<SessionStore>> openSqliteStore(const std::string& path, SyncMode sync) {
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(path.c_str(), &db,
                      SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX,
                      nullptr) != SQLITE_OK) {
    Error e = makeError(ErrorCode::kIo, "cannot open the database " + path + ": " +
                                            (db ? sqlite3_errmsg(db) : "out of memory"));
    sqlite3_close(db);
    return e;
  }
  auto store = std::make_unique<SqliteStore>(db);
  sqlite3_busy_timeout(db, 5000);
  if (Status s = store->exec("PRAGMA journal_mode=WAL"); !s.ok()) return s.error();
  if (Status s = store->exec(sync == SyncMode::kFull ? "PRAGMA synchronous=FULL"
                                                     : "PRAGMA synchronous=NORMAL");
      !s.ok()) {
    return s.error();
  }
  if (Status s = store->exec("PRAGMA foreign_keys=ON"); !s.ok()) return s.error();
  {
    Stmt v(db, "PRAGMA journal_mode");
    if (!v.ok() || v.step() != SQLITE_ROW || v.text(0) != "wal") {
      return makeError(ErrorCode::kIo, "the database " + path + " cannot use WAL mode");
    }
  }
  Stmt version(db, "PRAGMA user_version");
  if (!version.ok() || version.step() != SQLITE_ROW) {
    return dbError(db, "reading the schema version");
  }
  const auto from = static_cast<int>(version.integer(0));
  version.reset();
  if (from > kSqliteSchemaVersion) {
    return makeError(ErrorCode::kUnsupported,
                     "the database " + path + " has schema version " + std::to_string(from) +
                         ", newer than this server's " + std::to_string(kSqliteSchemaVersion));
  }
  if (Status s = sqlite::migrate(db, from); !s.ok()) return s.error();
  return std::unique_ptr<SessionStore>(std::move(store));
}

}  // namespace semmap::server
