// The leases of the PostgreSQL store (server/store/lease_store.h), with two store objects on one
// database standing for two replicas: claims, renewals, the release, and the fence that refuses
// a write of a replica whose session another one took.

#include <atomic>
#include <chrono>
#include <memory>
#include <string>
#include <thread>
#include <utility>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "app/session_settings.h"
#include "pg_test_server.h"
#include "semmap/proto/session.h"
#include "store/pg_store.h"

using namespace semmap;
using namespace semmap::server;

namespace {

class LeaseTest : public ::testing::Test {
 protected:
  void SetUp() override { SEMMAP_PG_DATABASE_OR_SKIP(uri_, "leases"); }

  // A replica's store: its own connections, its own claims.
  std::unique_ptr<SessionStore> replica(const std::string& id, double lease_s) {
    auto s = openPgStore(uri_, 2, ReplicaIdentity{id, "http://127.0.0.1:1/" + id, lease_s});
    EXPECT_TRUE(s.ok()) << s.error().message;
    if (!s.ok()) return nullptr;
    EXPECT_NE((*s)->leases(), nullptr);
    return std::move(*s);
  }

  static SessionRow session(const std::string& id) {
    SessionRow r;
    r.id = id;
    r.name = "name-" + id;
    r.created_s = 1700000000.0;
    proto::SessionSpec spec;
    EXPECT_TRUE(proto::fromJson(nlohmann::json{{"name", r.name}}, spec).ok());
    auto settings = settingsOf(spec);
    EXPECT_TRUE(settings.ok());
    if (settings.ok()) r.settings = *settings;
    return r;
  }

  static FrameRow frame(std::uint32_t sequence) {
    FrameRow f;
    f.sequence = sequence;
    f.stamp_s = 0.25 * sequence;
    f.received_s = 1700000000.0 + sequence;
    f.meta = nlohmann::json{{"stamp", f.stamp_s}}.dump();
    f.result = nlohmann::json{{"sequence", sequence}}.dump();
    return f;
  }

  // Commits frame `sequence` of session `id` with an empty map.
  static Status commit(SessionStore& store, const std::string& id, std::uint32_t sequence) {
    SemanticMap map;
    return store.commitFrame(id, frame(sequence), map, map.takeTouched(), {}, 1);
  }

  // Waits (at most 10 s) until every lease of the database has run out by its own clock.
  void waitForExpiry() const {
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (test::PgServer::queryInt(
               uri_, "SELECT count(*) FROM session_leases WHERE expires > now()") != 0 &&
           std::chrono::steady_clock::now() < until) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    ASSERT_EQ(
        test::PgServer::queryInt(uri_, "SELECT count(*) FROM session_leases WHERE expires > now()"),
        0);
  }

  std::int64_t framesOf(const std::string& id) const {
    return test::PgServer::queryInt(uri_,
                                    "SELECT count(*) FROM frames WHERE session = '" + id + "'");
  }

  std::string uri_;
};

TEST_F(LeaseTest, TheCreatorHoldsANewSessionAndOthersAreToldItsOwner) {
  auto a = replica("a", 30.0);
  auto b = replica("b", 30.0);
  ASSERT_TRUE(a && b);
  ASSERT_TRUE(a->createSession(session("s")).ok());
  EXPECT_TRUE(a->leases()->holds("s"));
  auto seen = b->leases()->claim("s");
  ASSERT_TRUE(seen.ok()) << seen.error().message;
  EXPECT_FALSE(seen->held);
  EXPECT_EQ(seen->owner, "a");
  EXPECT_EQ(seen->owner_url, "http://127.0.0.1:1/a");
  EXPECT_EQ(seen->epoch, 1);
  EXPECT_FALSE(b->leases()->holds("s"));
  // The owner writes; the other is refused and writes nothing.
  EXPECT_TRUE(commit(*a, "s", 1).ok());
  const Status refused = commit(*b, "s", 2);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().code, ErrorCode::kUnavailable);
  EXPECT_EQ(framesOf("s"), 1);
  auto unknown = b->leases()->claim("nosuch");
  ASSERT_FALSE(unknown.ok());
  EXPECT_EQ(unknown.error().code, ErrorCode::kNotFound);
}

TEST_F(LeaseTest, AnExpiredLeaseIsTakenOverAndTheOldOwnersWritesAreRefused) {
  auto a = replica("a", 0.3);
  auto b = replica("b", 30.0);
  ASSERT_TRUE(a && b);
  ASSERT_TRUE(a->createSession(session("s")).ok());
  ASSERT_TRUE(commit(*a, "s", 1).ok());
  // a stalls past its lease (no renewal), and b takes the session.
  waitForExpiry();
  auto taken = b->leases()->claim("s");
  ASSERT_TRUE(taken.ok()) << taken.error().message;
  EXPECT_TRUE(taken->held);
  EXPECT_EQ(taken->epoch, 2);
  ASSERT_TRUE(commit(*b, "s", 2).ok());
  // a wakes with a frame in flight: the epoch refuses it, and a lets the claim go.
  const Status zombie = commit(*a, "s", 3);
  ASSERT_FALSE(zombie.ok());
  EXPECT_EQ(zombie.error().code, ErrorCode::kUnavailable);
  EXPECT_NE(zombie.error().message.find("took it over"), std::string::npos)
      << zombie.error().message;
  EXPECT_FALSE(a->leases()->holds("s"));
  EXPECT_EQ(framesOf("s"), 2);
  EXPECT_EQ(test::PgServer::queryInt(uri_, "SELECT max(sequence) FROM frames"), 2);
  // Its renewal no longer holds the session either; b's does.
  auto renewed = a->leases()->renew();
  ASSERT_TRUE(renewed.ok());
  EXPECT_TRUE(renewed->held.empty());
  renewed = b->leases()->renew();
  ASSERT_TRUE(renewed.ok());
  ASSERT_EQ(renewed->held.size(), 1u);
  EXPECT_EQ(renewed->held.front(), std::make_pair(std::string("s"), std::int64_t{2}));
  // Every other write is fenced the same way.
  EXPECT_FALSE(a->putStatics("s", {}).ok());
  EXPECT_FALSE(a->putRegions("s", {}).ok());
  EXPECT_FALSE(a->putGrid("s", GridRow{"y", "i"}).ok());
  EXPECT_FALSE(a->deleteSession("s").ok());
  EXPECT_EQ(test::PgServer::queryInt(uri_, "SELECT count(*) FROM sessions"), 1);
}

