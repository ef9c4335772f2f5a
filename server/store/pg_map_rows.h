#pragma once
// The map's rows in the PostgreSQL backend: class names, blocks of cells and objects, written and
// read on a connection the caller holds (inside its transaction). Internal to server/store.

#include <cstdint>
#include <string>
#include <vector>

#include "pg_util.h"
#include "semmap/mapping/objects.h"
#include "semmap/mapping/semantic_map.h"

namespace semmap::server::pg {

/// Writes the map's blocks that hold the given blocks' keys (a block left empty is deleted).
Status writeBlocks(Conn& db, const std::string& session, const SemanticMap& map,
                   std::vector<std::uint64_t> blocks);
/// Replaces all of the session's blocks with the map's.
Status rewriteBlocks(Conn& db, const std::string& session, const SemanticMap& map);
/// Writes the map's class names from index `stored` on (those before are stored already).
Status writeClasses(Conn& db, const std::string& session, const SemanticMap& map,
                    std::size_t stored);
/// Replaces the session's objects.
Status writeObjects(Conn& db, const std::string& session,
                    const std::vector<SemanticObject>& objects);

/// Reads the session's classes and blocks into `map`; answers how many classes were stored.
Result<std::size_t> readMap(Conn& db, const std::string& session, SemanticMap& map);
/// The session's objects, by id.
Result<std::vector<SemanticObject>> readObjects(Conn& db, const std::string& session);

}  // namespace semmap::server::pg
