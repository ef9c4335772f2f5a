#include "sqlite_store.h"

#include <sqlite3.h>

#include <algorithm>
#include <cstring>
#include <mutex>
#include <unordered_map>

#include <nlohmann/json.hpp>

#include "semmap/mapping/block_codec.h"
#include "semmap/proto/json.h"
#include "semmap/proto/query.h"

namespace semmap::server {

namespace {

using nlohmann::json;

// A failure of the database while serving: the store is unavailable for the moment (a full disk,
// a lock held too long, an I/O error), and the same request may succeed once it is back, so it
// is a 503, never a 500.
Error dbError(sqlite3* db, const std::string& what) {
  return makeError(ErrorCode::kUnavailable,
                   "the store cannot serve: " + what + ": " + sqlite3_errmsg(db));
}

// A prepared statement, finalized on scope exit.
class Stmt {
 public:
  Stmt(sqlite3* db, const char* sql) : db_(db) {
    if (sqlite3_prepare_v2(db, sql, -1, &stmt_, nullptr) != SQLITE_OK) stmt_ = nullptr;
  }
  ~Stmt() { sqlite3_finalize(stmt_); }
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;

  bool ok() const { return stmt_ != nullptr; }
  Stmt& bind(int i, const std::string& s) {
    sqlite3_bind_text(stmt_, i, s.data(), static_cast<int>(s.size()), SQLITE_TRANSIENT);
    return *this;
  }
  Stmt& blob(int i, std::string_view s) {
    sqlite3_bind_blob(stmt_, i, s.data(), static_cast<int>(s.size()), SQLITE_TRANSIENT);
    return *this;
  }
  Stmt& bind(int i, double v) {
    sqlite3_bind_double(stmt_, i, v);
    return *this;
  }
  Stmt& bind(int i, std::int64_t v) {
    sqlite3_bind_int64(stmt_, i, v);
    return *this;
  }
  /// SQLITE_ROW, SQLITE_DONE or an error code.
  int step() { return sqlite3_step(stmt_); }
  void reset() {
    sqlite3_reset(stmt_);
    sqlite3_clear_bindings(stmt_);
  }
  std::string text(int col) const {
    const auto* p = sqlite3_column_blob(stmt_, col);
    const int n = sqlite3_column_bytes(stmt_, col);
    return p == nullptr ? std::string() : std::string(static_cast<const char*>(p), n);
  }
  std::int64_t integer(int col) const { return sqlite3_column_int64(stmt_, col); }
  double real(int col) const { return sqlite3_column_double(stmt_, col); }

  /// Steps through every row, calling row() for each (it returns a Status; an error stops the
  /// walk and is returned); an SQLite error, also one after the last row, is an error too.
  template <class F>
  Status eachRow(const std::string& what, F&& row) {
    if (!ok()) return dbError(db_, what);
    int rc = 0;
    while ((rc = step()) == SQLITE_ROW) {
      if (Status st = row(); !st.ok()) return st;
    }
    if (rc != SQLITE_DONE) return dbError(db_, what);
    return {};
  }

  /// Runs a statement that returns no rows.
  Status run(const std::string& what) {
    if (!ok()) return dbError(db_, what);
    const int rc = step();
    if (rc != SQLITE_DONE && rc != SQLITE_ROW) return dbError(db_, what);
    reset();
    return {};
  }

