// The replica's part of a fleet (README, "Running a fleet"): which sessions it holds, the
// take-over of a session whose lease ran out, the renewal of its leases, and the hand-off on
// SIGTERM. The safety of it all is the store's fence (store/lease_store.h): whatever a replica
// believes here, a write into a session another replica took is refused by the store.

#include <algorithm>
#include <chrono>
#include <iostream>
#include <iterator>
#include <map>
#include <mutex>

#include "service.h"
#include "session.h"
#include "turnstile.h"

namespace semmap::server {

namespace {

using Clock = std::chrono::steady_clock;

std::int64_t nowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch())
      .count();
}

// Until when a lease renewed (or claimed) at `start` surely lasts, by this machine's clock: the
// store's clock started the lifetime after `start`, and a fifth of it is kept for clock drift.
std::int64_t leaseUntil(std::int64_t start_ns, double lease_s) {
  return start_ns + static_cast<std::int64_t>(lease_s * 0.8e9);
}

void logLine(const nlohmann::json& line) { std::cout << line.dump() << '\n' << std::flush; }

Error movedAway(const std::string& id, const std::string& why) {
  return makeError(ErrorCode::kUnavailable, "session " + id + " " + why + "; retry");
}

}  // namespace

std::int64_t Service::leaseDeadlineFromNow() const {
  return leaseUntil(nowNs(), options_.cluster.lease_s);
}

bool Service::holdsLocally(const std::string& id) const {
  std::shared_lock lock(sessions_mutex_);
  const auto it = sessions_.find(id);
  return it != sessions_.end() && !it->second->moved && leases_->holds(id) &&
         nowNs() < it->second->lease_until_ns.load();
}

std::shared_ptr<Session> Service::unload(const std::string& id, const std::string& why) {
  std::shared_ptr<Session> s;
  {
    std::unique_lock lock(sessions_mutex_);
    const auto it = sessions_.find(id);
    if (it == sessions_.end()) return nullptr;
    s = it->second;
    sessions_.erase(it);
  }
  s->moved = true;
  leases_->forget(id, s->lease_epoch);
  {
    // Until its changes in flight end, a claim of the session waits for this copy.
    std::lock_guard lock(draining_mutex_);
    auto& copies = draining_[id];
    copies.erase(std::remove_if(copies.begin(), copies.end(),
                                [](const std::weak_ptr<Session>& c) { return c.expired(); }),
                 copies.end());
    copies.push_back(s);
  }
  // Its event streams end; a viewer reconnects (through the balancer) to the new owner.
  s->events->close();
  metrics_.add("semmap_cluster_sessions_released_total", "");
  logLine({{"msg", "session released"}, {"session", id}, {"why", why}});
  return s;
}

std::int64_t Service::leaseEpochOf(const std::string& id) const {
  std::shared_lock lock(sessions_mutex_);
  const auto it = sessions_.find(id);
  return it == sessions_.end() ? 0 : it->second->lease_epoch;
}

void Service::awaitDrained(const std::string& id) {
  std::vector<std::shared_ptr<Session>> copies;
  {
    std::lock_guard lock(draining_mutex_);
    const auto it = draining_.find(id);
    if (it == draining_.end()) return;
    for (const auto& c : it->second) {
      if (auto live = c.lock()) copies.push_back(std::move(live));
    }
    draining_.erase(it);
  }
  // A change that got its turn before the copy was let go writes under the old claim; one
  // after it is refused (Session::takesChanges). Past this turn, none is left.
  for (const auto& c : copies) {
    Turn last(c->turns);
    last.wait();
  }
}

std::shared_ptr<std::mutex> Service::claimLock(const std::string& id) {
  std::lock_guard lock(claim_locks_mutex_);
  if (claim_locks_.size() > 4096) {
    for (auto it = claim_locks_.begin(); it != claim_locks_.end();) {
      it = it->second.expired() ? claim_locks_.erase(it) : std::next(it);
    }
  }
  auto& weak = claim_locks_[id];
  auto m = weak.lock();
  if (!m) {
    m = std::make_shared<std::mutex>();
    weak = m;
  }
  return m;
}

