#pragma once
// The leases of the PostgreSQL store (lease_store.h): claims, renewals, heartbeats, and the
// fence that every write to a session runs inside its own transaction.

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "lease_store.h"
#include "pg_util.h"

namespace semmap::server::pg {

class Leases final : public LeaseStore {
 public:
  Leases(Pool& pool, ReplicaIdentity me) : pool_(pool), me_(std::move(me)) {}

  const ReplicaIdentity& identity() const override { return me_; }
  Result<LeaseClaim> claim(const std::string& session) override;
  Result<Renewal> renew() override;
  bool holds(const std::string& session) const override;
  void forget(const std::string& session) override;
  void forget(const std::string& session, std::int64_t epoch) override;
  Status releaseAll() override;
  Result<std::vector<LeaseRow>> leases() override;
  Result<std::optional<LeaseRow>> lease(const std::string& session) override;
  Status heartbeat(int sessions) override;
  Result<std::vector<ReplicaRow>> replicas() override;

  /// Inside a write's transaction: fails (kUnavailable) unless this replica still holds the
  /// session at the epoch of its claim, and holds the lease row shared until the commit, so
  /// that a take-over waits for the write to end.
  Status fence(Conn& db, const std::string& session);
  /// Inside createSession's transaction: the new session's lease, epoch 1, for this replica.
  Status claimNew(Conn& db, const std::string& session);
  /// After that transaction committed.
  void remember(const std::string& session, std::int64_t epoch);

 private:
  Pool& pool_;
  const ReplicaIdentity me_;
  mutable std::mutex mutex_;
  std::map<std::string, std::int64_t> epochs_;  // session -> epoch of this replica's claim
};

}  // namespace semmap::server::pg
