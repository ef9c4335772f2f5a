#include "store.h"

#include <sqlite3.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "semmap/proto/wire.h"

namespace semmap::server {

using namespace proto;  // the API's JSON forms

namespace {

Error dbError(sqlite3* db, const std::string& what) {
  return makeError(ErrorCode::kIo, what + ": " + sqlite3_errmsg(db));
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

// Schema migrations; migration i takes the database from user_version i to i + 1.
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
};
static_assert(std::size(kMigrations) == Store::kSchemaVersion);

// Block layout, little-endian: per cell, u16 offset (dx | dy << 3 | dz << 6), u8 mask of the
// class slots in use (bit s = slot s), per slot in use (u16 class id, f32 probability), u32
// object, u32 last_observed, u16 observations. Slots keep their positions, so that a restored
// cell equals the saved one field for field.
constexpr int kBlockSide = 1 << kBlockBits;

std::int32_t floorShift(std::int32_t v) {
  return v >= 0 ? v / kBlockSide : -((-v + kBlockSide - 1) / kBlockSide);
}

template <class T>
void put(std::string& out, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  out.append(b, sizeof(T));
}

template <class T>
bool take(std::string_view& in, T& v) {
  if (in.size() < sizeof(T)) return false;
  std::memcpy(&v, in.data(), sizeof(T));
  in.remove_prefix(sizeof(T));
  return true;
}

}  // namespace

std::uint64_t blockOf(const VoxelKey& key) {
  return packVoxelKey(VoxelKey{floorShift(key.x), floorShift(key.y), floorShift(key.z)});
}

std::string encodeBlock(const SemanticMap& map, std::uint64_t block) {
  const VoxelKey b = unpackVoxelKey(block);
  std::string out;
  for (int dz = 0; dz < kBlockSide; ++dz) {
    for (int dy = 0; dy < kBlockSide; ++dy) {
      for (int dx = 0; dx < kBlockSide; ++dx) {
        const MapCell* cell =
            map.find(VoxelKey{b.x * kBlockSide + dx, b.y * kBlockSide + dy, b.z * kBlockSide + dz});
        if (cell == nullptr) continue;
        put(out, static_cast<std::uint16_t>(dx | dy << kBlockBits | dz << (2 * kBlockBits)));
        std::uint8_t slots = 0;
        for (int s = 0; s < MapCell::kSlots; ++s) {
          if (cell->classes[s] != kNoClass) slots |= static_cast<std::uint8_t>(1u << s);
        }
        put(out, slots);
        for (int s = 0; s < MapCell::kSlots; ++s) {
          if (cell->classes[s] == kNoClass) continue;
          put(out, cell->classes[s]);
          put(out, cell->p[s]);
        }
        put(out, cell->object);
        put(out, cell->last_observed);
        put(out, cell->observations);
      }
    }
  }
  return out;
}

Status decodeBlock(std::uint64_t block, std::string_view bytes, SemanticMap& map) {
  const VoxelKey b = unpackVoxelKey(block);
  std::vector<std::pair<VoxelKey, MapCell>> cells;
  const auto broken = [] { return makeError(ErrorCode::kIo, "a stored map block is corrupt"); };
  while (!bytes.empty()) {
    std::uint16_t offset = 0;
    std::uint8_t slots = 0;
    if (!take(bytes, offset) || !take(bytes, slots) ||
        offset >= kBlockSide * kBlockSide * kBlockSide || slots >= (1u << MapCell::kSlots)) {
      return broken();
    }
    MapCell cell;
    for (int s = 0; s < MapCell::kSlots; ++s) {
      if ((slots & (1u << s)) == 0) continue;
      if (!take(bytes, cell.classes[s]) || !take(bytes, cell.p[s])) return broken();
      if (cell.classes[s] >= map.classNames().size() || !(cell.p[s] >= 0.0f && cell.p[s] <= 1.0f)) {
        return broken();
      }
    }
    if (!take(bytes, cell.object) || !take(bytes, cell.last_observed) ||
        !take(bytes, cell.observations)) {
      return broken();
    }
    const int dx = offset & (kBlockSide - 1);
    const int dy = (offset >> kBlockBits) & (kBlockSide - 1);
    const int dz = offset >> (2 * kBlockBits);
    cells.push_back(
        {VoxelKey{b.x * kBlockSide + dx, b.y * kBlockSide + dy, b.z * kBlockSide + dz}, cell});
  }
  for (const auto& [key, cell] : cells) map.restoreCell(key, cell);
  return {};
}

Result<std::unique_ptr<Store>> Store::open(const std::string& path, SyncMode sync) {
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(path.c_str(), &db,
                      SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX,
                      nullptr) != SQLITE_OK) {
    Error e = makeError(ErrorCode::kIo, "cannot open the database " + path + ": " +
                                            (db ? sqlite3_errmsg(db) : "out of memory"));
    sqlite3_close(db);
    return e;
  }
  std::unique_ptr<Store> store(new Store(db));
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
  if (!version.ok() || version.step() != SQLITE_ROW)
    return dbError(db, "reading the schema version");
  const auto from = static_cast<int>(version.integer(0));
  if (from > kSchemaVersion) {
    return makeError(ErrorCode::kUnsupported,
                     "the database " + path + " has schema version " + std::to_string(from) +
                         ", newer than this server's " + std::to_string(kSchemaVersion));
  }
  for (int v = from; v < kSchemaVersion; ++v) {
    const std::string sql = std::string("BEGIN IMMEDIATE;") + kMigrations[v] +
                            "PRAGMA user_version=" + std::to_string(v + 1) + ";COMMIT;";
    if (Status s = store->exec(sql.c_str()); !s.ok()) {
      (void)store->exec("ROLLBACK");  // the migration's own error is the one to report
      return makeError(ErrorCode::kIo, "migrating the database to version " +
                                           std::to_string(v + 1) + ": " + s.error().message);
    }
  }
  return store;
}

