#pragma once
// The PostgreSQL backend of SessionStore: the store that many semmapd processes on many machines
// can share. The same tables as SQLite, blocks as bytea, behind a version table of its own;
// migrations run when it opens, and a database of a newer schema is refused. Every call takes a
// connection from a small pool; a lost connection or a restarted server makes the call fail with
// kUnavailable, and the next call connects again.

#include <memory>
#include <optional>
#include <string>

#include "session_store.h"

namespace semmap::server {

/// The schema version this build writes (table semmap_schema).
inline constexpr int kPgSchemaVersion = 4;

/// Connects to the database of the libpq connection URI `uri` (postgresql://...) with a pool of
/// at most `connections`, and migrates it to the current schema. Commits wait for the disk
/// (synchronous_commit on). With a `replica`, the store has leases (SessionStore::leases) and
/// fences every write to a session with this replica's claim on it.
Result<std::unique_ptr<SessionStore>> openPgStore(
    const std::string& uri, int connections = 4,
    const std::optional<ReplicaIdentity>& replica = std::nullopt);

}  // namespace semmap::server