Result<Placement> Service::place(const std::string& id, bool forwarded) {
  if (!leases_) return Placement{};
  if (stopping_ && leaseEpochOf(id) != 0) {
    // Stopping: the sessions held here go once the frames admitted are stored and the leases
    // released; a request for one waits for that and is then forwarded to its new owner.
    std::unique_lock lock(handoff_mutex_);
    handoff_cv_.wait_for(lock, std::chrono::seconds(30), [this] { return handed_off_; });
  }
  if (holdsLocally(id)) return Placement{};
  const ClusterOptions& o = options_.cluster;
  // Held by a live replica: forwarded at once, without waiting for any claim here.
  auto lease = leases_->lease(id);
  if (!lease.ok()) return lease.error();
  const auto ownedElsewhere = [&](const std::optional<LeaseRow>& l) {
    return l && l->live && l->owner != o.replica_id;
  };
  if (ownedElsewhere(*lease) && !forwarded) return Placement{false, (*lease)->url};

  const auto lock = claimLock(id);
  std::lock_guard claiming(*lock);
  if (holdsLocally(id)) return Placement{};
  // A copy whose lease is no longer sure is let go first; it is loaded again from the store if
  // this replica takes the session (back).
  unload(id, "its lease was not renewed in time");
  awaitDrained(id);
  lease = leases_->lease(id);
  if (!lease.ok()) return lease.error();
  if (ownedElsewhere(*lease)) {
    if (forwarded) {
      return movedAway(id, "is held by replica " + (*lease)->owner + ", which did not serve it");
    }
    return Placement{false, (*lease)->url};
  }
  // Stopping, or full: the session goes to the least loaded other live replica.
  const bool full = o.max_sessions > 0 && [&] {
    std::shared_lock sessions(sessions_mutex_);
    return static_cast<int>(sessions_.size()) >= o.max_sessions;
  }();
  if ((stopping_ || full) && !forwarded) {
    auto replicas = leases_->replicas();
    if (!replicas.ok()) return replicas.error();
    const ReplicaRow* best = nullptr;
    for (const ReplicaRow& r : *replicas) {
      if (!r.live || r.id == o.replica_id) continue;
      if (full && !stopping_ && r.sessions >= o.max_sessions) continue;
      if (best == nullptr || r.sessions < best->sessions) best = &r;
    }
    if (best != nullptr) return Placement{false, best->url};
  }
  if (stopping_) return movedAway(id, "is being handed off by a stopping replica");

  const std::int64_t start = nowNs();
  auto claim = leases_->claim(id);
  if (!claim.ok()) return claim.error();
  if (!claim->held) {
    if (forwarded) return movedAway(id, "was just taken by replica " + claim->owner);
    return Placement{false, claim->owner_url};
  }
  auto rows = store_->sessions();
  Result<std::shared_ptr<Session>> loaded = makeError(ErrorCode::kNotFound, "no session " + id);
  if (!rows.ok()) {
    loaded = rows.error();
  } else {
    for (const SessionRow& row : *rows) {
      if (row.id == id) loaded = load(row);
    }
  }
  if (!loaded.ok()) {
    leases_->forget(id, claim->epoch);
    if (loaded.error().code == ErrorCode::kNotFound) return loaded.error();
    return makeError(ErrorCode::kUnavailable,
                     "session " + id + " could not be loaded: " + loaded.error().message);
  }
  (*loaded)->lease_epoch = claim->epoch;
  (*loaded)->lease_until_ns = leaseUntil(start, o.lease_s);
  {
    std::unique_lock sessions(sessions_mutex_);
    sessions_[id] = *loaded;
  }
  metrics_.add("semmap_cluster_takeovers_total", "");
  logLine({{"msg", "session taken over"},
           {"session", id},
           {"epoch", claim->epoch},
           {"load_ms", static_cast<double>(nowNs() - start) / 1e6}});
  return Placement{};
}