Store::~Store() { sqlite3_close(db_); }

Status Store::exec(const char* sql) {
  char* message = nullptr;
  if (sqlite3_exec(db_, sql, nullptr, nullptr, &message) != SQLITE_OK) {
    const std::string m = message ? message : "unknown error";
    sqlite3_free(message);
    return makeError(ErrorCode::kIo, m);
  }
  return {};
}

namespace {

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

}  // namespace

Status Store::createSession(const SessionRow& row) {
  std::lock_guard lock(mutex_);
  Stmt s(db_,
         "INSERT INTO sessions(id, name, created, spec, frames, next_object_id, robot_pose) "
         "VALUES(?, ?, ?, ?, ?, ?, ?)");
  s.bind(1, row.id).bind(2, row.name).bind(3, row.created).bind(4, row.spec);
  s.bind(5, std::int64_t{row.frames}).bind(6, std::int64_t{row.next_object_id});
  s.bind(7, row.robot_pose);
  if (!s.ok()) return dbError(db_, "creating a session");
  const int rc = s.step();
  if (rc == SQLITE_CONSTRAINT) {
    return makeError(ErrorCode::kConflict, "a session named \"" + row.name + "\" exists already");
  }
  if (rc != SQLITE_DONE) return dbError(db_, "creating a session");
  stored_classes_[row.id] = 0;
  return {};
}

Status Store::deleteSession(const std::string& id) {
  std::lock_guard lock(mutex_);
  Stmt s(db_, "DELETE FROM sessions WHERE id = ?");
  s.bind(1, id);
  stored_classes_.erase(id);
  return s.run("deleting a session");
}

Result<std::vector<SessionRow>> Store::sessions() {
  std::lock_guard lock(mutex_);
  Stmt s(db_,
         "SELECT id, name, created, spec, frames, next_object_id, robot_pose FROM sessions "
         "ORDER BY created, id");
  std::vector<SessionRow> out;
  const Status read = s.eachRow("listing sessions", [&]() -> Status {
    SessionRow r;
    r.id = s.text(0);
    r.name = s.text(1);
    r.created = s.real(2);
    r.spec = s.text(3);
    r.frames = static_cast<std::uint32_t>(s.integer(4));
    r.next_object_id = static_cast<std::uint32_t>(s.integer(5));
    r.robot_pose = s.text(6);
    out.push_back(std::move(r));
    return {};
  });
  if (!read.ok()) return read.error();
  return out;
}

