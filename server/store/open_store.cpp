#include "open_store.h"

#include "pg_store.h"
#include "sqlite_store.h"

namespace semmap::server {

namespace {

bool isPostgres(const std::string& spec) {
  return spec.rfind("postgresql://", 0) == 0 || spec.rfind("postgres://", 0) == 0;
}

}  // namespace

Status checkStoreSpec(const std::string& spec) {
  if (spec.rfind("sqlite:", 0) == 0) {
    if (spec.size() == 7)
      return makeError(ErrorCode::kInvalidArgument, "store sqlite: needs a path (sqlite:PATH)");
    return {};
  }
  if (isPostgres(spec)) return {};
  return makeError(ErrorCode::kInvalidArgument,
                   "store must be sqlite:PATH or a postgresql:// connection URI");
}

Result<std::unique_ptr<SessionStore>> openStore(const std::string& spec,
                                                const std::string& data_dir, SyncMode sync,
                                                const std::optional<ReplicaIdentity>& replica) {
  if (replica && !isPostgres(spec)) {
    return makeError(ErrorCode::kInvalidArgument,
                     "replicas share a PostgreSQL store: --replica-id needs --store postgresql://");
  }
  if (spec.empty()) return openSqliteStore(data_dir + "/semmap.db", sync);
  if (Status s = checkStoreSpec(spec); !s.ok()) return s.error();
  if (isPostgres(spec)) return openPgStore(spec, 4, replica);
  return openSqliteStore(spec.substr(7), sync);
}

std::string describeStore(const std::string& spec, const std::string& data_dir) {
  if (spec.empty()) return "sqlite:" + data_dir + "/semmap.db";
  // scheme://user:password@host... -> scheme://user@host...
  const std::size_t from = spec.find("://");
  if (from == std::string::npos) return spec;
  const std::size_t authority = from + 3;
  const std::size_t at = spec.find('@', authority);
  const std::size_t slash = spec.find('/', authority);
  if (at == std::string::npos || (slash != std::string::npos && slash < at)) return spec;
  const std::size_t colon = spec.find(':', authority);
  if (colon == std::string::npos || colon > at) return spec;
  return spec.substr(0, colon) + spec.substr(at);
}

}  // namespace semmap::server
