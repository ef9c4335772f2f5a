// semmapd behind the front it ships for exposed deployments (packaging/haproxy/semmap-front.cfg):
// the front owns the client sockets, so slow request heads, idle keep-alive connections, event
// streams and refused bodies held open together cost semmapd neither its request threads nor
// its memory. Needs HAProxy: skipped without it, failed without it when SEMMAP_REQUIRE_HAPROXY=1
// (CI, whose install-deps.sh installs it). The tests run alone (RUN_SERIAL): they bound answer
// times.
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "server_fixture.h"  // first: Eigen before httplib

#include "haproxy_process.h"
#include "raw_http.h"

using namespace semmap;
using nlohmann::json;

namespace {

using test::Clock;
using test::connectTo;
using test::msSince;
using test::readHead;
using test::sendAll;

// The resident memory of a process, in MiB (VmRSS of /proc/PID/status).
double rssMiB(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("VmRSS:", 0) == 0) return std::atof(line.c_str() + 6) / 1024.0;
  }
  return -1.0;
}

// Whether the peer still holds the connection open (nothing to read, no end of stream).
bool stillOpen(int fd) {
  char c = 0;
  const ssize_t n = ::recv(fd, &c, 1, MSG_PEEK | MSG_DONTWAIT);
  return n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK);
}

// HAProxy with the shipped front configuration, in front of semmapd on `backend_port`.
test::Haproxy front(const std::filesystem::path& dir, int backend_port, int per_client,
                    int backend_maxconn) {
  return test::Haproxy(
      dir, "semmap-front.cfg",
      {"SEMMAP_BACKEND=127.0.0.1:" + std::to_string(backend_port),
       "SEMMAP_FRONT_PER_CLIENT=" + std::to_string(per_client),
       "SEMMAP_BACKEND_MAXCONN=" + std::to_string(backend_maxconn), "SEMMAP_FRONT_AS_CALLER=1"},
      "SEMMAP_FRONT_BIND");
}

// The hostile side of a test: its threads and sockets, stopped, joined and closed on scope exit
// whatever the test's assertions did.
struct Hostiles {
  std::atomic<bool> stop{false};
  std::vector<std::thread> threads;
  std::vector<int> fds;
  ~Hostiles() {
    stop = true;
    for (int fd : fds) ::shutdown(fd, SHUT_RDWR);
    for (std::thread& t : threads) t.join();
    for (int fd : fds) ::close(fd);
  }
};

}  // namespace

