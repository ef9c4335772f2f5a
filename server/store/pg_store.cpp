#include "pg_store.h"

#include <algorithm>
#include <map>
#include <mutex>
#include <unordered_map>

#include "pg_leases.h"
#include "pg_map_rows.h"
#include "pg_util.h"
#include "pose_bytes.h"
#include "semmap/mapping/block_codec.h"

namespace semmap::server {

namespace {

using pg::Conn;
using pg::insertSettings;
using pg::Params;
using pg::Rows;
using pg::statusOf;
using pg::Transaction;
using store::polygonBytes;
using store::polygonOf;
using store::poseBytes;
using store::poseOf;

class PgStore final : public SessionStore {
 public:
  PgStore(const std::string& uri, int connections, const std::optional<ReplicaIdentity>& replica)
      : pool_(uri, connections) {
    if (replica) leases_ = std::make_unique<pg::Leases>(pool_, *replica);
  }

  LeaseStore* leases() override { return leases_.get(); }

  Result<std::unique_ptr<Conn>> conn() { return pool_.get(); }

  // The rows of a query about one session ($1), on a connection of the pool.
  Result<Rows> query(const char* what, const char* sql, const std::string& session) {
    auto c = conn();
    if (!c.ok()) return c.error();
    return (*c)->exec(what, sql, Params().text(session));
  }

  // The rows of a query about one session ($1), each made a T by of(rows, i).
  template <class T, class F>
  Result<std::vector<T>> collect(const char* what, const char* sql, const std::string& session,
                                 F&& of) {
    auto r = query(what, sql, session);
    if (!r.ok()) return r.error();
    std::vector<T> out;
    for (int i = 0; i < r->size(); ++i) {
      Result<T> v = of(*r, i);
      if (!v.ok()) return v.error();
      out.push_back(std::move(*v));
    }
    return out;
  }

  // Runs body(conn) in one transaction on a connection of the pool; committed when it succeeds.
  template <class F>
  Status transact(F&& body) {
    auto c = conn();
    if (!c.ok()) return c.error();
    Transaction t(**c);
    if (Status s = t.begun(); !s.ok()) return s;
    if (Status s = body(**c); !s.ok()) return s;
    return t.commit();
  }

  // A transaction that writes to `session`: with leases, fenced by this replica's claim first.
  template <class F>
  Status write(const std::string& session, F&& body) {
    return transact([&](Conn& db) -> Status {
      if (leases_) {
        if (Status s = leases_->fence(db, session); !s.ok()) return s;
      }
      return body(db);
    });
  }

  Status createSession(const SessionRow& row) override {
    auto c = conn();
    if (!c.ok()) return c.error();
    Transaction t(**c);
    if (Status s = t.begun(); !s.ok()) return s;
    Params p;
    p.text(row.id).text(row.name).real(row.created_s);
    p.integer(row.frames).integer(row.next_object_id);
    if (row.T_map_base) {
      p.bytes(poseBytes(*row.T_map_base));
    } else {
      p.null();
    }
    auto r = (*c)->exec("creating a session",
                        "INSERT INTO sessions(id, name, created, frames, next_object_id, pose) "
                        "VALUES($1, $2, $3, $4, $5, $6)",
                        p);
    if (!r.ok() && r.error().code == ErrorCode::kConflict) {
      return makeError(ErrorCode::kConflict, "a session named \"" + row.name + "\" exists already");
    }
    if (!r.ok()) return r.error();
    if (Status s = insertSettings(**c, row.id, settingRows(row.settings)); !s.ok()) return s;
    if (leases_) {
      if (Status s = leases_->claimNew(**c, row.id); !s.ok()) return s;
    }
    if (Status s = t.commit(); !s.ok()) return s;
    if (leases_) leases_->remember(row.id, 1);
    setStoredClasses(row.id, 0);
    return {};
  }

  Status deleteSession(const std::string& id) override {
    {
      std::lock_guard lock(classes_mutex_);
      stored_classes_.erase(id);
    }
    const Status deleted = write(id, [&](Conn& db) {
      return statusOf(
          db.exec("deleting a session", "DELETE FROM sessions WHERE id = $1", Params().text(id)));
    });
    if (deleted.ok() && leases_) leases_->forget(id);
    return deleted;
  }

