#pragma once
// PostgreSQL for the tests: a private server started by pg_test_server.sh, never a cluster the
// tests did not start. Under CTest the server is the fixture's (tests/CMakeLists.txt starts it
// once for all the tests that need it and names its folder in SEMMAP_PG_TEST_DIR); a test binary
// run by hand starts one of its own and stops it at exit. Each test takes a fresh database.
//
// When the PostgreSQL binaries are not installed the tests skip, saying so; with
// SEMMAP_REQUIRE_POSTGRESQL=1 (CI, whose install-deps.sh installs them) they fail instead.

#include <libpq-fe.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "test_util.h"

namespace semmap::test {

/// One private PostgreSQL server in its own folder.
class PgServer {
 public:
  /// Starts a server in a new temporary folder (stopped by the destructor).
  static std::unique_ptr<PgServer> start() {
    auto s = std::unique_ptr<PgServer>(new PgServer(uniqueTempDir("semmap-pg"), true));
    s->run("start");
    s->read();
    return s;
  }
  /// The server the tests of this process share: the CTest fixture's, or one started now.
  static PgServer& shared() {
    static std::unique_ptr<PgServer> server = [] {
      const char* dir = std::getenv("SEMMAP_PG_TEST_DIR");
      if (dir != nullptr && *dir != '\0') {
        auto s = std::unique_ptr<PgServer>(new PgServer(dir, false));
        s->read();
        if (s->error_.empty() && s->uri_.empty() && s->absent_.empty()) {
          s->error_ = "the PostgreSQL test fixture did not start a server in " + s->dir_.string();
        }
        return s;
      }
      return start();
    }();
    return *server;
  }

  ~PgServer() {
    if (!owned_) return;
    run("stop");
    std::error_code ec;
    std::filesystem::remove(dir_.string() + ".log", ec);
  }
  PgServer(const PgServer&) = delete;
  PgServer& operator=(const PgServer&) = delete;

  /// Why the tests cannot use PostgreSQL here ("" when they can); absent() tells a skip from a
  /// failure.
  std::string unusable() const { return !error_.empty() ? error_ : absent_; }
  bool absent() const { return error_.empty() && !absent_.empty(); }

  /// The superuser's URI of the server's default database.
  const std::string& adminUri() const { return uri_; }
  /// The URI of `name` on this server.
  std::string uriOf(const std::string& database) const {
    return uri_.substr(0, uri_.rfind('/') + 1) + database;
  }
  /// A new empty database, named after `stem` and a counter; its URI.
  std::string freshDatabase(const std::string& stem) {
    static std::atomic<int> counter{0};
    std::string name = stem + "_" + std::to_string(::getpid()) + "_" + std::to_string(++counter);
    for (char& c : name) {
      if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
    }
    const std::string sql = "CREATE DATABASE " + name + " TEMPLATE template0";
    EXPECT_EQ(exec(uri_, sql), "") << sql;
    return uriOf(name);
  }
  /// pg_ctl restart -m fast: the server stops its connections and starts again on its port.
  bool restartFast() { return run("restart"); }

  /// Runs `sql` on the database of `uri`; "" or the error.
  static std::string exec(const std::string& uri, const std::string& sql) {
    PGconn* c = PQconnectdb(uri.c_str());
    std::string error;
    if (PQstatus(c) != CONNECTION_OK) {
      error = PQerrorMessage(c);
    } else {
      PGresult* r = PQexec(c, sql.c_str());
      const auto st = PQresultStatus(r);
      if (st != PGRES_COMMAND_OK && st != PGRES_TUPLES_OK) error = PQerrorMessage(c);
      PQclear(r);
    }
    PQfinish(c);
    return error;
  }
  /// The first column of the first row of `sql` as an integer; -1 on any failure or NULL.
  static std::int64_t queryInt(const std::string& uri, const std::string& sql) {
    PGconn* c = PQconnectdb(uri.c_str());
    std::int64_t v = -1;
    if (PQstatus(c) == CONNECTION_OK) {
      PGresult* r = PQexec(c, sql.c_str());
      if (PQresultStatus(r) == PGRES_TUPLES_OK && PQntuples(r) > 0 && !PQgetisnull(r, 0, 0)) {
        v = std::strtoll(PQgetvalue(r, 0, 0), nullptr, 10);
      }
      PQclear(r);
    }
    PQfinish(c);
    return v;
  }

 private:
  PgServer(std::filesystem::path dir, bool owned) : dir_(std::move(dir)), owned_(owned) {}

  bool run(const std::string& command) {
    const std::string line = std::string("bash '") + SEMMAP_PG_TEST_SERVER + "' " + command + " '" +
                             dir_.string() + "' >'" + dir_.string() + ".log' 2>&1";
    const bool ok = std::system(line.c_str()) == 0;
    if (!ok && command == "start") {
      std::ifstream in(dir_.string() + ".log");
      std::stringstream text;
      text << in.rdbuf();
      error_ = "pg_test_server.sh start failed: " + text.str();
    }
    return ok;
  }

  void read() {
    std::ifstream absent(dir_ / "absent");
    if (absent) std::getline(absent, absent_);
    std::ifstream uri(dir_ / "uri");
    if (uri) std::getline(uri, uri_);
  }

  std::filesystem::path dir_;
  bool owned_;
  std::string uri_;
  std::string absent_;
  std::string error_;
};

/// In a test: a fresh database of the shared server; skips (or fails, where PostgreSQL is
/// required) when there is no server to use. Returns "" after a skip or failure.
inline std::string pgDatabaseOrSkip(const std::string& stem) {
  PgServer& pg = PgServer::shared();
  if (!pg.unusable().empty()) {
    const char* required = std::getenv("SEMMAP_REQUIRE_POSTGRESQL");
    if (pg.absent() && (required == nullptr || std::string(required) != "1")) {
      return "";
    }
    ADD_FAILURE() << pg.unusable();
    return "";
  }
  return pg.freshDatabase(stem);
}

}  // namespace semmap::test

/// Skips the test, saying why, when PostgreSQL cannot be used; else sets `uri` to a fresh
/// database.
#define SEMMAP_PG_DATABASE_OR_SKIP(uri, stem)                                          \
  do {                                                                                 \
    uri = ::semmap::test::pgDatabaseOrSkip(stem);                                      \
    if (uri.empty()) {                                                                 \
      if (::testing::Test::HasFailure()) return;                                       \
      GTEST_SKIP() << "PostgreSQL: " << ::semmap::test::PgServer::shared().unusable(); \
    }                                                                                  \
  } while (0)