Status Store::putStatics(const std::string& session, const std::vector<FrameEdge>& edges) {
  std::lock_guard lock(mutex_);
  Transaction t(db_);
  if (Status s = t.begun(); !s.ok()) return s;
  Stmt s(db_, "INSERT OR REPLACE INTO static_transforms(session, child, edge) VALUES(?, ?, ?)");
  for (const FrameEdge& edge : edges) {
    s.bind(1, session).bind(2, edge.child).bind(3, toJson(edge).dump());
    if (Status st = s.run("storing a static transform"); !st.ok()) return st;
  }
  return t.commit();
}

Result<std::vector<FrameEdge>> Store::statics(const std::string& session) {
  std::lock_guard lock(mutex_);
  Stmt s(db_, "SELECT edge FROM static_transforms WHERE session = ? ORDER BY rowid");
  s.bind(1, session);
  std::vector<FrameEdge> out;
  const Status read = s.eachRow("reading static transforms", [&]() -> Status {
    auto e = parseEdge(json::parse(s.text(0), nullptr, false), "stored static transform");
    if (!e.ok()) return makeError(ErrorCode::kIo, e.error().message);
    out.push_back(*e);
    return {};
  });
  if (!read.ok()) return read.error();
  return out;
}

Status Store::putGrid(const std::string& session, const std::string& yaml,
                      const std::string& image) {
  std::lock_guard lock(mutex_);
  Stmt s(db_, "INSERT OR REPLACE INTO grids(session, yaml, image) VALUES(?, ?, ?)");
  s.bind(1, session).bind(2, yaml).blob(3, image);
  return s.run("storing a grid");
}

Result<std::optional<std::pair<std::string, std::string>>> Store::grid(const std::string& session) {
  std::lock_guard lock(mutex_);
  Stmt s(db_, "SELECT yaml, image FROM grids WHERE session = ?");
  s.bind(1, session);
  if (!s.ok()) return dbError(db_, "reading a grid");
  const int rc = s.step();
  if (rc == SQLITE_DONE) return std::optional<std::pair<std::string, std::string>>();
  if (rc != SQLITE_ROW) return dbError(db_, "reading a grid");
  return std::optional<std::pair<std::string, std::string>>(std::pair(s.text(0), s.text(1)));
}