  Result<std::vector<SessionRow>> sessions() override {
    auto c = conn();
    if (!c.ok()) return c.error();
    auto settings = (*c)->exec("reading session settings",
                               "SELECT session, key, value FROM session_settings "
                               "ORDER BY session COLLATE \"C\", ord");
    if (!settings.ok()) return settings.error();
    std::map<std::string, SettingRows> by_session;
    for (int i = 0; i < settings->size(); ++i) {
      by_session[settings->text(i, 0)].emplace_back(settings->text(i, 1), settings->text(i, 2));
    }
    auto r = (*c)->exec("listing sessions",
                        "SELECT id, name, created, frames, next_object_id, pose FROM "
                        "sessions ORDER BY created, id COLLATE \"C\"");
    if (!r.ok()) return r.error();
    std::vector<SessionRow> out;
    for (int i = 0; i < r->size(); ++i) {
      SessionRow row;
      row.id = r->text(i, 0);
      row.name = r->text(i, 1);
      row.created_s = r->real(i, 2);
      auto s = settingsOfRows(row.name, by_session[row.id]);
      if (!s.ok()) return s.error();
      row.settings = std::move(*s);
      row.frames = static_cast<std::uint32_t>(r->integer(i, 3));
      row.next_object_id = static_cast<std::uint32_t>(r->integer(i, 4));
      if (!r->null(i, 5)) {
        auto T = poseOf(r->bytes(i, 5));
        if (!T.ok()) return T.error();
        row.T_map_base = *T;
      }
      out.push_back(std::move(row));
    }
    return out;
  }

