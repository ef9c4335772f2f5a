// Map export and import of Service.

#include "frame_pool.h"
#include "service.h"
#include "session.h"
#include "turnstile.h"
#include "wire.h"

namespace semmap::server {

Result<MapExport> Service::exportMap(const std::string& id, const std::string& format,
                                     const ExportFilter& filter) const {
  auto s = find(id);
  if (!s.ok()) return s.error();
  ExportResult (*exporter)(const SemanticMap&, const ExportFilter&) = nullptr;
  std::string type = "application/octet-stream";
  if (format == "ot") {
    exporter = exportColorOcTree;
  } else if (format == "bt") {
    exporter = exportBinaryOcTree;
  } else if (format == "ply") {
    exporter = exportPly;
  } else if (format == "json") {
    exporter = exportJson;
    type = "application/json";
  } else {
    return makeError(ErrorCode::kInvalidArgument, "format must be ot, bt, ply, json or voxels");
  }
  std::shared_lock lock((*s)->map_mutex);
  ExportResult r = exporter((*s)->mapping->map(), filter);
  return MapExport{std::move(r.bytes), type, r.cells};
}

Result<MapExport> Service::exportVoxels(const std::string& id, const ExportFilter& filter,
                                        std::optional<std::uint64_t> after,
                                        std::size_t limit) const {
  auto s = find(id);
  if (!s.ok()) return s.error();
  std::shared_lock lock((*s)->map_mutex);
  ExportResult r = exportVoxelPage((*s)->mapping->map(), filter, after, limit);
  return MapExport{std::move(r.bytes), "application/octet-stream", r.cells};
}

Result<proto::ImportAnswer> Service::importMap(const std::string& id, const std::string& bytes,
                                               const std::string& default_class) {
  auto s = find(id);
  if (!s.ok()) return s.error();
  // An import is a change like a frame: it takes a place in the frame queue and runs on a frame
  // worker, in the session's order, never on a request thread.
  if (Status st = admitFrame(); !st.ok()) return st.error();
  struct Admitted {
    std::atomic<int>& n;
    ~Admitted() { --n; }
  } admitted{in_flight_};
  Session& session = **s;
  std::unique_ptr<Turn> turn;
  return runOnPool<proto::ImportAnswer>(
      *pool_, [&] { turn = std::make_unique<Turn>(session.turns); },
      [&]() -> Result<proto::ImportAnswer> {
        turn->wait();
        auto answer = importNow(session, id, bytes, default_class);
        turn.reset();
        return answer;
      });
}

Result<proto::ImportAnswer> Service::importNow(Session& session, const std::string& id,
                                               const std::string& bytes,
                                               const std::string& default_class) {
  if (Status st = session.takesChanges(); !st.ok()) return st.error();
  SemanticMap fresh = [&] {
    std::shared_lock lock(session.map_mutex);
    const SemanticMap& old = session.mapping->map();
    SemanticMap m(old.options(), old.registry());
    // The session's classes first, so that their colours (configured or derived from the name)
    // name them again when an export of this session comes back.
    for (const std::string& name : old.classNames()) m.classId(name);
    return m;
  }();
  auto cells = importOcTree(fresh, bytes, default_class);
  if (!cells.ok()) return cells.error();
  std::unique_lock write(session.map_mutex);
  // The old state, kept until the store has the new one.
  MappingSession::Saved old = session.mapping->save();
  session.mapping->replaceMap(std::move(fresh), session.last_stamp_s);
  const ObjectTracker& tracker = session.mapping->objects();
  if (Status st =
          store_->replaceMap(id, session.mapping->map(), tracker.objects(), tracker.nextId());
      !st.ok()) {
    session.mapping->restore(std::move(old));
    return st.error();
  }
  session.publish();
  const auto snap = session.snapshot();
  write.unlock();
  proto::NoticeEvent reset;
  reset.reason = "map imported";
  reset.cells = snap->cells;
  session.events->publish("reset", proto::toJson(reset));
  session.events->publish(
      "objects", proto::toJson(proto::ObjectsEvent{snap->frames, objectsOf(snap->objects)}));
  return proto::ImportAnswer{*cells, static_cast<std::uint32_t>(snap->objects.size())};
}

}  // namespace semmap::server
