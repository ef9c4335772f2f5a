#include "pg_store.h"

#include <algorithm>
#include <mutex>
#include <unordered_map>

#include "pg_util.h"
#include "pose_bytes.h"
#include "semmap/mapping/block_codec.h"

namespace semmap::server {

namespace {

using pg::Conn;
using pg::Params;
using pg::Rows;
using pg::statusOf;
using pg::Transaction;
using store::polygonBytes;
using store::polygonOf;
using store::poseBytes;
using store::poseOf;

// Text is ordered byte by byte, as SQLite does, whatever the database's collation.
constexpr const char* kObjectColumns =
    "id, class, cx, cy, cz, min_x, min_y, min_z, max_x, max_y, max_z, confidence, voxels, "
    "observations, first_seen, last_seen";

class PgStore final : public SessionStore {
 public:
  PgStore(const std::string& uri, int connections) : pool_(uri, connections) {}

  Result<std::unique_ptr<Conn>> conn() { return pool_.get(); }

  Status createSession(const SessionRow& row) override {
    auto c = conn();
    if (!c.ok()) return c.error();
    Params p;
    p.text(row.id).text(row.name).real(row.created_s).text(row.spec);
    p.integer(row.frames).integer(row.next_object_id);
    if (row.T_map_base) {
      p.bytes(poseBytes(*row.T_map_base));
    } else {
      p.null();
    }
    auto r = (*c)->exec("creating a session",
                        "INSERT INTO sessions(id, name, created, spec, frames, next_object_id, "
                        "pose) VALUES($1, $2, $3, $4, $5, $6, $7)",
                        p);
    if (!r.ok() && r.error().code == ErrorCode::kConflict) {
      return makeError(ErrorCode::kConflict, "a session named \"" + row.name + "\" exists already");
    }
    if (!r.ok()) return r.error();
    setStoredClasses(row.id, 0);
    return {};
  }

  Status deleteSession(const std::string& id) override {
    auto c = conn();
    if (!c.ok()) return c.error();
    {
      std::lock_guard lock(classes_mutex_);
      stored_classes_.erase(id);
    }
    return statusOf(
        (*c)->exec("deleting a session", "DELETE FROM sessions WHERE id = $1", Params().text(id)));
  }

  Result<std::vector<SessionRow>> sessions() override {
    auto c = conn();
    if (!c.ok()) return c.error();
    auto r = (*c)->exec("listing sessions",
                        "SELECT id, name, created, spec, frames, next_object_id, pose FROM "
                        "sessions ORDER BY created, id COLLATE \"C\"");
    if (!r.ok()) return r.error();
    std::vector<SessionRow> out;
    for (int i = 0; i < r->size(); ++i) {
      SessionRow row;
      row.id = r->text(i, 0);
      row.name = r->text(i, 1);
      row.created_s = r->real(i, 2);
      row.spec = r->text(i, 3);
      row.frames = static_cast<std::uint32_t>(r->integer(i, 4));
      row.next_object_id = static_cast<std::uint32_t>(r->integer(i, 5));
      if (!r->null(i, 6)) {
        auto T = poseOf(r->bytes(i, 6));
        if (!T.ok()) return T.error();
        row.T_map_base = *T;
      }
      out.push_back(std::move(row));
    }
    return out;
  }

  Status putStatics(const std::string& session, const std::vector<FrameEdge>& edges) override {
    auto c = conn();
    if (!c.ok()) return c.error();
    Transaction t(**c);
    if (Status s = t.begun(); !s.ok()) return s;
    for (const FrameEdge& edge : edges) {
      // A transform set again moves to the end of the order, as SQLite's INSERT OR REPLACE does.
      auto r = (*c)->exec(
          "storing a static transform",
          "INSERT INTO static_edges(session, child, parent, pose) VALUES($1, $2, $3, $4) "
          "ON CONFLICT (session, child) DO UPDATE SET parent = EXCLUDED.parent, "
          "pose = EXCLUDED.pose, ord = nextval(pg_get_serial_sequence('static_edges', 'ord'))",
          Params()
              .text(session)
              .text(edge.child)
              .text(edge.parent)
              .bytes(poseBytes(edge.T_parent_child)));
      if (!r.ok()) return r.error();
    }
    return t.commit();
  }