TEST_F(LeaseTest, RenewalKeepsALeaseAliveAndReleaseEndsItAtOnce) {
  auto a = replica("a", 2.0);
  auto b = replica("b", 2.0);
  ASSERT_TRUE(a && b);
  ASSERT_TRUE(a->createSession(session("s")).ok());
  // Renewed four times over more than a lifetime: still a's.
  for (int i = 0; i < 4; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(700));
    auto renewed = a->leases()->renew();
    ASSERT_TRUE(renewed.ok()) << renewed.error().message;
    EXPECT_EQ(renewed->held.size(), 1u);
    EXPECT_TRUE(renewed->lost.empty());
  }
  auto seen = b->leases()->claim("s");
  ASSERT_TRUE(seen.ok());
  EXPECT_FALSE(seen->held);
  ASSERT_TRUE(a->leases()->heartbeat(1).ok());
  ASSERT_TRUE(b->leases()->heartbeat(0).ok());
  auto replicas = b->leases()->replicas();
  ASSERT_TRUE(replicas.ok());
  ASSERT_EQ(replicas->size(), 2u);
  EXPECT_EQ((*replicas)[0].id, "a");
  EXPECT_EQ((*replicas)[0].sessions, 1);
  EXPECT_TRUE((*replicas)[0].live);
  // A release hands the session over without waiting for the expiry, and a leaves the list.
  ASSERT_TRUE(a->leases()->releaseAll().ok());
  EXPECT_FALSE(a->leases()->holds("s"));
  auto taken = b->leases()->claim("s");
  ASSERT_TRUE(taken.ok());
  EXPECT_TRUE(taken->held);
  EXPECT_EQ(taken->epoch, 2);
  replicas = b->leases()->replicas();
  ASSERT_TRUE(replicas.ok());
  ASSERT_EQ(replicas->size(), 1u);
  EXPECT_EQ((*replicas)[0].id, "b");
  auto all = b->leases()->leases();
  ASSERT_TRUE(all.ok());
  ASSERT_EQ(all->size(), 1u);
  EXPECT_EQ((*all)[0].owner, "b");
  EXPECT_TRUE((*all)[0].live);
}

TEST_F(LeaseTest, ARenewalReportsALeaseTakenOverAsLost) {
  auto a = replica("a", 0.3);
  auto b = replica("b", 30.0);
  ASSERT_TRUE(a && b);
  ASSERT_TRUE(a->createSession(session("s")).ok());
  waitForExpiry();
  auto taken = b->leases()->claim("s");
  ASSERT_TRUE(taken.ok() && taken->held);
  auto renewed = a->leases()->renew();
  ASSERT_TRUE(renewed.ok()) << renewed.error().message;
  EXPECT_TRUE(renewed->held.empty());
  ASSERT_EQ(renewed->lost.size(), 1u);
  EXPECT_EQ(renewed->lost.front(), std::make_pair(std::string("s"), std::int64_t{1}));
  EXPECT_FALSE(a->leases()->holds("s"));
  // b's lease was not extended by a's renewal.
  EXPECT_EQ(test::PgServer::queryInt(uri_, "SELECT count(*) FROM session_leases WHERE owner = 'b'"),
            1);
}

TEST_F(LeaseTest, ATakeOverWaitsForAWriteInFlight) {
  // The fence holds the lease row shared until its commit: a claim during a commit waits, so the
  // new owner loads a store that has the write or refuses it, never half of it.
  auto a = replica("a", 0.3);
  ASSERT_TRUE(a);
  ASSERT_TRUE(a->createSession(session("s")).ok());
  waitForExpiry();
  // A transaction of the test's own holds the row as a commit of a's would.
  PGconn* c = PQconnectdb(uri_.c_str());
  ASSERT_EQ(PQstatus(c), CONNECTION_OK);
  PQclear(PQexec(c, "BEGIN"));
  PQclear(PQexec(c, "SELECT 1 FROM session_leases WHERE session = 's' FOR SHARE"));
  auto b = replica("b", 30.0);
  ASSERT_TRUE(b);
  std::atomic<bool> claimed{false};
  std::thread claimer([&] {
    auto taken = b->leases()->claim("s");
    EXPECT_TRUE(taken.ok() && taken->held);
    claimed = true;
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_FALSE(claimed.load());
  PQclear(PQexec(c, "COMMIT"));
  claimer.join();
  EXPECT_TRUE(claimed.load());
  PQfinish(c);
}

}  // namespace
