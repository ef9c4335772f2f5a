#include "pg_leases.h"

namespace semmap::server::pg {

namespace {

// A PostgreSQL array literal of `items` ({"a","b"}), every element quoted.
std::string arrayLiteral(const std::vector<std::string>& items) {
  std::string out = "{";
  for (const std::string& item : items) {
    if (out.size() > 1) out += ',';
    out += '"';
    for (char c : item) {
      if (c == '"' || c == '\\') out += '\\';
      out += c;
    }
    out += '"';
  }
  return out + "}";
}

Error lostLease(const std::string& session, const std::string& why) {
  return makeError(ErrorCode::kUnavailable,
                   "session " + session + " is no longer this replica's: " + why);
}

}  // namespace

Result<LeaseClaim> Leases::claim(const std::string& session) {
  auto c = pool_.get();
  if (!c.ok()) return c.error();
  // Free (no row), expired, or this replica's own: taken, and the epoch goes up, so that a
  // write of any earlier claim is refused from now on.
  auto taken = (*c)->exec(
      "claiming a session",
      "INSERT INTO session_leases(session, owner, url, epoch, expires) "
      "SELECT $1::text, $2::text, $3::text, 1, now() + make_interval(secs => $4::float8) "
      "WHERE EXISTS (SELECT 1 FROM sessions WHERE id = $1::text) "
      "ON CONFLICT (session) DO UPDATE SET owner = EXCLUDED.owner, url = EXCLUDED.url, "
      "epoch = session_leases.epoch + 1, expires = EXCLUDED.expires "
      "WHERE session_leases.expires < now() OR session_leases.owner = EXCLUDED.owner "
      "RETURNING epoch",
      Params().text(session).text(me_.id).text(me_.url).real(me_.lease_s));
  if (!taken.ok()) return taken.error();
  LeaseClaim out;
  if (taken->size() == 1) {
    out.held = true;
    out.epoch = taken->integer(0, 0);
    remember(session, out.epoch);
    return out;
  }
  auto owner = (*c)->exec("reading a lease",
                          "SELECT owner, url, epoch FROM session_leases WHERE session = $1",
                          Params().text(session));
  if (!owner.ok()) return owner.error();
  if (owner->size() == 0) {
    return makeError(ErrorCode::kNotFound, "no session with id \"" + session + "\"");
  }
  out.owner = owner->text(0, 0);
  out.owner_url = owner->text(0, 1);
  out.epoch = owner->integer(0, 2);
  return out;
}

Result<LeaseStore::Renewal> Leases::renew() {
  std::map<std::string, std::int64_t> mine;
  {
    std::lock_guard lock(mutex_);
    mine = epochs_;
  }
  Renewal out;
  if (mine.empty()) return out;
  std::vector<std::string> ids;
  for (const auto& [id, epoch] : mine) ids.push_back(id);
  auto c = pool_.get();
  if (!c.ok()) return c.error();
  // Only the claims this process made: a lease row of an earlier run under the same id is left
  // to run out.
  auto r =
      (*c)->exec("renewing leases",
                 "UPDATE session_leases SET expires = now() + make_interval(secs => $3::float8) "
                 "WHERE owner = $1 AND session = ANY($2::text[]) RETURNING session, epoch",
                 Params().text(me_.id).text(arrayLiteral(ids)).real(me_.lease_s));
  if (!r.ok()) return r.error();
  std::map<std::string, std::int64_t> renewed;
  for (int i = 0; i < r->size(); ++i) renewed[r->text(i, 0)] = r->integer(i, 1);
  std::lock_guard lock(mutex_);
  for (const auto& [id, epoch] : mine) {
    const auto it = renewed.find(id);
    if (it != renewed.end() && it->second == epoch) {
      out.held.emplace_back(id, epoch);
      continue;
    }
    out.lost.emplace_back(id, epoch);
    // A claim made during the round trip is newer than the one renewed: it stays.
    const auto now = epochs_.find(id);
    if (now != epochs_.end() && now->second == epoch) epochs_.erase(now);
  }
  return out;
}

bool Leases::holds(const std::string& session) const {
  std::lock_guard lock(mutex_);
  return epochs_.count(session) > 0;
}

void Leases::forget(const std::string& session) {
  std::lock_guard lock(mutex_);
  epochs_.erase(session);
}

void Leases::forget(const std::string& session, std::int64_t epoch) {
  std::lock_guard lock(mutex_);
  const auto it = epochs_.find(session);
  if (it != epochs_.end() && it->second == epoch) epochs_.erase(it);
}

void Leases::remember(const std::string& session, std::int64_t epoch) {
  std::lock_guard lock(mutex_);
  epochs_[session] = epoch;
}

Status Leases::releaseAll() {
  {
    std::lock_guard lock(mutex_);
    epochs_.clear();
  }
  auto c = pool_.get();
  if (!c.ok()) return c.error();
  Transaction t(**c);
  if (Status s = t.begun(); !s.ok()) return s;
  // Expired, not deleted: the epoch stays, and the next claim raises it.
  if (Status s = statusOf((*c)->exec(
          "releasing leases",
          "UPDATE session_leases SET expires = now() - interval '1 second' WHERE owner = $1",
          Params().text(me_.id)));
      !s.ok()) {
    return s;
  }
  if (Status s = statusOf((*c)->exec("leaving the replicas", "DELETE FROM replicas WHERE id = $1",
                                     Params().text(me_.id)));
      !s.ok()) {
    return s;
  }
  return t.commit();
}

Status Leases::fence(Conn& db, const std::string& session) {
  std::int64_t epoch = 0;
  {
    std::lock_guard lock(mutex_);
    const auto it = epochs_.find(session);
    if (it == epochs_.end()) return lostLease(session, "it holds no lease on it");
    epoch = it->second;
  }
  auto r = db.exec("checking the session's lease",
                   "SELECT owner, epoch FROM session_leases WHERE session = $1 FOR SHARE",
                   Params().text(session));
  if (!r.ok()) return r.error();
  if (r->size() == 1 && r->text(0, 0) == me_.id && r->integer(0, 1) == epoch) return {};
  forget(session);
  return lostLease(session, r->size() == 0 ? "its lease is gone"
                                           : "replica " + r->text(0, 0) + " took it over (epoch " +
                                                 r->text(0, 1) + ", this replica's " +
                                                 std::to_string(epoch) + ")");
}

Status Leases::claimNew(Conn& db, const std::string& session) {
  return statusOf(db.exec("claiming a new session",
                          "INSERT INTO session_leases(session, owner, url, epoch, expires) "
                          "VALUES($1, $2, $3, 1, now() + make_interval(secs => $4::float8))",
                          Params().text(session).text(me_.id).text(me_.url).real(me_.lease_s)));
}

Result<std::vector<LeaseRow>> Leases::leases() {
  auto c = pool_.get();
  if (!c.ok()) return c.error();
  auto r = (*c)->exec("reading leases",
                      "SELECT session, owner, url, epoch, expires > now() FROM session_leases "
                      "ORDER BY session COLLATE \"C\"");
  if (!r.ok()) return r.error();
  std::vector<LeaseRow> out;
  for (int i = 0; i < r->size(); ++i) {
    out.push_back(
        {r->text(i, 0), r->text(i, 1), r->text(i, 2), r->integer(i, 3), r->text(i, 4) == "t"});
  }
  return out;
}

Result<std::optional<LeaseRow>> Leases::lease(const std::string& session) {
  auto c = pool_.get();
  if (!c.ok()) return c.error();
  auto r = (*c)->exec("reading a lease",
                      "SELECT session, owner, url, epoch, expires > now() FROM session_leases "
                      "WHERE session = $1",
                      Params().text(session));
  if (!r.ok()) return r.error();
  if (r->size() == 0) return std::optional<LeaseRow>();
  return std::optional<LeaseRow>(LeaseRow{r->text(0, 0), r->text(0, 1), r->text(0, 2),
                                          r->integer(0, 3), r->text(0, 4) == "t"});
}

Status Leases::heartbeat(int sessions) {
  auto c = pool_.get();
  if (!c.ok()) return c.error();
  return statusOf((*c)->exec("writing the heartbeat",
                             "INSERT INTO replicas(id, url, sessions, seen) VALUES($1, $2, $3, "
                             "now()) ON CONFLICT (id) DO UPDATE SET url = EXCLUDED.url, "
                             "sessions = EXCLUDED.sessions, seen = EXCLUDED.seen",
                             Params().text(me_.id).text(me_.url).integer(sessions)));
}

Result<std::vector<ReplicaRow>> Leases::replicas() {
  auto c = pool_.get();
  if (!c.ok()) return c.error();
  auto r = (*c)->exec("reading replicas",
                      "SELECT id, url, sessions, seen > now() - make_interval(secs => $1::float8) "
                      "FROM replicas ORDER BY id COLLATE \"C\"",
                      Params().real(me_.lease_s));
  if (!r.ok()) return r.error();
  std::vector<ReplicaRow> out;
  for (int i = 0; i < r->size(); ++i) {
    out.push_back(
        {r->text(i, 0), r->text(i, 1), static_cast<int>(r->integer(i, 2)), r->text(i, 3) == "t"});
  }
  return out;
}

}  // namespace semmap::server::pg