Status Store::writeBlocks(const std::string& session, const SemanticMap& map,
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

Status Store::rewriteBlocks(const std::string& session, const SemanticMap& map) {
  Stmt clear(db_, "DELETE FROM blocks WHERE session = ?");
  clear.bind(1, session);
  if (Status s = clear.run("clearing map blocks"); !s.ok()) return s;
  std::vector<std::uint64_t> blocks;
  map.forEach([&](const VoxelKey& k, const MapCell&) { blocks.push_back(blockOf(k)); });
  return writeBlocks(session, map, std::move(blocks));
}

Status Store::writeClasses(const std::string& session, const SemanticMap& map) {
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

Status Store::writeObjects(const std::string& session, const std::vector<SemanticObject>& objects) {
  Stmt clear(db_, "DELETE FROM objects WHERE session = ?");
  clear.bind(1, session);
  if (Status st = clear.run("writing objects"); !st.ok()) return st;
  Stmt s(db_, "INSERT INTO objects(session, id, body) VALUES(?, ?, ?)");
  for (const SemanticObject& o : objects) {
    s.bind(1, session).bind(2, std::int64_t{o.id}).bind(3, toJson(o).dump());
    if (Status st = s.run("writing objects"); !st.ok()) return st;
  }
  return {};
}

Status Store::commitFrame(const std::string& session, const FrameRecord& frame,
                          const SemanticMap& map, const SemanticMap::Touched& touched,
                          const std::vector<SemanticObject>& objects,
                          std::uint32_t next_object_id) {
  std::lock_guard lock(mutex_);
  // The classes are counted again inside the transaction: a rolled-back frame writes them anew.
  const std::size_t classes_before = stored_classes_[session];
  Transaction t(db_);
  if (Status s = t.begun(); !s.ok()) return s;
  auto fail = [&](Status s) {
    stored_classes_[session] = classes_before;
    return s;
  };
  Stmt log(db_,
           "INSERT INTO frames(session, sequence, stamp, received, meta, result, robot_pose) "
           "VALUES(?, ?, ?, ?, ?, ?, ?)");
  log.bind(1, session).bind(2, std::int64_t{frame.sequence}).bind(3, frame.stamp);
  log.bind(4, frame.received).bind(5, frame.meta).bind(6, frame.result).bind(7, frame.robot_pose);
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
  Stmt counters(db_,
                "UPDATE sessions SET frames = ?, next_object_id = ?, robot_pose = ? WHERE id = ?");
  counters.bind(1, std::int64_t{frame.sequence}).bind(2, std::int64_t{next_object_id});
  counters.bind(3, frame.robot_pose).bind(4, session);
  if (Status s = counters.run("updating the session"); !s.ok()) return fail(s);
  if (Status s = t.commit(); !s.ok()) return fail(s);
  return {};
}

Status Store::replaceMap(const std::string& session, const SemanticMap& map,
                         const std::vector<SemanticObject>& objects, std::uint32_t next_object_id) {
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

Status Store::loadMap(const std::string& session, SemanticMap& map) {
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

Result<std::vector<SemanticObject>> Store::objects(const std::string& session) {
  std::lock_guard lock(mutex_);
  Stmt s(db_, "SELECT body FROM objects WHERE session = ? ORDER BY id");
  s.bind(1, session);
  std::vector<SemanticObject> out;
  const Status read = s.eachRow("reading objects", [&]() -> Status {
    auto o = parseObject(json::parse(s.text(0), nullptr, false));
    if (!o.ok()) return o.error();
    out.push_back(*o);
    return {};
  });
  if (!read.ok()) return read.error();
  return out;
}

Result<std::vector<Store::FrameLogEntry>> Store::frames(const std::string& session,
                                                        std::uint32_t after, std::uint32_t limit) {
  std::lock_guard lock(mutex_);
  Stmt s(db_,
         "SELECT sequence, stamp, received, meta, result, robot_pose, "
         "EXISTS(SELECT 1 FROM raw_parts r WHERE r.session = f.session AND r.sequence = "
         "f.sequence) FROM frames f WHERE session = ? AND sequence > ? ORDER BY sequence LIMIT ?");
  s.bind(1, session).bind(2, std::int64_t{after}).bind(3, std::int64_t{limit});
  std::vector<FrameLogEntry> out;
  const Status read = s.eachRow("reading the frame log", [&]() -> Status {
    FrameLogEntry e;
    e.sequence = static_cast<std::uint32_t>(s.integer(0));
    e.stamp = s.real(1);
    e.received = s.real(2);
    e.meta = s.text(3);
    e.result = s.text(4);
    e.robot_pose = s.text(5);
    e.has_raw = s.integer(6) != 0;
    out.push_back(std::move(e));
    return {};
  });
  if (!read.ok()) return read.error();
  return out;
}

Result<std::vector<Store::Pose>> Store::trajectory(const std::string& session) {
  std::lock_guard lock(mutex_);
  Stmt s(db_, "SELECT sequence, stamp, robot_pose FROM frames WHERE session = ? ORDER BY sequence");
  s.bind(1, session);
  std::vector<Pose> out;
  const Status read = s.eachRow("reading the trajectory", [&]() -> Status {
    out.push_back({static_cast<std::uint32_t>(s.integer(0)), s.real(1), s.text(2)});
    return {};
  });
  if (!read.ok()) return read.error();
  return out;
}

Result<std::vector<std::pair<std::string, std::string>>> Store::rawParts(const std::string& session,
                                                                         std::uint32_t sequence) {
  std::lock_guard lock(mutex_);
  Stmt s(db_, "SELECT name, bytes FROM raw_parts WHERE session = ? AND sequence = ? ORDER BY name");
  s.bind(1, session).bind(2, std::int64_t{sequence});
  std::vector<std::pair<std::string, std::string>> out;
  const Status read = s.eachRow("reading a raw frame", [&]() -> Status {
    out.emplace_back(s.text(0), s.text(1));
    return {};
  });
  if (!read.ok()) return read.error();
  return out;
}

Result<std::string> Store::integrityCheck() {
  std::lock_guard lock(mutex_);
  Stmt s(db_, "PRAGMA integrity_check");
  if (!s.ok() || s.step() != SQLITE_ROW) return dbError(db_, "checking integrity");
  return s.text(0);
}

}  // namespace semmap::server
