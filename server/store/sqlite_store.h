#pragma once
// The SQLite backend of SessionStore: one file, in WAL mode, the embedded default.
// Schema migrations run when it opens; a database of a newer schema is refused.

#include <memory>
#include <string>

#include "session_store.h"

namespace semmap::server {

/// The schema version this build writes (PRAGMA user_version).
inline constexpr int kSqliteSchemaVersion = 4;

/// Opens (creating when needed) the database at `path` and migrates it to the current schema.
Result<std::unique_ptr<SessionStore>> openSqliteStore(const std::string& path, SyncMode sync);

}  // namespace semmap::server