// Event streams (64 asked, semmapd's 32 served, the rest refused), 4 chunked bodies and a gzip
// one, 200 sockets trickling their request heads and 200 idle keep-alive connections: while all
// of them are open, /healthz and a nearest query through the front answer within 100 ms, and
// semmapd's memory stays under 1 GB.
TEST(Front, HostileConnectionsCostSemmapdNothing) {
  if (!test::haproxyOrSkip())
    GTEST_SKIP() << "no haproxy binary; scripts/install-deps.sh installs it";
  const auto dir = test::uniqueTempDir("semmap-front");
  test::Daemon semmapd(dir / "semmapd", {"--threads", "8", "--max-event-streams", "32"});
  semmapd.start();
  test::Haproxy front = ::front(dir, semmapd.port(), 1000, 8);
  ASSERT_TRUE(front.ready()) << front.log();
  auto c = front.client();
  auto created = c.Post("/v1/sessions", json{{"name", "watched"}}.dump(), "application/json");
  ASSERT_TRUE(created && created->status == 201);
  const std::string id = json::parse(created->body)["id"];
  {
    Hostiles h;
    // Event streams through the front; each viewer's read ends when `stop` is set (or its
    // socket is shut down).
    std::atomic<int> open{0}, refused{0};
    const std::string events = "/v1/sessions/" + id + "/events";
    for (int i = 0; i < 64; ++i) {
      h.threads.emplace_back([&] {
        httplib::Client v("127.0.0.1", front.port());
        v.set_read_timeout(30, 0);
        (void)v.Get(
            events.c_str(),
            [&](const httplib::Response& r) {
              if (r.status == 200) ++open;
              if (r.status == 503) ++refused;
              return r.status == 200;
            },
            [&](const char*, std::size_t) { return !h.stop; });
      });
    }
    const auto until = Clock::now() + std::chrono::seconds(20);
    while (open + refused < 64 && Clock::now() < until) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    EXPECT_EQ(open.load(), 32);
    EXPECT_EQ(refused.load(), 32);
    // Bodies semmapd refuses unread: chunked (its length unknown) and compressed. semmapd
    // answers 415 at once and closes with the body unread; the front passes the 415 on, unless
    // the reset of that close reaches it first, when it closes the client's connection. Either
    // way nothing of the body is kept, and no answer is a success.
    std::vector<int> bodies;
    for (int i = 0; i < 5; ++i) {
      const int fd = connectTo(front.port());
      if (fd < 0) continue;
      h.fds.push_back(fd);
      bodies.push_back(fd);
      const std::string head = i < 4 ? "Transfer-Encoding: chunked\r\n\r\n100000\r\n"
                                     : "Content-Encoding: gzip\r\nContent-Length: 1048576\r\n\r\n";
      (void)sendAll(
          fd, "POST /v1/sessions HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n" + head +
                  std::string(1 << 16, i < 4 ? 'a' : '\0'));
    }
    EXPECT_EQ(bodies.size(), 5u);
    int answered = 0;
    for (int fd : bodies) {
      const std::string answer = readHead(fd);
      EXPECT_TRUE(answer.empty() || answer.find(" 415 ") != std::string::npos) << answer;
      answered += answer.empty() ? 0 : 1;
    }

    // Slow heads and idle keep-alives last, so that all of them are open during the probes: the
    // front closes a head still incomplete after 5 s and an idle connection after 5 s.
    std::vector<int> slow, idle;
    for (int i = 0; i < 200; ++i) {
      const int fd = connectTo(front.port());
      if (fd < 0) break;
      h.fds.push_back(fd);
      slow.push_back(fd);
      (void)sendAll(fd, "GET /healthz HTTP/1.1\r\nHost: x\r\n");
    }
    for (int i = 0; i < 200; ++i) {
      const int fd = connectTo(front.port());
      if (fd < 0) break;
      h.fds.push_back(fd);
      idle.push_back(fd);
      (void)sendAll(fd, "GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n");
      EXPECT_NE(readHead(fd).find(" 200 "), std::string::npos);
    }
    EXPECT_EQ(slow.size(), 200u);
    EXPECT_EQ(idle.size(), 200u);
    h.threads.emplace_back([&] {
      for (int round = 0; round < 60 && !h.stop; ++round) {
        for (int fd : slow) (void)sendAll(fd, "X-Trickle: " + std::to_string(round) + "\r\n");
        for (int k = 0; k < 5 && !h.stop; ++k) {
          std::this_thread::sleep_for(std::chrono::milliseconds(50));
        }
      }
    });

    // The probes: each on a new connection, as a load balancer's health check would.
    int fast = 0;
    double worst_ms = 0.0;
    const std::string nearest = "/v1/sessions/" + id + "/nearest?class=cup&from=0,0,0";
    for (int i = 0; i < 20; ++i) {
      auto probe = front.client();
      const auto t0 = Clock::now();
      auto health = probe.Get("/healthz");
      auto near = probe.Get(nearest.c_str());
      const double ms = msSince(t0);
      EXPECT_TRUE(health && health->status == 200) << front.log();
      EXPECT_TRUE(near && near->status == 404);  // an empty map: no cup, but an answer
      fast += ms < 100.0 ? 1 : 0;
      worst_ms = std::max(worst_ms, ms);
    }
    const auto count_open = [](const std::vector<int>& fds) {
      return std::count_if(fds.begin(), fds.end(), stillOpen);
    };
    const auto slow_open = count_open(slow);
    const auto idle_open = count_open(idle);
    // The load was there all along: every slow head and idle connection still open.
    EXPECT_EQ(slow_open, 200);
    EXPECT_EQ(idle_open, 200);
    // All but a scheduling hiccup within 100 ms, none near a second (straight on semmapd the
    // slow heads alone hold every probe for seconds).
    EXPECT_GE(fast, 18) << "worst " << worst_ms << " ms";
    EXPECT_LT(worst_ms, 1000.0);
    const double rss = rssMiB(semmapd.pid());
    EXPECT_GT(rss, 0.0);
    EXPECT_LT(rss, 1024.0);
    std::cout << "probes within 100 ms: " << fast << " of 20, worst " << worst_ms
              << " ms; semmapd RSS " << rss << " MiB; still open after the probes: " << slow_open
              << " slow heads, " << idle_open
              << " idle keep-alives; refused bodies answered 415: " << answered << " of "
              << bodies.size() << "\n";
    // A deleted session ends its streams, so that each viewer sees `stop` and closes.
    h.stop = true;
    auto del = c.Delete(("/v1/sessions/" + id).c_str());
    EXPECT_TRUE(del && del->status == 204);
  }
  front.stop();
  semmapd.stop();
  std::filesystem::remove_all(dir);
}