  Result<std::vector<FrameEdge>> statics(const std::string& session) override {
    auto c = conn();
    if (!c.ok()) return c.error();
    auto r = (*c)->exec("reading static transforms",
                        "SELECT parent, child, pose FROM static_edges WHERE session = $1 "
                        "ORDER BY ord",
                        Params().text(session));
    if (!r.ok()) return r.error();
    std::vector<FrameEdge> out;
    for (int i = 0; i < r->size(); ++i) {
      auto T = poseOf(r->bytes(i, 2));
      if (!T.ok()) return T.error();
      out.push_back(FrameEdge{r->text(i, 0), r->text(i, 1), *T, true});
    }
    return out;
  }

  Status putRegions(const std::string& session, const std::vector<Region>& regions) override {
    auto c = conn();
    if (!c.ok()) return c.error();
    Transaction t(**c);
    if (Status s = t.begun(); !s.ok()) return s;
    if (Status s = statusOf((*c)->exec(
            "replacing regions", "DELETE FROM regions WHERE session = $1", Params().text(session)));
        !s.ok()) {
      return s;
    }
    for (std::size_t i = 0; i < regions.size(); ++i) {
      const Region& r = regions[i];
      Params p;
      p.text(session).integer(static_cast<std::int64_t>(i)).text(r.name);
      p.bytes(polygonBytes(r.polygon));
      r.floor_z_m ? p.real(*r.floor_z_m) : p.null();
      r.ceiling_z_m ? p.real(*r.ceiling_z_m) : p.null();
      auto w = (*c)->exec("storing a region",
                          "INSERT INTO regions(session, ord, name, polygon, floor_z, ceiling_z) "
                          "VALUES($1, $2, $3, $4, $5, $6)",
                          p);
      if (!w.ok()) return w.error();
    }
    return t.commit();
  }

  Result<std::vector<Region>> regions(const std::string& session) override {
    auto c = conn();
    if (!c.ok()) return c.error();
    auto r = (*c)->exec("reading regions",
                        "SELECT name, polygon, floor_z, ceiling_z FROM regions WHERE session = $1 "
                        "ORDER BY ord",
                        Params().text(session));
    if (!r.ok()) return r.error();
    std::vector<Region> out;
    for (int i = 0; i < r->size(); ++i) {
      auto polygon = polygonOf(r->bytes(i, 1));
      if (!polygon.ok()) return polygon.error();
      Region region{r->text(i, 0), std::move(*polygon), std::nullopt, std::nullopt};
      if (!r->null(i, 2)) region.floor_z_m = r->real(i, 2);
      if (!r->null(i, 3)) region.ceiling_z_m = r->real(i, 3);
      out.push_back(std::move(region));
    }
    return out;
  }

  Status putGrid(const std::string& session, const GridRow& grid) override {
    auto c = conn();
    if (!c.ok()) return c.error();
    return statusOf((*c)->exec("storing a grid",
                               "INSERT INTO grids(session, yaml, image) VALUES($1, $2, $3) "
                               "ON CONFLICT (session) DO UPDATE SET yaml = EXCLUDED.yaml, "
                               "image = EXCLUDED.image",
                               Params().text(session).text(grid.yaml).bytes(grid.image)));
  }

  Result<std::optional<GridRow>> grid(const std::string& session) override {
    auto c = conn();
    if (!c.ok()) return c.error();
    auto r = (*c)->exec("reading a grid", "SELECT yaml, image FROM grids WHERE session = $1",
                        Params().text(session));
    if (!r.ok()) return r.error();
    if (r->size() == 0) return std::optional<GridRow>();
    return std::optional<GridRow>(GridRow{r->text(0, 0), r->bytes(0, 1)});
  }