  Status putStatics(const std::string& session, const std::vector<FrameEdge>& edges) override {
    return write(session, [&](Conn& db) -> Status {
      for (const FrameEdge& edge : edges) {
        // A transform set again moves to the end of the order, as SQLite's INSERT OR REPLACE does.
        auto r = db.exec(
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
      return {};
    });
  }

  Result<std::vector<FrameEdge>> statics(const std::string& session) override {
    return collect<FrameEdge>(
        "reading static transforms",
        "SELECT parent, child, pose FROM static_edges WHERE session = $1 ORDER BY ord", session,
        [](const Rows& r, int i) -> Result<FrameEdge> {
          auto T = poseOf(r.bytes(i, 2));
          if (!T.ok()) return T.error();
          return FrameEdge{r.text(i, 0), r.text(i, 1), *T, true};
        });
  }

  Status putRegions(const std::string& session, const std::vector<Region>& regions) override {
    return write(session, [&](Conn& db) -> Status {
      if (Status s = statusOf(db.exec("replacing regions", "DELETE FROM regions WHERE session = $1",
                                      Params().text(session)));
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
        if (Status s = statusOf(
                db.exec("storing a region",
                        "INSERT INTO regions(session, ord, name, polygon, floor_z, ceiling_z) "
                        "VALUES($1, $2, $3, $4, $5, $6)",
                        p));
            !s.ok()) {
          return s;
        }
      }
      return {};
    });
  }

  Result<std::vector<Region>> regions(const std::string& session) override {
    return collect<Region>(
        "reading regions",
        "SELECT name, polygon, floor_z, ceiling_z FROM regions WHERE session = $1 ORDER BY ord",
        session, [](const Rows& r, int i) -> Result<Region> {
          auto polygon = polygonOf(r.bytes(i, 1));
          if (!polygon.ok()) return polygon.error();
          Region region{r.text(i, 0), std::move(*polygon), std::nullopt, std::nullopt};
          if (!r.null(i, 2)) region.floor_z_m = r.real(i, 2);
          if (!r.null(i, 3)) region.ceiling_z_m = r.real(i, 3);
          return region;
        });
  }

  Status putGrid(const std::string& session, const GridRow& grid) override {
    return write(session, [&](Conn& db) {
      return statusOf(db.exec("storing a grid",
                              "INSERT INTO grids(session, yaml, image) VALUES($1, $2, $3) "
                              "ON CONFLICT (session) DO UPDATE SET yaml = EXCLUDED.yaml, "
                              "image = EXCLUDED.image",
                              Params().text(session).text(grid.yaml).bytes(grid.image)));
    });
  }

  Result<std::optional<GridRow>> grid(const std::string& session) override {
    auto r = query("reading a grid", "SELECT yaml, image FROM grids WHERE session = $1", session);
    if (!r.ok()) return r.error();
    if (r->size() == 0) return std::optional<GridRow>();
    return std::optional<GridRow>(GridRow{r->text(0, 0), r->bytes(0, 1)});
  }

  Status commitFrame(const std::string& session, const FrameRow& frame, const SemanticMap& map,
                     const SemanticMap::Touched& touched,
                     const std::vector<SemanticObject>& objects,
                     std::uint32_t next_object_id) override {
    const std::string pose = poseBytes(frame.T_map_base);
    const Status written = write(session, [&](Conn& db) -> Status {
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
      if (Status s = pg::writeClasses(db, session, map, storedClasses(session)); !s.ok()) return s;
      if (touched.all) {
        if (Status s = pg::rewriteBlocks(db, session, map); !s.ok()) return s;
      } else {
        std::vector<std::uint64_t> blocks;
        blocks.reserve(touched.keys.size());
        for (std::uint64_t k : touched.keys) blocks.push_back(blockOf(unpackVoxelKey(k)));
        if (Status s = pg::writeBlocks(db, session, map, std::move(blocks)); !s.ok()) return s;
      }
      if (Status s = pg::writeObjects(db, session, objects); !s.ok()) return s;
      return statusOf(db.exec(
          "updating the session",
          "UPDATE sessions SET frames = $1, next_object_id = $2, pose = $3 WHERE id = $4",
          Params().integer(frame.sequence).integer(next_object_id).bytes(pose).text(session)));
    });
    // Only a committed frame's classes count as stored: a failed one writes them anew.
    if (written.ok()) setStoredClasses(session, map.classNames().size());
    return written;
  }

  Status replaceMap(const std::string& session, const SemanticMap& map,
                    const std::vector<SemanticObject>& objects,
                    std::uint32_t next_object_id) override {
    const Status written = write(session, [&](Conn& db) -> Status {
      if (Status s = statusOf(db.exec("clearing classes", "DELETE FROM classes WHERE session = $1",
                                      Params().text(session)));
          !s.ok()) {
        return s;
      }
      if (Status s = pg::writeClasses(db, session, map, 0); !s.ok()) return s;
      if (Status s = pg::rewriteBlocks(db, session, map); !s.ok()) return s;
      if (Status s = pg::writeObjects(db, session, objects); !s.ok()) return s;
      return statusOf(db.exec("updating the session",
                              "UPDATE sessions SET next_object_id = $1 WHERE id = $2",
                              Params().integer(next_object_id).text(session)));
    });
    if (written.ok()) setStoredClasses(session, map.classNames().size());
    return written;
  }

  Status loadMap(const std::string& session, SemanticMap& map) override {
    std::size_t classes = 0;
    const Status read = transact([&](Conn& db) -> Status {
      // One snapshot for both reads: a commit between them would mix two frames.
      if (Status s = db.run("taking a snapshot",
                            "SET TRANSACTION ISOLATION LEVEL REPEATABLE READ READ ONLY");
          !s.ok()) {
        return s;
      }
      auto n = pg::readMap(db, session, map);
      if (!n.ok()) return n.error();
      classes = *n;
      return {};
    });
    if (!read.ok()) return read;
    setStoredClasses(session, classes);
    map.takeTouched();
    return {};
  }

  Result<std::vector<SemanticObject>> objects(const std::string& session) override {
    auto c = conn();
    if (!c.ok()) return c.error();
    return pg::readObjects(**c, session);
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
    return collect<PoseRow>(
        "reading the trajectory",
        "SELECT sequence, stamp, pose FROM frames WHERE session = $1 ORDER BY sequence", session,
        [](const Rows& r, int i) -> Result<PoseRow> {
          auto T = poseOf(r.bytes(i, 2));
          if (!T.ok()) return T.error();
          return PoseRow{static_cast<std::uint32_t>(r.integer(i, 0)), r.real(i, 1), *T};
        });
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

  pg::Pool pool_;
  std::unique_ptr<pg::Leases> leases_;  // with a replica identity only
  std::mutex classes_mutex_;
  std::unordered_map<std::string, std::size_t> stored_classes_;  // session -> classes stored
};

}  // namespace

Result<std::unique_ptr<SessionStore>> openPgStore(const std::string& uri, int connections,
                                                  const std::optional<ReplicaIdentity>& replica) {
  auto store = std::make_unique<PgStore>(uri, std::max(1, connections), replica);
  auto c = store->conn();
  if (!c.ok()) return c.error();
  if (Status s = pg::migrate(**c); !s.ok()) return s.error();
  c->reset();
  return std::unique_ptr<SessionStore>(std::move(store));
}

}  // namespace semmap::server
