#include "metered_store.h"

#include <chrono>

namespace semmap::server {

namespace {

class MeteredStore final : public SessionStore {
 public:
  MeteredStore(std::unique_ptr<SessionStore> store, Metrics& metrics)
      : store_(std::move(store)), metrics_(metrics) {}

  Status createSession(const SessionRow& row) override {
    return count("create_session", store_->createSession(row));
  }
  Status deleteSession(const std::string& id) override {
    return count("delete_session", store_->deleteSession(id));
  }
  Result<std::vector<SessionRow>> sessions() override {
    return count("sessions", store_->sessions());
  }
  Status putStatics(const std::string& session, const std::vector<FrameEdge>& edges) override {
    return count("put_statics", store_->putStatics(session, edges));
  }
  Result<std::vector<FrameEdge>> statics(const std::string& session) override {
    return count("statics", store_->statics(session));
  }
  Status putRegions(const std::string& session, const std::vector<Region>& regions) override {
    return count("put_regions", store_->putRegions(session, regions));
  }
  Result<std::vector<Region>> regions(const std::string& session) override {
    return count("regions", store_->regions(session));
  }
  Status putGrid(const std::string& session, const GridRow& grid) override {
    return count("put_grid", store_->putGrid(session, grid));
  }
  Result<std::optional<GridRow>> grid(const std::string& session) override {
    return count("grid", store_->grid(session));
  }
  Status commitFrame(const std::string& session, const FrameRow& frame, const SemanticMap& map,
                     const SemanticMap::Touched& touched,
                     const std::vector<SemanticObject>& objects,
                     std::uint32_t next_object_id) override {
    const auto start = std::chrono::steady_clock::now();
    Status s = store_->commitFrame(session, frame, map, touched, objects, next_object_id);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    metrics_.observe("semmap_store_commit_seconds", s.ok() ? "result=\"ok\"" : "result=\"failed\"",
                     seconds);
    return count("commit_frame", std::move(s));
  }
  Status replaceMap(const std::string& session, const SemanticMap& map,
                    const std::vector<SemanticObject>& objects,
                    std::uint32_t next_object_id) override {
    return count("replace_map", store_->replaceMap(session, map, objects, next_object_id));
  }
  Status loadMap(const std::string& session, SemanticMap& map) override {
    return count("load_map", store_->loadMap(session, map));
  }
  Result<std::vector<SemanticObject>> objects(const std::string& session) override {
    return count("objects", store_->objects(session));
  }
  Result<std::vector<FrameLogRow>> frames(const std::string& session, std::uint32_t after,
                                          std::uint32_t limit) override {
    return count("frames", store_->frames(session, after, limit));
  }
  Result<std::vector<PoseRow>> trajectory(const std::string& session) override {
    return count("trajectory", store_->trajectory(session));
  }
  Result<std::vector<std::pair<std::string, std::string>>> rawParts(
      const std::string& session, std::uint32_t sequence) override {
    return count("raw_parts", store_->rawParts(session, sequence));
  }
  Result<std::string> integrityCheck() override {
    return count("integrity_check", store_->integrityCheck());
  }
  Status ping() override { return count("ping", store_->ping()); }
  LeaseStore* leases() override { return store_->leases(); }

 private:
  // Counts the failures of the store itself (kUnavailable, kIo); a refusal of the caller's
  // request (a taken name) is no store error.
  template <class R>
  R count(const char* op, R r) {
    if (!r.ok() &&
        (r.error().code == ErrorCode::kUnavailable || r.error().code == ErrorCode::kIo)) {
      metrics_.add("semmap_store_errors_total", std::string("op=\"") + op + "\"");
    }
    return r;
  }

  std::unique_ptr<SessionStore> store_;
  Metrics& metrics_;
};

}  // namespace

std::unique_ptr<SessionStore> meteredStore(std::unique_ptr<SessionStore> store, Metrics& metrics) {
  return std::make_unique<MeteredStore>(std::move(store), metrics);
}

void describeStoreMetrics(Metrics& metrics) {
  metrics.describe("semmap_store_errors_total", "counter",
                   "Calls the store failed (unreachable, I/O), by operation.");
  metrics.describe("semmap_store_commit_seconds", "histogram",
                   "Time to commit one frame to the store, by result.");
  metrics.add("semmap_store_errors_total", "op=\"commit_frame\"", 0.0);
}

}  // namespace semmap::server