Result<std::vector<std::pair<std::string, LeaseRow>>> Service::owners() {
  if (!leases_) return makeError(ErrorCode::kUnsupported, "not a replica of a fleet");
  auto rows = store_->sessions();
  if (!rows.ok()) return rows.error();
  auto all = leases_->leases();
  if (!all.ok()) return all.error();
  std::map<std::string, LeaseRow> by_session;
  for (LeaseRow& l : *all) by_session[l.session] = std::move(l);
  std::vector<std::pair<std::string, LeaseRow>> out;
  for (const SessionRow& row : *rows) {
    LeaseRow l = by_session[row.id];
    if (!l.live) l = LeaseRow{row.id, "", "", l.epoch, false};
    out.emplace_back(row.id, std::move(l));
  }
  return out;
}

void Service::renewLeases() {
  const std::int64_t start = nowNs();
  auto renewal = leases_->renew();
  if (renewal.ok()) {
    std::vector<std::string> lost;
    {
      std::shared_lock lock(sessions_mutex_);
      for (const auto& [id, epoch] : renewal->held) {
        const auto it = sessions_.find(id);
        if (it != sessions_.end() && it->second->lease_epoch == epoch) {
          it->second->lease_until_ns = leaseUntil(start, options_.cluster.lease_s);
        }
      }
      // Only the copy of the claim that was lost: one claimed again meanwhile stays.
      for (const auto& [id, epoch] : renewal->lost) {
        const auto it = sessions_.find(id);
        if (it != sessions_.end() && it->second->lease_epoch == epoch) lost.push_back(id);
      }
    }
    for (const std::string& id : lost) unload(id, "another replica took it over");
  } else {
    metrics_.add("semmap_cluster_renewal_failures_total", "");
  }
  int count = 0;
  {
    std::shared_lock lock(sessions_mutex_);
    count = static_cast<int>(sessions_.size());
  }
  if (!stopping_ && !leases_->heartbeat(count).ok()) {
    metrics_.add("semmap_cluster_renewal_failures_total", "");
  }
}

Status Service::startRenewing() {
  // An earlier run under this id left leases behind: they end now, not at their expiry.
  if (Status s = leases_->releaseAll(); !s.ok()) return s;
  if (Status s = leases_->heartbeat(0); !s.ok()) return s;
  renewer_ = std::thread([this] {
    const auto period = std::chrono::duration<double>(options_.cluster.renew_s);
    std::unique_lock lock(renew_mutex_);
    while (!renew_cv_.wait_for(lock, period, [this] { return renew_stop_; })) {
      lock.unlock();
      renewLeases();
      lock.lock();
    }
  });
  return {};
}

void Service::stopRenewing() {
  {
    std::lock_guard lock(renew_mutex_);
    renew_stop_ = true;
  }
  renew_cv_.notify_all();
  if (renewer_.joinable()) renewer_.join();
}

void Service::handOff() {
  if (!leases_) return;
  stopRenewing();
  std::vector<std::string> ids;
  {
    if (Status s = leases_->releaseAll(); !s.ok()) {
      logLine({{"msg", "leases not released; they run out instead"}, {"error", s.error().message}});
    }
    std::shared_lock lock(sessions_mutex_);
    for (const auto& [id, s] : sessions_) ids.push_back(id);
  }
  for (const std::string& id : ids) unload(id, "the replica is stopping");
  {
    std::lock_guard lock(handoff_mutex_);
    handed_off_ = true;
  }
  handoff_cv_.notify_all();
  logLine({{"msg", "leases released"}, {"sessions", ids.size()}});
}

}  // namespace semmap::server
