// The SQLite backend's schema: the migrations in SQL, and the data moves between versions that
// SQL alone cannot make.
#include <tuple>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "semmap/mapping/block_codec.h"
#include "semmap/proto/json.h"
#include "semmap/proto/query.h"
#include "sqlite_store.h"
#include "sqlite_util.h"

namespace semmap::server::sqlite {

namespace {

using nlohmann::json;

// Schema migrations in SQL; migration i takes the database from user_version i to i + 1.
// Version 2 keeps poses, static transforms and objects in rows of their own instead of the
// API's JSON forms; its data moves in migrateToV2() after the SQL below made the new tables.
// Version 3 keeps a session's settings in rows of their own (session_settings, moved from the
// specification's JSON by migrateToV3()) and adds the sessions' named regions.
// The instances version gives every stored cell its owner's evidence; migrateBlocksToInstances()
// rewrites the blocks (no SQL of its own).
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
    R"sql(
CREATE TABLE session_settings (
  session TEXT NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
  ord INTEGER NOT NULL,
  key TEXT NOT NULL,
  value TEXT NOT NULL,
  PRIMARY KEY (session, key)
);
CREATE TABLE regions (
  session TEXT NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
  ord INTEGER NOT NULL,
  name TEXT NOT NULL,
  polygon BLOB NOT NULL,
  floor_z REAL,
  ceiling_z REAL,
  PRIMARY KEY (session, ord)
);
)sql",
    "",
};
static_assert(std::size(kMigrations) == kSqliteSchemaVersion);
constexpr int kInstancesVersion = 4;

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

// Moves version 2's specification JSON into version 3's setting rows, then drops the column.
// Runs inside the migration's transaction.
Status migrateToV3(sqlite3* db) {
  Stmt read(db, "SELECT id, spec FROM sessions ORDER BY rowid");
  std::vector<std::pair<std::string, std::string>> specs;
  if (Status s = read.eachRow("migrating session settings",
                              [&]() -> Status {
                                specs.emplace_back(read.text(0), read.text(1));
                                return {};
                              });
      !s.ok()) {
    return s;
  }
  for (const auto& [session, spec] : specs) {
    auto rows = settingRowsOfSpecJson(spec);
    if (!rows.ok())
      return makeError(ErrorCode::kIo, "session " + session + ": " + rows.error().message);
    if (Status s = insertSettings(db, session, *rows); !s.ok()) return s;
  }
  if (sqlite3_exec(db, "ALTER TABLE sessions DROP COLUMN spec", nullptr, nullptr, nullptr) !=
      SQLITE_OK) {
    return dbError(db, "migrating to version 3");
  }
  return {};
}

// Rewrites every stored block in the layout with the owner's evidence (blockWithEvidence()).
// Runs inside the migration's transaction.
Status migrateBlocksToInstances(sqlite3* db) {
  std::vector<std::tuple<std::string, std::int64_t, std::string>> blocks;
  Stmt read(db, "SELECT session, block, cells FROM blocks");
  if (Status s =
          read.eachRow("reading map blocks",
                       [&]() -> Status {
                         auto cells = blockWithEvidence(read.text(2));
                         if (!cells.ok()) {
                           return makeError(ErrorCode::kIo, "session " + read.text(0) + ": " +
                                                                cells.error().message);
                         }
                         blocks.emplace_back(read.text(0), read.integer(1), std::move(*cells));
                         return {};
                       });
      !s.ok()) {
    return s;
  }
  Stmt write(db, "UPDATE blocks SET cells = ? WHERE session = ? AND block = ?");
  for (const auto& [session, block, cells] : blocks) {
    write.blob(1, cells).bind(2, session).bind(3, block);
    if (Status s = write.run("rewriting map blocks"); !s.ok()) return s;
  }
  return {};
}

}  // namespace

Status insertSettings(sqlite3* db, const std::string& session, const SettingRows& rows) {
  Stmt s(db, "INSERT INTO session_settings(session, ord, key, value) VALUES(?, ?, ?, ?)");
  for (std::size_t i = 0; i < rows.size(); ++i) {
    s.bind(1, session).bind(2, static_cast<std::int64_t>(i)).bind(3, rows[i].first);
    s.bind(4, rows[i].second);
    if (Status st = s.run("storing session settings"); !st.ok()) return st;
  }
  return {};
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

Status migrate(sqlite3* db, int from) {
  for (int v = from; v < kSqliteSchemaVersion; ++v) {
    Transaction t(db);
    if (Status s = t.begun(); !s.ok()) return s;
    Status step = sqlite3_exec(db, kMigrations[v], nullptr, nullptr, nullptr) == SQLITE_OK
                      ? Status{}
                      : dbError(db, "the migration's SQL");
    if (step.ok() && v + 1 == 2) step = migrateToV2(db);
    if (step.ok() && v + 1 == 3) step = migrateToV3(db);
    if (step.ok() && v + 1 == kInstancesVersion) step = migrateBlocksToInstances(db);
    const std::string version = "PRAGMA user_version=" + std::to_string(v + 1);
    if (step.ok() && sqlite3_exec(db, version.c_str(), nullptr, nullptr, nullptr) != SQLITE_OK) {
      step = dbError(db, "setting the schema version");
    }
    if (step.ok()) step = t.commit();
    if (!step.ok()) {
      return makeError(ErrorCode::kIo, "migrating the database to version " +
                                           std::to_string(v + 1) + ": " + step.error().message);
    }
  }
  return {};
}

}  // namespace semmap::server::sqlite
