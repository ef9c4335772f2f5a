// The PostgreSQL backend's schema: the same tables as SQLite's current version, with its own
// version table (semmap_schema) and migrations.
#include <iterator>

#include "pg_store.h"
#include "pg_util.h"
#include "semmap/mapping/block_codec.h"

namespace semmap::server::pg {

namespace {

// Migration i takes the database from version i to i + 1; version 0 is an empty database.
// Version 2 keeps a session's settings in rows of their own (session_settings, moved from the
// specification's JSON by moveSpecs()) and adds the sessions' named regions.
// static_edges.ord keeps the order in which each child's transform was last set, which is what
// SQLite's rowid gives.
// The instances version gives every stored cell its owner's evidence; migrateBlocksToInstances()
// rewrites the blocks (no SQL of its own).
constexpr const char* kMigrations[] = {
    R"sql(
CREATE TABLE sessions (
  id TEXT PRIMARY KEY,
  name TEXT NOT NULL UNIQUE,
  created DOUBLE PRECISION NOT NULL,
  spec TEXT NOT NULL,
  frames BIGINT NOT NULL DEFAULT 0,
  next_object_id BIGINT NOT NULL DEFAULT 1,
  pose BYTEA
);
CREATE TABLE static_edges (
  session TEXT NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
  child TEXT NOT NULL,
  parent TEXT NOT NULL,
  pose BYTEA NOT NULL,
  ord BIGSERIAL NOT NULL,
  PRIMARY KEY (session, child)
);
CREATE TABLE grids (
  session TEXT PRIMARY KEY REFERENCES sessions(id) ON DELETE CASCADE,
  yaml TEXT NOT NULL,
  image BYTEA NOT NULL
);
CREATE TABLE classes (
  session TEXT NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
  id BIGINT NOT NULL,
  name TEXT NOT NULL,
  PRIMARY KEY (session, id)
);
CREATE TABLE blocks (
  session TEXT NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
  block BIGINT NOT NULL,
  cells BYTEA NOT NULL,
  PRIMARY KEY (session, block)
);
CREATE TABLE object_rows (
  session TEXT NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
  id BIGINT NOT NULL,
  class TEXT NOT NULL,
  cx DOUBLE PRECISION NOT NULL, cy DOUBLE PRECISION NOT NULL, cz DOUBLE PRECISION NOT NULL,
  min_x DOUBLE PRECISION NOT NULL, min_y DOUBLE PRECISION NOT NULL,
  min_z DOUBLE PRECISION NOT NULL,
  max_x DOUBLE PRECISION NOT NULL, max_y DOUBLE PRECISION NOT NULL,
  max_z DOUBLE PRECISION NOT NULL,
  confidence DOUBLE PRECISION NOT NULL,
  voxels BIGINT NOT NULL,
  observations BIGINT NOT NULL,
  first_seen DOUBLE PRECISION NOT NULL,
  last_seen DOUBLE PRECISION NOT NULL,
  PRIMARY KEY (session, id)
);
CREATE TABLE frames (
  session TEXT NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
  sequence BIGINT NOT NULL,
  stamp DOUBLE PRECISION NOT NULL,
  received DOUBLE PRECISION NOT NULL,
  meta TEXT NOT NULL,
  result TEXT NOT NULL,
  pose BYTEA NOT NULL,
  PRIMARY KEY (session, sequence)
);
CREATE TABLE raw_parts (
  session TEXT NOT NULL,
  sequence BIGINT NOT NULL,
  name TEXT NOT NULL,
  bytes BYTEA NOT NULL,
  PRIMARY KEY (session, sequence, name),
  FOREIGN KEY (session, sequence) REFERENCES frames(session, sequence) ON DELETE CASCADE
);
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
  polygon BYTEA NOT NULL,
  floor_z DOUBLE PRECISION,
  ceiling_z DOUBLE PRECISION,
  PRIMARY KEY (session, ord)
);
)sql",
    // Version 3: replicas sharing the store (lease_store.h). A session's lease row lives as long
    // as the session; expiry is the database's clock.
    R"sql(
CREATE TABLE session_leases (
  session TEXT PRIMARY KEY REFERENCES sessions(id) ON DELETE CASCADE,
  owner TEXT NOT NULL,
  url TEXT NOT NULL,
  epoch BIGINT NOT NULL,
  expires TIMESTAMPTZ NOT NULL
);
CREATE INDEX session_leases_owner ON session_leases(owner);
CREATE TABLE replicas (
  id TEXT PRIMARY KEY,
  url TEXT NOT NULL,
  sessions INTEGER NOT NULL,
  seen TIMESTAMPTZ NOT NULL
);
)sql",
    // Version 4: instances. Its step is migrateBlocksToInstances(); PostgreSQL takes no empty
    // statement.
    "SELECT 1",
};
static_assert(std::size(kMigrations) == kPgSchemaVersion);
constexpr int kInstancesVersion = 4;