// A head not complete within 5 s is answered 408 by the front and never reaches semmapd; a client
// address past its connection cap is refused at accept, and served again once it closes some.
TEST(Front, SlowHeadsTimeOutAndOneAddressIsCapped) {
  if (!test::haproxyOrSkip())
    GTEST_SKIP() << "no haproxy binary; scripts/install-deps.sh installs it";
  const auto dir = test::uniqueTempDir("semmap-front-cap");
  test::Daemon semmapd(dir / "semmapd");
  semmapd.start();
  test::Haproxy front = ::front(dir, semmapd.port(), 8, 16);
  ASSERT_TRUE(front.ready()) << front.log();

  const int slow = connectTo(front.port());
  ASSERT_GE(slow, 0);
  EXPECT_TRUE(sendAll(slow, "GET /healthz HTTP/1.1\r\nHost: x\r\n"));
  timeval tv{12, 0};
  ::setsockopt(slow, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  const auto t0 = Clock::now();
  const std::string answer = readHead(slow);
  EXPECT_NE(answer.find(" 408 "), std::string::npos) << answer;
  EXPECT_GE(msSince(t0), 4000.0);
  ::close(slow);

  Hostiles h;
  for (int i = 0; i < 8; ++i) {
    // Answered once, so that the front has counted it before the next one comes.
    const int fd = connectTo(front.port());
    ASSERT_GE(fd, 0);
    h.fds.push_back(fd);
    EXPECT_TRUE(sendAll(fd, "GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n"));
    ASSERT_NE(readHead(fd).find(" 200 "), std::string::npos);
  }
  // The ninth connection of this address is accepted by the kernel and closed by the front.
  const int ninth = connectTo(front.port());
  if (ninth >= 0) {
    (void)sendAll(ninth, "GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n");
    EXPECT_EQ(readHead(ninth).find(" 200 "), std::string::npos);
    ::close(ninth);
  }
  for (int fd : h.fds) ::close(fd);
  h.fds.clear();
  // Once the address holds fewer, it is served again (the front counts closed ones at once).
  bool served = false;
  for (int i = 0; i < 50 && !served; ++i) {
    auto r = front.client().Get("/healthz");
    served = r && r->status == 200;
    if (!served) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_TRUE(served);
  // With semmapd gone, the front answers for it: a 503 in semmapd's JSON error form, with
  // Retry-After.
  semmapd.stop();
  auto gone = front.client().Get("/v1/sessions");
  ASSERT_TRUE(gone);
  EXPECT_EQ(gone->status, 503);
  EXPECT_TRUE(gone->has_header("Retry-After"));
  EXPECT_TRUE(test::isApiError(gone->body)) << gone->body;
  front.stop();
  std::filesystem::remove_all(dir);
}