 private:
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
};

// Schema migrations in SQL; migration i takes the database from user_version i to i + 1.
// Version 2 keeps poses, static transforms and objects in rows of their own instead of the
// API's JSON forms; its data moves in migrateToV2() after the SQL below made the new tables.
constexpr const char* kMigrations[] = {
    R"sql(
CREATE TABLE sessions (
  id TEXT PRIMARY KEY,
  name TEXT NOT NULL UNIQUE,
  created REAL NOT NULL,
  spec TEXT NOT NULL,
  frames INTEGER NOT NULL DEFAULT 0,
  next_object_id INTEGER NOT NULL DEFAULT 1,
  robot_pose TEXT NOT NULL DEFAULT ''
);
CREATE TABLE static_transforms (
  session TEXT NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
  child TEXT NOT NULL,
  edge TEXT NOT NULL,
  PRIMARY KEY (session, child)
);
CREATE TABLE grids (
  session TEXT PRIMARY KEY REFERENCES sessions(id) ON DELETE CASCADE,
  yaml TEXT NOT NULL,
  image BLOB NOT NULL
);
CREATE TABLE classes (
  session TEXT NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
  id INTEGER NOT NULL,
  name TEXT NOT NULL,
  PRIMARY KEY (session, id)
);
CREATE TABLE blocks (
  session TEXT NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
  block INTEGER NOT NULL,
  cells BLOB NOT NULL,
  PRIMARY KEY (session, block)
) WITHOUT ROWID;
CREATE TABLE objects (
  session TEXT NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
  id INTEGER NOT NULL,
  body TEXT NOT NULL,
  PRIMARY KEY (session, id)
);
CREATE TABLE frames (
  session TEXT NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
  sequence INTEGER NOT NULL,
  stamp REAL NOT NULL,
  received REAL NOT NULL,
  meta TEXT NOT NULL,
  result TEXT NOT NULL,
  robot_pose TEXT NOT NULL,
  PRIMARY KEY (session, sequence)
);
CREATE TABLE raw_parts (
  session TEXT NOT NULL,
  sequence INTEGER NOT NULL,
  name TEXT NOT NULL,
  bytes BLOB NOT NULL,
  PRIMARY KEY (session, sequence, name),
  FOREIGN KEY (session, sequence) REFERENCES frames(session, sequence) ON DELETE CASCADE
);
)sql",
    R"sql(
ALTER TABLE sessions ADD COLUMN pose BLOB;
CREATE TABLE static_edges (
  session TEXT NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
  child TEXT NOT NULL,
  parent TEXT NOT NULL,
  pose BLOB NOT NULL,
  PRIMARY KEY (session, child)
);
CREATE TABLE object_rows (
  session TEXT NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
  id INTEGER NOT NULL,
  class TEXT NOT NULL,
  cx REAL NOT NULL, cy REAL NOT NULL, cz REAL NOT NULL,
  min_x REAL NOT NULL, min_y REAL NOT NULL, min_z REAL NOT NULL,
  max_x REAL NOT NULL, max_y REAL NOT NULL, max_z REAL NOT NULL,
  confidence REAL NOT NULL,
  voxels INTEGER NOT NULL,
  observations INTEGER NOT NULL,
  first_seen REAL NOT NULL,
  last_seen REAL NOT NULL,
  PRIMARY KEY (session, id)
);
ALTER TABLE frames ADD COLUMN pose BLOB;
)sql",
};
static_assert(std::size(kMigrations) == kSqliteSchemaVersion);

// A pose as stored: the 3 x 4 matrix, row-major, as 12 native doubles, so that it comes back bit
// for bit.
std::string poseBytes(const Eigen::Isometry3d& T) {
  double m[12];
  for (int i = 0; i < 12; ++i) m[i] = T.matrix()(i / 4, i % 4);
  return std::string(reinterpret_cast<const char*>(m), sizeof m);
}

Result<Eigen::Isometry3d> poseOf(const std::string& bytes) {
  if (bytes.size() != 12 * sizeof(double)) {
    return makeError(ErrorCode::kIo, "a stored pose is corrupt");
  }
  double m[12];
  std::memcpy(m, bytes.data(), sizeof m);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 12; ++i) T.matrix()(i / 4, i % 4) = m[i];
  return T;
}

// Version 1 kept a pose as the JSON array of its matrix's 12 numbers.
Result<std::string> v1PoseBytes(const std::string& text) {
  const json j = json::parse(text, nullptr, false);
  if (!j.is_array() || j.size() != 12) return makeError(ErrorCode::kIo, "a stored pose is corrupt");
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 12; ++i) {
    if (!j[i].is_number()) return makeError(ErrorCode::kIo, "a stored pose is corrupt");
    T.matrix()(i / 4, i % 4) = j[i].get<double>();
  }
  return poseBytes(T);
}

