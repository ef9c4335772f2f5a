#include "pg_map_rows.h"

#include <algorithm>

#include "semmap/mapping/block_codec.h"

namespace semmap::server::pg {

namespace {

// Rows per statement: a frame's blocks and objects go in a few multi-row statements, not one
// round trip each.
constexpr std::size_t kRowsPerStatement = 500;

// Text is ordered byte by byte, as SQLite does, whatever the database's collation.
constexpr const char* kObjectColumns =
    "id, class, cx, cy, cz, min_x, min_y, min_z, max_x, max_y, max_z, confidence, voxels, "
    "observations, first_seen, last_seen";
constexpr int kObjectColumnCount = 16;

Status deleteRows(Conn& db, const char* what, const char* sql, const std::string& session) {
  return statusOf(db.exec(what, sql, Params().text(session)));
}

}  // namespace

Status writeBlocks(Conn& db, const std::string& session, const SemanticMap& map,
                   std::vector<std::uint64_t> blocks) {
  std::sort(blocks.begin(), blocks.end());
  blocks.erase(std::unique(blocks.begin(), blocks.end()), blocks.end());
  std::vector<std::pair<std::uint64_t, std::string>> puts;
  std::string drops;  // an array literal of the emptied blocks: {1,2,3}
  for (std::uint64_t b : blocks) {
    std::string cells = encodeBlock(map, b);
    if (cells.empty()) {
      drops += (drops.empty() ? "{" : ",") + std::to_string(static_cast<std::int64_t>(b));
    } else {
      puts.emplace_back(b, std::move(cells));
    }
  }
  if (!drops.empty()) {
    if (Status s =
            statusOf(db.exec("writing map blocks",
                             "DELETE FROM blocks WHERE session = $1 AND block = ANY($2::bigint[])",
                             Params().text(session).text(drops + "}")));
        !s.ok()) {
      return s;
    }
  }
  for (std::size_t from = 0; from < puts.size(); from += kRowsPerStatement) {
    const std::size_t to = std::min(puts.size(), from + kRowsPerStatement);
    std::string sql = "INSERT INTO blocks(session, block, cells) VALUES ";
    Params p;
    p.text(session);
    int n = 1;
    for (std::size_t k = from; k < to; ++k) {
      sql += (k == from ? "" : ",") + std::string("($1, $") + std::to_string(n + 1) + ", $" +
             std::to_string(n + 2) + ")";
      n += 2;
      p.integer(static_cast<std::int64_t>(puts[k].first)).bytes(std::move(puts[k].second));
    }
    sql += " ON CONFLICT (session, block) DO UPDATE SET cells = EXCLUDED.cells";
    if (Status s = statusOf(db.exec("writing map blocks", sql.c_str(), p)); !s.ok()) return s;
  }
  return {};
}

Status rewriteBlocks(Conn& db, const std::string& session, const SemanticMap& map) {
  if (Status s =
          deleteRows(db, "clearing map blocks", "DELETE FROM blocks WHERE session = $1", session);
      !s.ok()) {
    return s;
  }
  std::vector<std::uint64_t> blocks;
  map.forEach([&](const VoxelKey& k, const MapCell&) { blocks.push_back(blockOf(k)); });
  return writeBlocks(db, session, map, std::move(blocks));
}

Status writeClasses(Conn& db, const std::string& session, const SemanticMap& map,
                    std::size_t stored) {
  for (std::size_t i = stored; i < map.classNames().size(); ++i) {
    if (Status s = statusOf(db.exec("writing classes",
                                    "INSERT INTO classes(session, id, name) VALUES($1, $2, $3) "
                                    "ON CONFLICT (session, id) DO UPDATE SET name = EXCLUDED.name",
                                    Params()
                                        .text(session)
                                        .integer(static_cast<std::int64_t>(i))
                                        .text(map.classNames()[i])));
        !s.ok()) {
      return s;
    }
  }
  return {};
}

Status writeObjects(Conn& db, const std::string& session,
                    const std::vector<SemanticObject>& objects) {
  if (Status s =
          deleteRows(db, "writing objects", "DELETE FROM object_rows WHERE session = $1", session);
      !s.ok()) {
    return s;
  }
  for (std::size_t from = 0; from < objects.size(); from += kRowsPerStatement) {
    const std::size_t to = std::min(objects.size(), from + kRowsPerStatement);
    std::string sql =
        std::string("INSERT INTO object_rows(session, ") + kObjectColumns + ") VALUES ";
    Params p;
    int n = 0;
    for (std::size_t k = from; k < to; ++k) {
      sql += k == from ? "(" : ",(";
      for (int c = 0; c <= kObjectColumnCount; ++c) sql += (c ? ", $" : "$") + std::to_string(++n);
      sql += ")";
      const SemanticObject& o = objects[k];
      p.text(session).integer(o.id).text(o.class_name);
      for (int i = 0; i < 3; ++i) p.real(o.centroid[i]);
      for (int i = 0; i < 3; ++i) p.real(o.box.min[i]);
      for (int i = 0; i < 3; ++i) p.real(o.box.max[i]);
      p.real(o.confidence).integer(static_cast<std::int64_t>(o.voxels));
      p.integer(o.observations).real(o.first_seen).real(o.last_seen);
    }
    if (Status s = statusOf(db.exec("writing objects", sql.c_str(), p)); !s.ok()) return s;
  }
  return {};
}

Result<std::size_t> readMap(Conn& db, const std::string& session, SemanticMap& map) {
  auto classes =
      db.exec("reading classes", "SELECT id, name FROM classes WHERE session = $1 ORDER BY id",
              Params().text(session));
  if (!classes.ok()) return classes.error();
  for (int i = 0; i < classes->size(); ++i) {
    if (classes->integer(i, 0) != i ||
        map.classId(classes->text(i, 1)) != static_cast<ClassId>(i)) {
      return makeError(ErrorCode::kIo,
                       "the stored classes of session " + session + " do not form a sequence");
    }
  }
  auto blocks = db.exec("reading map blocks",
                        "SELECT block, cells FROM blocks WHERE session = $1 ORDER BY block",
                        Params().text(session));
  if (!blocks.ok()) return blocks.error();
  for (int i = 0; i < blocks->size(); ++i) {
    if (Status s = decodeBlock(static_cast<std::uint64_t>(blocks->integer(i, 0)),
                               blocks->bytes(i, 1), map);
        !s.ok()) {
      return s.error();
    }
  }
  return static_cast<std::size_t>(classes->size());
}

Result<std::vector<SemanticObject>> readObjects(Conn& db, const std::string& session) {
  const std::string sql =
      std::string("SELECT ") + kObjectColumns + " FROM object_rows WHERE session = $1 ORDER BY id";
  auto r = db.exec("reading objects", sql.c_str(), Params().text(session));
  if (!r.ok()) return r.error();
  std::vector<SemanticObject> out;
  for (int i = 0; i < r->size(); ++i) {
    SemanticObject o;
    o.id = static_cast<std::uint32_t>(r->integer(i, 0));
    o.class_name = r->text(i, 1);
    for (int k = 0; k < 3; ++k) {
      o.centroid[k] = static_cast<float>(r->real(i, 2 + k));
      o.box.min[k] = static_cast<float>(r->real(i, 5 + k));
      o.box.max[k] = static_cast<float>(r->real(i, 8 + k));
    }
    o.confidence = static_cast<float>(r->real(i, 11));
    o.voxels = static_cast<std::size_t>(r->integer(i, 12));
    o.observations = static_cast<std::uint32_t>(r->integer(i, 13));
    o.first_seen = r->real(i, 14);
    o.last_seen = r->real(i, 15);
    out.push_back(std::move(o));
  }
  return out;
}

}  // namespace semmap::server::pg
