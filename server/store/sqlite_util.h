#pragma once
// What the SQLite backend's files share: prepared statements, transactions, the store's own
// encoding of a pose, and its schema with the migrations (sqlite_schema.cpp). Internal to
// server/store.

#include <sqlite3.h>

#include <optional>
#include <string>
#include <string_view>

#include <Eigen/Geometry>

#include "pose_bytes.h"
#include "semmap/core/result.h"
#include "semmap/mapping/objects.h"

namespace semmap::server::sqlite {

// A failure of the database while serving: the store is unavailable for the moment (a full disk,
// a lock held too long, an I/O error), and the same request may succeed once it is back, so it
// is a 503, never a 500.
inline Error dbError(sqlite3* db, const std::string& what) {
  return makeError(ErrorCode::kUnavailable,
                   "the store cannot serve: " + what + ": " + sqlite3_errmsg(db));
}

// A prepared statement, finalized on scope exit.
class Stmt {
 public:
  Stmt(sqlite3* db, const char* sql) : db_(db) {
    if (sqlite3_prepare_v2(db, sql, -1, &stmt_, nullptr) != SQLITE_OK) stmt_ = nullptr;
  }
  ~Stmt() { sqlite3_finalize(stmt_); }
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;

  bool ok() const { return stmt_ != nullptr; }
  Stmt& bind(int i, const std::string& s) {
    sqlite3_bind_text(stmt_, i, s.data(), static_cast<int>(s.size()), SQLITE_TRANSIENT);
    return *this;
  }
  Stmt& blob(int i, std::string_view s) {
    sqlite3_bind_blob(stmt_, i, s.data(), static_cast<int>(s.size()), SQLITE_TRANSIENT);
    return *this;
  }
  Stmt& bind(int i, double v) {
    sqlite3_bind_double(stmt_, i, v);
    return *this;
  }
  Stmt& bind(int i, std::int64_t v) {
    sqlite3_bind_int64(stmt_, i, v);
    return *this;
  }
  /// NULL when empty.
  Stmt& bind(int i, const std::optional<double>& v) {
    if (v) return bind(i, *v);
    sqlite3_bind_null(stmt_, i);
    return *this;
  }
  /// SQLITE_ROW, SQLITE_DONE or an error code.
  int step() { return sqlite3_step(stmt_); }
  void reset() {
    sqlite3_reset(stmt_);
    sqlite3_clear_bindings(stmt_);
  }
  std::string text(int col) const {
    const auto* p = sqlite3_column_blob(stmt_, col);
    const int n = sqlite3_column_bytes(stmt_, col);
    return p == nullptr ? std::string() : std::string(static_cast<const char*>(p), n);
  }
  std::int64_t integer(int col) const { return sqlite3_column_int64(stmt_, col); }
  double real(int col) const { return sqlite3_column_double(stmt_, col); }
  std::optional<double> optionalReal(int col) const {
    if (sqlite3_column_type(stmt_, col) == SQLITE_NULL) return std::nullopt;
    return real(col);
  }

  /// Steps through every row, calling row() for each (it returns a Status; an error stops the
  /// walk and is returned); an SQLite error, also one after the last row, is an error too.
  template <class F>
  Status eachRow(const std::string& what, F&& row) {
    if (!ok()) return dbError(db_, what);
    int rc = 0;
    while ((rc = step()) == SQLITE_ROW) {
      if (Status st = row(); !st.ok()) return st;
    }
    if (rc != SQLITE_DONE) return dbError(db_, what);
    return {};
  }

  /// Runs a statement that returns no rows.
  Status run(const std::string& what) {
    if (!ok()) return dbError(db_, what);
    const int rc = step();
    if (rc != SQLITE_DONE && rc != SQLITE_ROW) return dbError(db_, what);
    reset();
    return {};
  }

 private:
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
};

// BEGIN IMMEDIATE ... COMMIT, rolled back unless committed.
class Transaction {
 public:
  explicit Transaction(sqlite3* db) : db_(db) {
    ok_ = sqlite3_exec(db, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr) == SQLITE_OK;
  }
  ~Transaction() {
    if (ok_ && !done_) sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
  }
  Status begun() const { return ok_ ? Status{} : dbError(db_, "beginning a transaction"); }
  Status commit() {
    if (sqlite3_exec(db_, "COMMIT", nullptr, nullptr, nullptr) != SQLITE_OK) {
      return dbError(db_, "committing");
    }
    done_ = true;
    return {};
  }

 private:
  sqlite3* db_;
  bool ok_ = false;
  bool done_ = false;
};

using store::poseBytes;
using store::poseOf;

/// Writes one object as its row of object_rows.
Status insertObject(sqlite3* db, const std::string& session, const SemanticObject& o);

/// Takes the database from schema version `from` to kSqliteSchemaVersion, one transaction a
/// version; fails naming the version it could not reach.
Status migrate(sqlite3* db, int from);

}  // namespace semmap::server::sqlite