  Status commitFrame(const std::string& session, const FrameRow& frame, const SemanticMap& map,
                     const SemanticMap::Touched& touched,
                     const std::vector<SemanticObject>& objects,
                     std::uint32_t next_object_id) override {
    auto c = conn();
    if (!c.ok()) return c.error();
    Conn& db = **c;
    Transaction t(db);
    if (Status s = t.begun(); !s.ok()) return s;
    const std::string pose = poseBytes(frame.T_map_base);
    if (Status s = statusOf(
            db.exec("writing the frame log",
                    "INSERT INTO frames(session, sequence, stamp, received, meta, result, pose) "
                    "VALUES($1, $2, $3, $4, $5, $6, $7)",
                    Params()
                        .text(session)
                        .integer(frame.sequence)
                        .real(frame.stamp_s)
                        .real(frame.received_s)
                        .text(frame.meta)
                        .text(frame.result)
                        .bytes(pose)));
        !s.ok()) {
      return s;
    }
    for (const auto& [name, bytes] : frame.raw_parts) {
      if (Status s = statusOf(db.exec(
              "writing a raw frame",
              "INSERT INTO raw_parts(session, sequence, name, bytes) VALUES($1, $2, $3, $4)",
              Params().text(session).integer(frame.sequence).text(name).bytes(bytes)));
          !s.ok()) {
        return s;
      }
    }
    const std::size_t classes_before = storedClasses(session);
    if (Status s = writeClasses(db, session, map, classes_before); !s.ok()) return s;
    if (touched.all) {
      if (Status s = rewriteBlocks(db, session, map); !s.ok()) return s;
    } else {
      std::vector<std::uint64_t> blocks;
      blocks.reserve(touched.keys.size());
      for (std::uint64_t k : touched.keys) blocks.push_back(blockOf(unpackVoxelKey(k)));
      if (Status s = writeBlocks(db, session, map, std::move(blocks)); !s.ok()) return s;
    }
    if (Status s = writeObjects(db, session, objects); !s.ok()) return s;
    if (Status s = statusOf(db.exec(
            "updating the session",
            "UPDATE sessions SET frames = $1, next_object_id = $2, pose = $3 WHERE id = $4",
            Params().integer(frame.sequence).integer(next_object_id).bytes(pose).text(session)));
        !s.ok()) {
      return s;
    }
    if (Status s = t.commit(); !s.ok()) return s;
    // Only a committed frame's classes count as stored: a failed one writes them anew.
    setStoredClasses(session, map.classNames().size());
    return {};
  }

  Status replaceMap(const std::string& session, const SemanticMap& map,
                    const std::vector<SemanticObject>& objects,
                    std::uint32_t next_object_id) override {
    auto c = conn();
    if (!c.ok()) return c.error();
    Conn& db = **c;
    Transaction t(db);
    if (Status s = t.begun(); !s.ok()) return s;
    if (Status s = statusOf(db.exec("clearing classes", "DELETE FROM classes WHERE session = $1",
                                    Params().text(session)));
        !s.ok()) {
      return s;
    }
    if (Status s = writeClasses(db, session, map, 0); !s.ok()) return s;
    if (Status s = rewriteBlocks(db, session, map); !s.ok()) return s;
    if (Status s = writeObjects(db, session, objects); !s.ok()) return s;
    if (Status s = statusOf(db.exec("updating the session",
                                    "UPDATE sessions SET next_object_id = $1 WHERE id = $2",
                                    Params().integer(next_object_id).text(session)));
        !s.ok()) {
      return s;
    }
    if (Status s = t.commit(); !s.ok()) return s;
    setStoredClasses(session, map.classNames().size());
    return {};
  }

  Status loadMap(const std::string& session, SemanticMap& map) override {
    auto c = conn();
    if (!c.ok()) return c.error();
    // One snapshot for both reads: a commit between them would mix two frames.
    Transaction t(**c);
    if (Status s = t.begun(); !s.ok()) return s;
    if (Status s = (*c)->run("taking a snapshot",
                             "SET TRANSACTION ISOLATION LEVEL REPEATABLE READ READ ONLY");
        !s.ok()) {
      return s;
    }
    auto classes =
        (*c)->exec("reading classes", "SELECT id, name FROM classes WHERE session = $1 ORDER BY id",
                   Params().text(session));
    if (!classes.ok()) return classes.error();
    for (int i = 0; i < classes->size(); ++i) {
      if (classes->integer(i, 0) != i ||
          map.classId(classes->text(i, 1)) != static_cast<ClassId>(i)) {
        return makeError(ErrorCode::kIo,
                         "the stored classes of session " + session + " do not form a sequence");
      }
    }
    auto blocks = (*c)->exec("reading map blocks",
                             "SELECT block, cells FROM blocks WHERE session = $1 ORDER BY block",
                             Params().text(session));
    if (!blocks.ok()) return blocks.error();
    for (int i = 0; i < blocks->size(); ++i) {
      if (Status s = decodeBlock(static_cast<std::uint64_t>(blocks->integer(i, 0)),
                                 blocks->bytes(i, 1), map);
          !s.ok()) {
        return s;
      }
    }
    if (Status s = t.commit(); !s.ok()) return s;
    setStoredClasses(session, static_cast<std::size_t>(classes->size()));
    map.takeTouched();
    return {};
  }