// Any number, the same in every semmapd: the lock that makes servers starting together migrate
// one after the other.
constexpr const char* kMigrationLock = "SELECT pg_advisory_xact_lock(5367390217)";

// Moves version 1's specification JSON into version 2's setting rows, then drops the column.
// Runs inside the migration's transaction.
Status moveSpecs(Conn& c) {
  auto specs = c.exec("migrating session settings", "SELECT id, spec FROM sessions");
  if (!specs.ok()) return specs.error();
  for (int i = 0; i < specs->size(); ++i) {
    auto rows = settingRowsOfSpecJson(specs->text(i, 1));
    if (!rows.ok()) {
      return makeError(ErrorCode::kIo,
                       "session " + specs->text(i, 0) + ": " + rows.error().message);
    }
    if (Status s = insertSettings(c, specs->text(i, 0), *rows); !s.ok()) return s;
  }
  return c.run("migrating session settings", "ALTER TABLE sessions DROP COLUMN spec");
}

// Rewrites every stored block in the layout with the owner's evidence (blockWithEvidence()).
// Runs inside the migration's transaction.
Status migrateBlocksToInstances(Conn& c) {
  auto blocks = c.exec("reading map blocks", "SELECT session, block, cells FROM blocks");
  if (!blocks.ok()) return blocks.error();
  for (int i = 0; i < blocks->size(); ++i) {
    auto cells = blockWithEvidence(blocks->bytes(i, 2));
    if (!cells.ok()) {
      return makeError(ErrorCode::kIo,
                       "session " + blocks->text(i, 0) + ": " + cells.error().message);
    }
    if (Status s = statusOf(c.exec("rewriting map blocks",
                                   "UPDATE blocks SET cells = $1 WHERE session = $2 AND block = $3",
                                   Params()
                                       .bytes(std::move(*cells))
                                       .text(blocks->text(i, 0))
                                       .integer(blocks->integer(i, 1))));
        !s.ok()) {
      return s;
    }
  }
  return {};
}

}  // namespace

Status insertSettings(Conn& c, const std::string& session, const SettingRows& rows) {
  for (std::size_t i = 0; i < rows.size(); ++i) {
    Params p;
    p.text(session).integer(static_cast<std::int64_t>(i)).text(rows[i].first).text(rows[i].second);
    if (Status s = statusOf(c.exec("storing session settings",
                                   "INSERT INTO session_settings(session, ord, key, value) "
                                   "VALUES($1, $2, $3, $4)",
                                   p));
        !s.ok()) {
      return s;
    }
  }
  return {};
}

Status migrate(Conn& c) {
  for (;;) {
    Transaction t(c);
    if (Status s = t.begun(); !s.ok()) return s;
    if (Status s = c.run("locking the schema", kMigrationLock); !s.ok()) return s;
    if (Status s = c.run("creating the version table",
                         "CREATE TABLE IF NOT EXISTS semmap_schema (version INTEGER NOT NULL)");
        !s.ok()) {
      return s;
    }
    auto v = c.exec("reading the schema version", "SELECT max(version) FROM semmap_schema");
    if (!v.ok()) return v.error();
    const int from = v->null(0, 0) ? 0 : static_cast<int>(v->integer(0, 0));
    if (from > kPgSchemaVersion) {
      return makeError(ErrorCode::kUnsupported,
                       "the database has schema version " + std::to_string(from) +
                           ", newer than this server's " + std::to_string(kPgSchemaVersion));
    }
    if (from == kPgSchemaVersion) return t.commit();
    Status step = c.run("the migration's SQL", kMigrations[from]);
    if (step.ok() && from + 1 == 2) step = moveSpecs(c);
    if (step.ok() && from + 1 == kInstancesVersion) step = migrateBlocksToInstances(c);
    if (step.ok()) {
      step = statusOf(c.exec("setting the schema version",
                             "INSERT INTO semmap_schema(version) VALUES($1)",
                             Params().integer(from + 1)));
    }
    if (step.ok()) step = t.commit();
    if (!step.ok()) {
      return makeError(ErrorCode::kIo, "migrating the database to version " +
                                           std::to_string(from + 1) + ": " + step.error().message);
    }
  }
}

}  // namespace semmap::server::pg
