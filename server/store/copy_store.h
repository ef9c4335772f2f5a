#pragma once
// Moving a database: every session of one store copied into another (SQLite to PostgreSQL and
// back), through the SessionStore interface only, then verified.

#include <cstddef>
#include <functional>
#include <string>

#include "session_store.h"

namespace semmap::server {

struct CopyReport {
  std::size_t copied = 0;  ///< sessions written to the target
  std::size_t same = 0;    ///< sessions the target held already, equal
  std::size_t frames = 0;  ///< frames of the copied sessions
};

/// Copies every session of `from` that `to` does not hold, then compares each session of `from`
/// with the target's: the session row, static transforms, grid, classes and cells (bit for
/// bit), objects and frame log with raw parts. A session the target holds and that differs, or
/// whose name the target gives another session, is refused (kConflict) and left as it is: run
/// again, the copy is idempotent. A session whose copy fails is removed from the target.
/// `log` is told of each session ("copied" or "same", the id, its frames).
Result<CopyReport> copyStore(
    SessionStore& from, SessionStore& to,
    const std::function<void(const std::string& what, const SessionRow& row)>& log = {});

/// "" when session `id` is the same in both stores, else what differs first.
Result<std::string> compareSession(SessionStore& a, SessionStore& b, const std::string& id);

}  // namespace semmap::server
