#include "pg_util.h"

#include <cstdio>
#include <cstdlib>

namespace semmap::server::pg {

namespace {

// How long a new connection may take before the store counts as unreachable; the URI's own
// connect_timeout wins.
constexpr const char* kConnectTimeoutS = "5";

std::string messageOf(PGconn* c) {
  std::string m = c ? PQerrorMessage(c) : "out of memory";
  while (!m.empty() && (m.back() == '\n' || m.back() == ' ')) m.pop_back();
  return m;
}

Error unavailable(const std::string& what, const std::string& why) {
  return makeError(ErrorCode::kUnavailable, "the store cannot serve: " + what + ": " + why);
}

}  // namespace

std::int64_t Rows::integer(int row, int col) const {
  return std::strtoll(PQgetvalue(r_, row, col), nullptr, 10);
}

double Rows::real(int row, int col) const { return std::strtod(PQgetvalue(r_, row, col), nullptr); }

std::string Rows::bytes(int row, int col) const {
  std::size_t n = 0;
  unsigned char* p =
      PQunescapeBytea(reinterpret_cast<const unsigned char*>(PQgetvalue(r_, row, col)), &n);
  if (p == nullptr) return std::string();
  std::string out(reinterpret_cast<const char*>(p), n);
  PQfreemem(p);
  return out;
}

std::string Rows::state() const {
  const char* s = r_ ? PQresultErrorField(r_, PG_DIAG_SQLSTATE) : nullptr;
  return s ? s : "";
}

Params& Params::text(std::string v) {
  values_.push_back(std::move(v));
  formats_.push_back(0);
  nulls_.push_back(false);
  return *this;
}

Params& Params::real(double v) {
  // %.17g gives back the same double.
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return text(buf);
}

Params& Params::integer(std::int64_t v) { return text(std::to_string(v)); }

Params& Params::bytes(std::string v) {
  values_.push_back(std::move(v));
  formats_.push_back(1);
  nulls_.push_back(false);
  return *this;
}

Params& Params::null() {
  values_.emplace_back();
  formats_.push_back(0);
  nulls_.push_back(true);
  return *this;
}

Conn::~Conn() { pool_->giveBack(c_); }

Result<Rows> Conn::exec(const std::string& what, const char* sql, const Params& p) {
  const std::size_t n = p.values_.size();
  std::vector<const char*> values(n);
  std::vector<int> lengths(n);
  for (std::size_t i = 0; i < n; ++i) {
    values[i] = p.nulls_[i] ? nullptr : p.values_[i].data();
    lengths[i] = static_cast<int>(p.values_[i].size());
  }
  Rows rows(PQexecParams(c_, sql, static_cast<int>(n), nullptr, values.data(), lengths.data(),
                         p.formats_.data(), 0));
  const std::string state = rows.state();
  switch (rows.status()) {
    case PGRES_COMMAND_OK:
    case PGRES_TUPLES_OK:
      return rows;
    default:
      break;
  }
  if (state == "23505") return makeError(ErrorCode::kConflict, what + ": " + messageOf(c_));
  return unavailable(what, messageOf(c_));
}

Status Conn::run(const std::string& what, const char* sql) {
  Rows rows(PQexec(c_, sql));
  const ExecStatusType st = rows.status();
  if (st == PGRES_COMMAND_OK || st == PGRES_TUPLES_OK) return {};
  return unavailable(what, messageOf(c_));
}

Pool::~Pool() {
  for (PGconn* c : idle_) PQfinish(c);
}

Result<std::unique_ptr<Conn>> Pool::get() {
  {
    std::unique_lock lock(mutex_);
    for (;;) {
      freed_.wait(lock, [&] { return !idle_.empty() || open_ < size_; });
      if (idle_.empty()) break;
      PGconn* c = idle_.back();
      idle_.pop_back();
      // A server that closed the connection (a restart, an administrator) has said so on the
      // socket: reading what is there, without waiting, finds out before the call fails on it.
      if (PQconsumeInput(c) == 1 && PQstatus(c) == CONNECTION_OK) {
        return std::make_unique<Conn>(this, c);
      }
      PQfinish(c);
      --open_;
    }
    ++open_;
  }
  // Connecting outside the lock: other calls go on meanwhile.
  // TCP keepalives (idle) and the TCP user timeout (data unacknowledged) find a server gone
  // without a word (a network partition, a machine down) within about half a minute, so that a
  // call fails with 503 instead of waiting for ever. The URI's own settings win: expand_dbname
  // puts them over the keywords before "dbname".
  const char* keys[] = {"connect_timeout",     "keepalives",       "keepalives_idle",
                        "keepalives_interval", "keepalives_count", "tcp_user_timeout",
                        "application_name",    "dbname",           nullptr};
  const char* values[] = {kConnectTimeoutS, "1",       "10",         "5",    "3",
                          "30000",          "semmapd", uri_.c_str(), nullptr};
  PGconn* c = PQconnectdbParams(keys, values, 1);
  // synchronous_commit is set on every connection, so that a server configured otherwise still
  // acknowledges a frame only once it is on disk; doubles are written in full.
  bool ok = c != nullptr && PQstatus(c) == CONNECTION_OK;
  if (ok) {
    PGresult* set = PQexec(c, "SET synchronous_commit = on; SET extra_float_digits = 3");
    ok = PQresultStatus(set) == PGRES_COMMAND_OK;
    PQclear(set);
  }
  if (!ok) {
    const std::string why = messageOf(c);
    PQfinish(c);
    {
      std::lock_guard lock(mutex_);
      --open_;
    }
    freed_.notify_one();
    return unavailable("connecting to PostgreSQL", why);
  }
  PQsetNoticeProcessor(
      c, [](void*, const char*) {}, nullptr);
  return std::make_unique<Conn>(this, c);
}

void Pool::giveBack(PGconn* c) {
  {
    std::lock_guard lock(mutex_);
    // A connection that broke, or one left inside a transaction, is not lent again.
    if (PQstatus(c) == CONNECTION_OK && PQtransactionStatus(c) == PQTRANS_IDLE) {
      idle_.push_back(c);
    } else {
      const bool broke = PQstatus(c) == CONNECTION_BAD;
      PQfinish(c);
      --open_;
      // A connection that broke makes the idle ones suspect (a restarted server broke them
      // all): the next calls connect anew.
      if (broke) {
        for (PGconn* other : idle_) PQfinish(other);
        open_ -= static_cast<int>(idle_.size());
        idle_.clear();
      }
    }
  }
  freed_.notify_all();
}

Transaction::Transaction(Conn& c) : c_(c) { begun_ = c.run("beginning a transaction", "BEGIN"); }

Transaction::~Transaction() {
  // A failed rollback leaves the connection broken or inside the transaction: the pool drops it.
  if (begun_.ok() && !done_) (void)c_.run("rolling back", "ROLLBACK");
}

Status Transaction::commit() {
  done_ = true;
  return c_.run("committing", "COMMIT");
}

}  // namespace semmap::server::pg