// One object as its row.
Status insertObject(sqlite3* db, const std::string& session, const SemanticObject& o) {
  Stmt s(db,
         "INSERT INTO object_rows(session, id, class, cx, cy, cz, min_x, min_y, min_z, max_x, "
         "max_y, max_z, confidence, voxels, observations, first_seen, last_seen) "
         "VALUES(?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  s.bind(1, session).bind(2, std::int64_t{o.id}).bind(3, o.class_name);
  for (int i = 0; i < 3; ++i) {
    s.bind(4 + i, static_cast<double>(o.centroid[i]));
    s.bind(7 + i, static_cast<double>(o.box.min[i]));
    s.bind(10 + i, static_cast<double>(o.box.max[i]));
  }
  s.bind(13, static_cast<double>(o.confidence)).bind(14, static_cast<std::int64_t>(o.voxels));
  s.bind(15, std::int64_t{o.observations}).bind(16, o.first_seen).bind(17, o.last_seen);
  return s.run("writing objects");
}

// The poses of `table` (sessions, frames): version 1's robot_pose text into version 2's pose.
Status migratePoses(sqlite3* db, const std::string& table) {
  const std::string what = "migrating the poses of " + table;
  Stmt read(db, ("SELECT rowid, robot_pose FROM " + table + " WHERE robot_pose != ''").c_str());
  Stmt write(db, ("UPDATE " + table + " SET pose = ? WHERE rowid = ?").c_str());
  std::vector<std::pair<std::int64_t, std::string>> poses;
  if (Status s = read.eachRow(what,
                              [&]() -> Status {
                                poses.emplace_back(read.integer(0), read.text(1));
                                return {};
                              });
      !s.ok()) {
    return s;
  }
  for (const auto& [row, text] : poses) {
    auto bytes = v1PoseBytes(text);
    if (!bytes.ok()) return bytes.error();
    write.blob(1, *bytes).bind(2, row);
    if (Status s = write.run(what); !s.ok()) return s;
  }
  return {};
}

// Moves version 1's JSON rows into version 2's own rows, then drops the old columns and tables.
// Runs inside the migration's transaction.
Status migrateToV2(sqlite3* db) {
  for (const char* table : {"sessions", "frames"}) {
    if (Status s = migratePoses(db, table); !s.ok()) return s;
  }
  {
    Stmt read(db, "SELECT session, child, edge FROM static_transforms ORDER BY rowid");
    Stmt write(db, "INSERT INTO static_edges(session, child, parent, pose) VALUES(?, ?, ?, ?)");
    std::vector<std::tuple<std::string, std::string, std::string>> edges;
    if (Status s = read.eachRow("migrating static transforms",
                                [&]() -> Status {
                                  edges.emplace_back(read.text(0), read.text(1), read.text(2));
                                  return {};
                                });
        !s.ok()) {
      return s;
    }
    for (const auto& [session, child, text] : edges) {
      auto e = proto::parseEdge(json::parse(text, nullptr, false), "stored static transform");
      if (!e.ok()) return makeError(ErrorCode::kIo, e.error().message);
      write.bind(1, session)
          .bind(2, child)
          .bind(3, e->parent)
          .blob(4, poseBytes(e->T_parent_child));
      if (Status s = write.run("migrating static transforms"); !s.ok()) return s;
    }
  }
  {
    Stmt read(db, "SELECT session, body FROM objects ORDER BY session, id");
    std::vector<std::pair<std::string, SemanticObject>> objects;
    if (Status s = read.eachRow(
            "migrating objects",
            [&]() -> Status {
              proto::Object o;
              if (Status st = proto::fromJson(json::parse(read.text(1), nullptr, false), o);
                  !st.ok()) {
                return makeError(ErrorCode::kIo, "stored object: " + st.error().message);
              }
              SemanticObject so;
              so.id = o.id;
              so.class_name = o.class_name;
              so.centroid = o.centroid;
              so.box = o.box;
              so.confidence = o.confidence;
              so.voxels = o.voxels;
              so.observations = o.observations;
              so.first_seen = o.first_seen_s;
              so.last_seen = o.last_seen_s;
              objects.emplace_back(read.text(0), so);
              return {};
            });
        !s.ok()) {
      return s;
    }
    for (const auto& [session, o] : objects) {
      if (Status s = insertObject(db, session, o); !s.ok()) return s;
    }
  }
  for (const char* sql : {"DROP TABLE objects", "DROP TABLE static_transforms",
                          "ALTER TABLE sessions DROP COLUMN robot_pose",
                          "ALTER TABLE frames DROP COLUMN robot_pose"}) {
    if (sqlite3_exec(db, sql, nullptr, nullptr, nullptr) != SQLITE_OK) {
      return dbError(db, "migrating to version 2");
    }
  }
  return {};
}

// BEGIN IMMEDIATE ... COMMIT, rolled back unless committed.
class Transaction {
 public:
  explicit Transaction(sqlite3* db) : db_(db) {
    ok_ = sqlite3_exec(db, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr) == SQLITE_OK;
  }
  ~Transaction() {
    if (ok_ && !done_) sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
  }
  Status begun() const { return ok_ ? Status{} : dbError(db_, "beginning a transaction"); }
  Status commit() {
    if (sqlite3_exec(db_, "COMMIT", nullptr, nullptr, nullptr) != SQLITE_OK) {
      return dbError(db_, "committing");
    }
    done_ = true;
    return {};
  }

 private:
  sqlite3* db_;
  bool ok_ = false;
  bool done_ = false;
};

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
    Stmt s(db_,
           "INSERT INTO sessions(id, name, created, spec, frames, next_object_id, pose) "
           "VALUES(?, ?, ?, ?, ?, ?, ?)");
    s.bind(1, row.id).bind(2, row.name).bind(3, row.created_s).bind(4, row.spec);
    s.bind(5, std::int64_t{row.frames}).bind(6, std::int64_t{row.next_object_id});
    if (row.T_map_base) s.blob(7, poseBytes(*row.T_map_base));
    if (!s.ok()) return dbError(db_, "creating a session");
    const int rc = s.step();
    if (rc == SQLITE_CONSTRAINT) {
      return makeError(ErrorCode::kConflict, "a session named \"" + row.name + "\" exists already");
    }
    if (rc != SQLITE_DONE) return dbError(db_, "creating a session");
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
    Stmt s(db_,
           "SELECT id, name, created, spec, frames, next_object_id, pose FROM sessions "
           "ORDER BY created, id");
    std::vector<SessionRow> out;
    const Status read = s.eachRow("listing sessions", [&]() -> Status {
      SessionRow r;
      r.id = s.text(0);
      r.name = s.text(1);
      r.created_s = s.real(2);
      r.spec = s.text(3);
      r.frames = static_cast<std::uint32_t>(s.integer(4));
      r.next_object_id = static_cast<std::uint32_t>(s.integer(5));
      if (const std::string pose = s.text(6); !pose.empty()) {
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
    // The classes are counted again inside the transaction: a rolled-back frame writes them
    // anew.
    const std::size_t classes_before = stored_classes_[session];
    Transaction t(db_);
    if (Status s = t.begun(); !s.ok()) return s;
    auto fail = [&](Status s) {
      stored_classes_[session] = classes_before;
      return s;
    };
    const std::string pose = poseBytes(frame.T_map_base);
    Stmt log(db_,
             "INSERT INTO frames(session, sequence, stamp, received, meta, result, pose) "
             "VALUES(?, ?, ?, ?, ?, ?, ?)");
    log.bind(1, session).bind(2, std::int64_t{frame.sequence}).bind(3, frame.stamp_s);
    log.bind(4, frame.received_s).bind(5, frame.meta).bind(6, frame.result).blob(7, pose);
    if (Status s = log.run("writing the frame log"); !s.ok()) return fail(s);
    Stmt raw(db_, "INSERT INTO raw_parts(session, sequence, name, bytes) VALUES(?, ?, ?, ?)");
    for (const auto& [name, bytes] : frame.raw_parts) {
      raw.bind(1, session).bind(2, std::int64_t{frame.sequence}).bind(3, name).blob(4, bytes);
      if (Status s = raw.run("writing a raw frame"); !s.ok()) return fail(s);
    }
    if (Status s = writeClasses(session, map); !s.ok()) return fail(s);
    if (touched.all) {
      if (Status s = rewriteBlocks(session, map); !s.ok()) return fail(s);
    } else {
      std::vector<std::uint64_t> blocks;
      blocks.reserve(touched.keys.size());
      for (std::uint64_t k : touched.keys) blocks.push_back(blockOf(unpackVoxelKey(k)));
      if (Status s = writeBlocks(session, map, std::move(blocks)); !s.ok()) return fail(s);
    }
    if (Status s = writeObjects(session, objects); !s.ok()) return fail(s);
    Stmt counters(db_, "UPDATE sessions SET frames = ?, next_object_id = ?, pose = ? WHERE id = ?");
    counters.bind(1, std::int64_t{frame.sequence}).bind(2, std::int64_t{next_object_id});
    counters.blob(3, pose).bind(4, session);
    if (Status s = counters.run("updating the session"); !s.ok()) return fail(s);
    if (Status s = t.commit(); !s.ok()) return fail(s);
    return {};
  }

  Status replaceMap(const std::string& session, const SemanticMap& map,
                    const std::vector<SemanticObject>& objects,
                    std::uint32_t next_object_id) override {
    std::lock_guard lock(mutex_);
    const std::size_t classes_before = stored_classes_[session];
    Transaction t(db_);
    if (Status s = t.begun(); !s.ok()) return s;
    auto fail = [&](Status s) {
      stored_classes_[session] = classes_before;
      return s;
    };
    Stmt forget(db_, "DELETE FROM classes WHERE session = ?");
    forget.bind(1, session);
    if (Status s = forget.run("clearing classes"); !s.ok()) return fail(s);
    stored_classes_[session] = 0;
    if (Status s = writeClasses(session, map); !s.ok()) return fail(s);
    if (Status s = rewriteBlocks(session, map); !s.ok()) return fail(s);
    if (Status s = writeObjects(session, objects); !s.ok()) return fail(s);
    Stmt counters(db_, "UPDATE sessions SET next_object_id = ? WHERE id = ?");
    counters.bind(1, std::int64_t{next_object_id}).bind(2, session);
    if (Status s = counters.run("updating the session"); !s.ok()) return fail(s);
    return t.commit().ok() ? Status{} : fail(dbError(db_, "committing"));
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

  Result<std::string> integrityCheck() override {
    std::lock_guard lock(mutex_);
    Stmt s(db_, "PRAGMA integrity_check");
    if (!s.ok() || s.step() != SQLITE_ROW) return dbError(db_, "checking integrity");
    return s.text(0);
  }

 private:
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
  for (int v = from; v < kSqliteSchemaVersion; ++v) {
    Transaction t(db);
    if (Status s = t.begun(); !s.ok()) return s.error();
    Status step = store->exec(kMigrations[v]);
    if (step.ok() && v + 1 == 2) step = migrateToV2(db);
    if (step.ok()) step = store->exec(("PRAGMA user_version=" + std::to_string(v + 1)).c_str());
    if (step.ok()) step = t.commit();
    if (!step.ok()) {
      return makeError(ErrorCode::kIo, "migrating the database to version " +
                                           std::to_string(v + 1) + ": " + step.error().message);
    }
  }
  return std::unique_ptr<SessionStore>(std::move(store));
}

}  // namespace semmap::server
