#pragma once
// Who owns which session when several semmapd replicas share one store: a lease row per
// session (owner, the owner's internal URL, expiry, epoch) and a heartbeat row per replica.
//
// A replica claims a session whose lease is free or expired; every claim raises the session's
// epoch. Expiry is decided by the store's clock alone, so replicas need no synchronised clocks.
// The store keeps the epoch each claim gave and fences every write to the session with it: a
// write checks, in its own transaction and under a share lock of the lease row, that the lease
// still has the owner and the epoch of the claim. A replica that was paused past its lease and
// resumed can therefore never write into a session another replica took: its write fails with
// kUnavailable and the store forgets the claim.

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "semmap/core/result.h"

namespace semmap::server {

/// The replica a store writes for.
struct ReplicaIdentity {
  std::string id;         ///< unique in the fleet
  std::string url;        ///< where the other replicas reach it (http://host:port)
  double lease_s = 10.0;  ///< lifetime of a lease from its last renewal
};

/// What claiming a session gave.
struct LeaseClaim {
  bool held = false;       ///< this replica owns the session now
  std::int64_t epoch = 0;  ///< the session's epoch (the claim's when held)
  std::string owner;       ///< when not held: the live owner
  std::string owner_url;
};

struct LeaseRow {
  std::string session;
  std::string owner;
  std::string url;
  std::int64_t epoch = 0;
  bool live = false;  ///< not expired
};

struct ReplicaRow {
  std::string id;
  std::string url;
  int sessions = 0;   ///< the sessions it held at its last heartbeat
  bool live = false;  ///< its last heartbeat is younger than a lease
};

class LeaseStore {
 public:
  virtual ~LeaseStore() = default;
  virtual const ReplicaIdentity& identity() const = 0;

  /// Takes the session when its lease is free or expired (or this replica's own), raising its
  /// epoch; else names its live owner. kNotFound for a session the store does not have.
  virtual Result<LeaseClaim> claim(const std::string& session) = 0;
  /// What a renewal found, each session with the epoch of this replica's claim on it.
  struct Renewal {
    std::vector<std::pair<std::string, std::int64_t>> held;  ///< renewed
    std::vector<std::pair<std::string, std::int64_t>> lost;  ///< taken by another replica
  };
  /// Extends every lease this replica claimed and still holds. A lease another replica took is
  /// reported lost and its fence dropped, unless this replica claimed the session again
  /// meanwhile.
  virtual Result<Renewal> renew() = 0;
  /// Whether the store still fences writes to `session` with this replica's claim.
  virtual bool holds(const std::string& session) const = 0;
  /// Forgets the claim on `session` (its lease runs out unless claimed again).
  virtual void forget(const std::string& session) = 0;
  /// The same, only if the claim is the one of `epoch` (not a later claim of this replica).
  virtual void forget(const std::string& session, std::int64_t epoch) = 0;
  /// Ends every lease of this replica at once, and its heartbeat row: the next request for one
  /// of its sessions, at any replica, takes it over without waiting for the expiry.
  virtual Status releaseAll() = 0;

  /// Every lease, by session.
  virtual Result<std::vector<LeaseRow>> leases() = 0;
  /// The lease of one session; none for a session that never had one.
  virtual Result<std::optional<LeaseRow>> lease(const std::string& session) = 0;
  /// Writes this replica's heartbeat with the count of sessions it holds.
  virtual Status heartbeat(int sessions) = 0;
  /// Every replica that has a heartbeat row, by id.
  virtual Result<std::vector<ReplicaRow>> replicas() = 0;
};

}  // namespace semmap::server
