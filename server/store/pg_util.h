#pragma once
// What the PostgreSQL backend's files share: a small pool of libpq connections, statements with
// their parameters, transactions, and the schema with its migrations (pg_schema.cpp). Internal to
// server/store.

#include <libpq-fe.h>

#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "semmap/core/result.h"
#include "settings_rows.h"

namespace semmap::server::pg {

/// A query's result, cleared on scope exit.
class Rows {
 public:
  Rows() = default;
  explicit Rows(PGresult* r) : r_(r) {}
  ~Rows() { PQclear(r_); }
  Rows(Rows&& o) noexcept : r_(o.r_) { o.r_ = nullptr; }
  Rows& operator=(Rows&& o) noexcept {
    std::swap(r_, o.r_);
    return *this;
  }
  Rows(const Rows&) = delete;
  Rows& operator=(const Rows&) = delete;

  ExecStatusType status() const { return PQresultStatus(r_); }
  int size() const { return PQntuples(r_); }
  bool null(int row, int col) const { return PQgetisnull(r_, row, col) != 0; }
  std::string text(int row, int col) const {
    return std::string(PQgetvalue(r_, row, col),
                       static_cast<std::size_t>(PQgetlength(r_, row, col)));
  }
  std::int64_t integer(int row, int col) const;
  double real(int row, int col) const;
  /// A bytea column (text results hold it hex-encoded).
  std::string bytes(int row, int col) const;
  /// The SQLSTATE of a failed statement ("" when it succeeded or none was given).
  std::string state() const;

 private:
  PGresult* r_ = nullptr;
};

/// Parameters of one statement: text values, and binary ones for bytea.
class Params {
 public:
  Params& text(std::string v);
  Params& real(double v);
  Params& integer(std::int64_t v);
  Params& bytes(std::string v);
  Params& null();

 private:
  friend class Conn;
  std::vector<std::string> values_;
  std::vector<int> formats_;
  std::vector<bool> nulls_;
};

/// One connection, borrowed from the pool and given back on scope exit. A connection that broke
/// is dropped instead: the pool opens a new one when it is next needed.
class Pool;
class Conn {
 public:
  Conn(Pool* pool, PGconn* c) : pool_(pool), c_(c) {}
  ~Conn();
  Conn(const Conn&) = delete;
  Conn& operator=(const Conn&) = delete;

  /// Runs one statement; a failure is kUnavailable (the store cannot serve at the moment), or
  /// kConflict for a unique violation.
  Result<Rows> exec(const std::string& what, const char* sql, const Params& p = Params());
  /// Runs statements without parameters (several, separated by ';').
  Status run(const std::string& what, const char* sql);
  PGconn* raw() const { return c_; }

 private:
  Pool* pool_;
  PGconn* c_;
};

class Pool {
 public:
  Pool(std::string uri, int size) : uri_(std::move(uri)), size_(size) {}
  ~Pool();
  Pool(const Pool&) = delete;
  Pool& operator=(const Pool&) = delete;

  /// An idle connection, or a new one while fewer than `size` are open; waits for one otherwise.
  Result<std::unique_ptr<Conn>> get();

 private:
  friend class Conn;
  void giveBack(PGconn* c);

  std::string uri_;
  int size_;
  std::mutex mutex_;
  std::condition_variable freed_;
  std::vector<PGconn*> idle_;
  int open_ = 0;
};

/// Whether a statement ran, its rows left aside.
inline Status statusOf(const Result<Rows>& r) { return r.ok() ? Status{} : Status(r.error()); }

/// BEGIN ... COMMIT on one connection, rolled back unless committed.
class Transaction {
 public:
  explicit Transaction(Conn& c);
  ~Transaction();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  Status begun() const { return begun_; }
  Status commit();

 private:
  Conn& c_;
  Status begun_;
  bool done_ = false;
};

/// A session's settings as its rows of session_settings.
Status insertSettings(Conn& c, const std::string& session, const SettingRows& rows);

/// Takes the database to kPgSchemaVersion (creating the schema in an empty one), one transaction
/// a version, under an advisory lock so that servers starting together migrate once. A newer
/// schema is refused (kUnsupported).
Status migrate(Conn& c);

}  // namespace semmap::server::pg
