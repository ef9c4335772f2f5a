// semmapd behind the front it ships for exposed deployments (packaging/haproxy/semmap-front.cfg):
// the front owns the client sockets, so slow request heads, idle keep-alive connections, event
// streams and refused bodies held open together cost semmapd neither its request threads nor
// its memory. Needs HAProxy: skipped without it, failed without it when SEMMAP_REQUIRE_HAPROXY=1
// (CI, whose install-deps.sh installs it).
#include <signal.h>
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

#include "raw_http.h"
#include "server_fixture.h"

using namespace semmap;
using nlohmann::json;

namespace {

using test::Clock;
using test::connectTo;
using test::msSince;
using test::readHead;
using test::sendAll;

std::string haproxyPath() {
  for (const char* p : {"/usr/sbin/haproxy", "/usr/bin/haproxy", "/usr/local/sbin/haproxy"}) {
    if (::access(p, X_OK) == 0) return p;
  }
  return "";
}

// A port nothing listens on at the moment.
int freePort() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr);
  socklen_t len = sizeof addr;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  ::close(fd);
  return ntohs(addr.sin_port);
}

// The resident memory of a process, in MiB (VmRSS of /proc/PID/status).
double rssMiB(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("VmRSS:", 0) == 0) return std::atof(line.c_str() + 6) / 1024.0;
  }
  return -1.0;
}

// HAProxy with the shipped configuration, in front of semmapd on `backend_port`; stopped by PID.
class Front {
 public:
  Front(const std::filesystem::path& dir, int backend_port, int per_client) : dir_(dir) {
    port_ = freePort();
    pid_ = ::fork();
    if (pid_ == 0) {
      const std::string bind = "127.0.0.1:" + std::to_string(port_);
      const std::string backend = "127.0.0.1:" + std::to_string(backend_port);
      ::setenv("SEMMAP_FRONT_BIND", bind.c_str(), 1);
      ::setenv("SEMMAP_BACKEND", backend.c_str(), 1);
      ::setenv("SEMMAP_FRONT_PER_CLIENT", std::to_string(per_client).c_str(), 1);
      ::setenv("SEMMAP_FRONT_AS_CALLER", "1", 1);
      std::FILE* out = std::fopen((dir_ / "haproxy.log").c_str(), "a");
      if (out != nullptr) {
        ::dup2(::fileno(out), 1);
        ::dup2(::fileno(out), 2);
      }
      std::string exe = haproxyPath();
      std::string cfg = std::string(SEMMAP_SOURCE_DIR) + "/packaging/haproxy/semmap-front.cfg";
      std::string foreground = "-db";
      std::string file = "-f";
      char* argv[] = {exe.data(), foreground.data(), file.data(), cfg.data(), nullptr};
      ::execv(argv[0], argv);
      ::_exit(127);
    }
  }
  ~Front() { stop(); }

  /// Waits (at most 20 s) until /healthz answers through the front.
  bool ready() {
    const auto until = Clock::now() + std::chrono::seconds(20);
    while (Clock::now() < until) {
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return false;
      }
      httplib::Client c("127.0.0.1", port_);
      c.set_connection_timeout(1, 0);
      auto r = c.Get("/healthz");
      if (r && r->status == 200) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return false;
  }
  void stop() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGTERM);
    int status = 0;
    ::waitpid(pid_, &status, 0);
    pid_ = -1;
  }
  httplib::Client client() const {
    httplib::Client c("127.0.0.1", port_);
    c.set_connection_timeout(5, 0);
    c.set_read_timeout(60, 0);
    return c;
  }
  int port() const { return port_; }
  std::string log() const {
    std::ifstream in(dir_ / "haproxy.log");
    return std::string(std::istreambuf_iterator<char>(in), {});
  }

 private:
  std::filesystem::path dir_;
  int port_ = 0;
  pid_t pid_ = -1;
};

bool haproxyOrSkip() {
  if (!haproxyPath().empty()) return true;
  const char* required = std::getenv("SEMMAP_REQUIRE_HAPROXY");
  if (required != nullptr && std::string(required) == "1") {
    ADD_FAILURE() << "SEMMAP_REQUIRE_HAPROXY=1 but no haproxy binary (scripts/install-deps.sh "
                     "installs it)";
  }
  return false;
}

}  // namespace

