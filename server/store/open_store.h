#pragma once
// Chooses a store from its description: "sqlite:PATH", or a PostgreSQL connection URI
// (postgresql://... or postgres://...).

#include <memory>
#include <optional>
#include <string>

#include "session_store.h"

namespace semmap::server {

/// Whether `spec` names a store this build can open; a message saying why not otherwise.
Status checkStoreSpec(const std::string& spec);

/// Opens the store `spec` describes; an empty spec is the SQLite file semmap.db in `data_dir`.
/// `sync` applies to SQLite (PostgreSQL always commits with synchronous_commit on). A `replica`
/// opens the store with leases (lease_store.h), which only PostgreSQL has.
Result<std::unique_ptr<SessionStore>> openStore(
    const std::string& spec, const std::string& data_dir, SyncMode sync,
    const std::optional<ReplicaIdentity>& replica = std::nullopt);

/// The store's description without a password, for logs.
std::string describeStore(const std::string& spec, const std::string& data_dir);

}  // namespace semmap::server