  Result<std::vector<SemanticObject>> objects(const std::string& session) override {
    auto c = conn();
    if (!c.ok()) return c.error();
    const std::string sql = std::string("SELECT ") + kObjectColumns +
                            " FROM object_rows WHERE session = $1 ORDER BY id";
    auto r = (*c)->exec("reading objects", sql.c_str(), Params().text(session));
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

  Result<std::vector<FrameLogRow>> frames(const std::string& session, std::uint32_t after,
                                          std::uint32_t limit) override {
    auto c = conn();
    if (!c.ok()) return c.error();
    auto r = (*c)->exec(
        "reading the frame log",
        "SELECT sequence, stamp, received, meta, result, pose, EXISTS(SELECT 1 FROM raw_parts r "
        "WHERE r.session = f.session AND r.sequence = f.sequence) FROM frames f "
        "WHERE session = $1 AND sequence > $2 ORDER BY sequence LIMIT $3",
        Params().text(session).integer(after).integer(limit));
    if (!r.ok()) return r.error();
    std::vector<FrameLogRow> out;
    for (int i = 0; i < r->size(); ++i) {
      FrameLogRow e;
      e.sequence = static_cast<std::uint32_t>(r->integer(i, 0));
      e.stamp_s = r->real(i, 1);
      e.received_s = r->real(i, 2);
      e.meta = r->text(i, 3);
      e.result = r->text(i, 4);
      auto T = poseOf(r->bytes(i, 5));
      if (!T.ok()) return T.error();
      e.T_map_base = *T;
      e.has_raw = r->text(i, 6) == "t";
      out.push_back(std::move(e));
    }
    return out;
  }

  Result<std::vector<PoseRow>> trajectory(const std::string& session) override {
    auto c = conn();
    if (!c.ok()) return c.error();
    auto r = (*c)->exec("reading the trajectory",
                        "SELECT sequence, stamp, pose FROM frames WHERE session = $1 "
                        "ORDER BY sequence",
                        Params().text(session));
    if (!r.ok()) return r.error();
    std::vector<PoseRow> out;
    for (int i = 0; i < r->size(); ++i) {
      auto T = poseOf(r->bytes(i, 2));
      if (!T.ok()) return T.error();
      out.push_back({static_cast<std::uint32_t>(r->integer(i, 0)), r->real(i, 1), *T});
    }
    return out;
  }

  Result<std::vector<std::pair<std::string, std::string>>> rawParts(
      const std::string& session, std::uint32_t sequence) override {
    auto c = conn();
    if (!c.ok()) return c.error();
    auto r = (*c)->exec("reading a raw frame",
                        "SELECT name, bytes FROM raw_parts WHERE session = $1 AND sequence = $2 "
                        "ORDER BY name COLLATE \"C\"",
                        Params().text(session).integer(sequence));
    if (!r.ok()) return r.error();
    std::vector<std::pair<std::string, std::string>> out;
    for (int i = 0; i < r->size(); ++i) out.emplace_back(r->text(i, 0), r->bytes(i, 1));
    return out;
  }

  Status ping() override {
    auto c = conn();
    if (!c.ok()) return c.error();
    return statusOf((*c)->exec("reading the sessions", "SELECT count(*) FROM sessions"));
  }

  Result<std::string> integrityCheck() override {
    auto c = conn();
    if (!c.ok()) return c.error();
    // The foreign keys hold by themselves; what loadMap needs besides is a schema this build
    // knows and classes numbered 0, 1, ... in every session.
    auto v = (*c)->exec("checking integrity", "SELECT max(version) FROM semmap_schema");
    if (!v.ok()) return v.error();
    if (v->null(0, 0) || v->integer(0, 0) != kPgSchemaVersion) {
      return std::string("schema version ") + (v->null(0, 0) ? "none" : v->text(0, 0)) +
             ", expected " + std::to_string(kPgSchemaVersion);
    }
    auto gaps = (*c)->exec("checking integrity",
                           "SELECT session FROM classes GROUP BY session "
                           "HAVING min(id) != 0 OR max(id) != count(*) - 1 "
                           "ORDER BY session COLLATE \"C\" LIMIT 1");
    if (!gaps.ok()) return gaps.error();
    if (gaps->size() > 0) return "the classes of session " + gaps->text(0, 0) + " have gaps";
    return std::string("ok");
  }

 private:
  std::size_t storedClasses(const std::string& session) {
    std::lock_guard lock(classes_mutex_);
    return stored_classes_[session];
  }
  void setStoredClasses(const std::string& session, std::size_t n) {
    std::lock_guard lock(classes_mutex_);
    stored_classes_[session] = n;
  }

  // Rows per statement: a frame's blocks and objects go in a few multi-row statements, not one
  // round trip each.
  static constexpr std::size_t kRowsPerStatement = 500;

  static Status writeBlocks(Conn& db, const std::string& session, const SemanticMap& map,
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
      if (Status s = statusOf(db.exec("writing map blocks",
                                      "DELETE FROM blocks WHERE session = $1 AND "
                                      "block = ANY($2::bigint[])",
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

  static Status rewriteBlocks(Conn& db, const std::string& session, const SemanticMap& map) {
    if (Status s = statusOf(db.exec("clearing map blocks", "DELETE FROM blocks WHERE session = $1",
                                    Params().text(session)));
        !s.ok()) {
      return s;
    }
    std::vector<std::uint64_t> blocks;
    map.forEach([&](const VoxelKey& k, const MapCell&) { blocks.push_back(blockOf(k)); });
    return writeBlocks(db, session, map, std::move(blocks));
  }

  static Status writeClasses(Conn& db, const std::string& session, const SemanticMap& map,
                             std::size_t stored) {
    for (std::size_t i = stored; i < map.classNames().size(); ++i) {
      if (Status s = statusOf(db.exec("writing classes",
                                      "INSERT INTO classes(session, id, name) VALUES($1, $2, $3) "
                                      "ON CONFLICT (session, id) DO UPDATE SET name = "
                                      "EXCLUDED.name",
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

  static Status writeObjects(Conn& db, const std::string& session,
                             const std::vector<SemanticObject>& objects) {
    if (Status s = statusOf(db.exec("writing objects", "DELETE FROM object_rows WHERE session = $1",
                                    Params().text(session)));
        !s.ok()) {
      return s;
    }
    constexpr int kColumns = 17;
    for (std::size_t from = 0; from < objects.size(); from += kRowsPerStatement) {
      const std::size_t to = std::min(objects.size(), from + kRowsPerStatement);
      std::string sql =
          "INSERT INTO object_rows(session, id, class, cx, cy, cz, min_x, min_y, min_z, max_x, "
          "max_y, max_z, confidence, voxels, observations, first_seen, last_seen) VALUES ";
      Params p;
      int n = 0;
      for (std::size_t k = from; k < to; ++k) {
        sql += k == from ? "(" : ",(";
        for (int c = 0; c < kColumns; ++c) sql += (c ? ", $" : "$") + std::to_string(++n);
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

  pg::Pool pool_;
  std::mutex classes_mutex_;
  std::unordered_map<std::string, std::size_t> stored_classes_;  // session -> classes stored
};

}  // namespace

Result<std::unique_ptr<SessionStore>> openPgStore(const std::string& uri, int connections) {
  auto store = std::make_unique<PgStore>(uri, std::max(1, connections));
  auto c = store->conn();
  if (!c.ok()) return c.error();
  if (Status s = pg::migrate(**c); !s.ok()) return s.error();
  c->reset();
  return std::unique_ptr<SessionStore>(std::move(store));
}

}  // namespace semmap::server