// 200 sockets trickle their request heads, 200 idle keep-alive connections wait, 64 event
// streams are opened (semmapd's 32 served, the rest refused), and 4 chunked bodies and a
// gzip-encoded one are sent: meanwhile /healthz and a nearest query through the front answer
// within 100 ms, and semmapd's memory stays under 1 GB.
TEST(Front, HostileConnectionsCostSemmapdNothing) {
  if (!haproxyOrSkip()) GTEST_SKIP() << "no haproxy binary; scripts/install-deps.sh installs it";
  const auto dir = test::uniqueTempDir("semmap-front");
  test::Daemon semmapd(dir / "semmapd", {"--threads", "8", "--max-event-streams", "32"});
  semmapd.start();
  Front front(dir, semmapd.port(), 1000);
  ASSERT_TRUE(front.ready()) << front.log();
  auto c = front.client();
  auto created = c.Post("/v1/sessions", json{{"name", "watched"}}.dump(), "application/json");
  ASSERT_TRUE(created && created->status == 201);
  const std::string id = json::parse(created->body)["id"];

  // Slow heads: a request line, then a header line now and then, never the blank line.
  std::vector<int> slow, idle;
  for (int i = 0; i < 200; ++i) {
    const int fd = connectTo(front.port());
    ASSERT_GE(fd, 0);
    ASSERT_TRUE(sendAll(fd, "GET /healthz HTTP/1.1\r\nHost: x\r\n"));
    slow.push_back(fd);
  }
  // Idle keep-alives: one whole request answered, then nothing.
  for (int i = 0; i < 200; ++i) {
    const int fd = connectTo(front.port());
    ASSERT_GE(fd, 0);
    ASSERT_TRUE(sendAll(fd, "GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n"));
    ASSERT_NE(readHead(fd).find(" 200 "), std::string::npos);
    idle.push_back(fd);
  }
  std::atomic<bool> stop{false};
  std::thread trickle([&] {
    for (int round = 0; round < 60 && !stop; ++round) {
      for (int fd : slow) (void)sendAll(fd, "X-Trickle: " + std::to_string(round) + "\r\n");
      for (int k = 0; k < 10 && !stop; ++k)
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  });
  // Event streams through the front.
  std::atomic<int> open{0}, refused{0};
  std::vector<std::thread> viewers;
  const std::string events = "/v1/sessions/" + id + "/events";
  for (int i = 0; i < 64; ++i) {
    viewers.emplace_back([&] {
      httplib::Client v("127.0.0.1", front.port());
      v.set_read_timeout(30, 0);
      (void)v.Get(
          events.c_str(),
          [&](const httplib::Response& r) {
            if (r.status == 200) ++open;
            if (r.status == 503) ++refused;
            return r.status == 200;
          },
          [&](const char*, std::size_t) { return !stop; });
    });
  }
  const auto until = Clock::now() + std::chrono::seconds(20);
  while (open + refused < 64 && Clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_EQ(open.load(), 32);
  EXPECT_EQ(refused.load(), 32);
  // Bodies semmapd refuses unread: chunked (its length unknown) and compressed.
  std::vector<int> bodies;
  for (int i = 0; i < 4; ++i) {
    const int fd = connectTo(front.port());
    ASSERT_GE(fd, 0);
    ASSERT_TRUE(
        sendAll(fd,
                "POST /v1/sessions HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                "Transfer-Encoding: chunked\r\n\r\n100000\r\n" +
                    std::string(1 << 16, 'a')));
    bodies.push_back(fd);
  }
  {
    const int fd = connectTo(front.port());
    ASSERT_GE(fd, 0);
    ASSERT_TRUE(
        sendAll(fd,
                "POST /v1/sessions HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                "Content-Encoding: gzip\r\nContent-Length: 1048576\r\n\r\n" +
                    std::string(1 << 16, '\0')));
    bodies.push_back(fd);
  }
  // semmapd answers 415 at once and closes with the body unread; the front passes the 415 on,
  // unless the reset of that close reaches it first, when it closes the client's connection.
  // Either way nothing of the body is kept, and no answer is a success.
  int answered = 0;
  for (int fd : bodies) {
    const std::string head = readHead(fd);
    EXPECT_TRUE(head.empty() || head.find(" 415 ") != std::string::npos) << head;
    answered += head.empty() ? 0 : 1;
  }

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
    ASSERT_TRUE(health && near) << front.log();
    EXPECT_EQ(health->status, 200);
    EXPECT_EQ(near->status, 404);  // an empty map: no cup, but an answer
    fast += ms < 100.0 ? 1 : 0;
    if (ms >= 100.0) std::cout << "probe " << i << ": " << ms << " ms\n";
    worst_ms = std::max(worst_ms, ms);
  }
  // All but a scheduling hiccup of the shared 2-core machine within 100 ms, none near a second
  // (without the front the slow heads alone hold every probe for seconds).
  EXPECT_GE(fast, 18) << "worst " << worst_ms << " ms";
  EXPECT_LT(worst_ms, 1000.0);
  const double rss = rssMiB(semmapd.pid());
  EXPECT_GT(rss, 0.0);
  EXPECT_LT(rss, 1024.0);
  std::cout << "probes within 100 ms: " << fast << " of 20, worst " << worst_ms
            << " ms; semmapd RSS " << rss << " MiB; refused bodies answered 415: " << answered
            << " of " << bodies.size() << "\n";

  stop = true;
  trickle.join();
  for (int fd : slow) ::close(fd);
  for (int fd : idle) ::close(fd);
  for (int fd : bodies) ::close(fd);
  // A deleted session ends its streams, so that each viewer sees `stop` and closes.
  auto del = c.Delete(("/v1/sessions/" + id).c_str());
  EXPECT_TRUE(del && del->status == 204);
  for (std::thread& t : viewers) t.join();
  front.stop();
  semmapd.stop();
  std::filesystem::remove_all(dir);
}

// A head not complete within 5 s is answered 408 by the front and never reaches semmapd; a client
// address past its connection cap is refused at accept, and served again once it closes some.
TEST(Front, SlowHeadsTimeOutAndOneAddressIsCapped) {
  if (!haproxyOrSkip()) GTEST_SKIP() << "no haproxy binary; scripts/install-deps.sh installs it";
  const auto dir = test::uniqueTempDir("semmap-front-cap");
  test::Daemon semmapd(dir / "semmapd");
  semmapd.start();
  Front front(dir, semmapd.port(), 8);
  ASSERT_TRUE(front.ready()) << front.log();

  const int slow = connectTo(front.port());
  ASSERT_GE(slow, 0);
  ASSERT_TRUE(sendAll(slow, "GET /healthz HTTP/1.1\r\nHost: x\r\n"));
  timeval tv{12, 0};
  ::setsockopt(slow, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  const auto t0 = Clock::now();
  const std::string answer = readHead(slow);
  EXPECT_NE(answer.find(" 408 "), std::string::npos) << answer;
  EXPECT_GE(msSince(t0), 4000.0);
  ::close(slow);

  std::vector<int> held;
  for (int i = 0; i < 8; ++i) {
    // Answered once, so that the front has counted it before the next one comes.
    const int fd = connectTo(front.port());
    ASSERT_GE(fd, 0);
    ASSERT_TRUE(sendAll(fd, "GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n"));
    ASSERT_NE(readHead(fd).find(" 200 "), std::string::npos);
    held.push_back(fd);
  }
  // The ninth connection of this address is accepted by the kernel and closed by the front.
  const int ninth = connectTo(front.port());
  if (ninth >= 0) {
    (void)sendAll(ninth, "GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n");
    EXPECT_EQ(readHead(ninth).find(" 200 "), std::string::npos);
    ::close(ninth);
  }
  for (int fd : held) ::close(fd);
  // Once the address holds fewer, it is served again (the front counts closed ones at once).
  bool served = false;
  for (int i = 0; i < 50 && !served; ++i) {
    auto r = front.client().Get("/healthz");
    served = r && r->status == 200;
    if (!served) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_TRUE(served);
  front.stop();
  semmapd.stop();
  std::filesystem::remove_all(dir);
}
