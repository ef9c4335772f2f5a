// A fleet of semmapd replicas on one PostgreSQL, behind the HAProxy configuration the project
// ships (packaging/haproxy/semmap-fleet.cfg): real processes on 127.0.0.1, each stopped by its
// PID. Sessions replayed through the balancer end as they do on one server; a replica killed
// mid-replay loses no acknowledged frame; a paused owner that wakes after a take-over writes
// nothing; a replica stopped with SIGTERM hands its sessions over at once. The tests run alone
// (RUN_SERIAL): they bound take-over times. Needs PostgreSQL and HAProxy (skipped without them,
// failed without them in CI).

#include "server_fixture.h"  // first: Eigen before httplib

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "haproxy_process.h"
#include "pg_test_server.h"
#include "store/open_store.h"

using namespace semmap;
using nlohmann::json;

namespace {

using Clock = std::chrono::steady_clock;

constexpr int kLeaseMs = 2000;
constexpr int kRenewMs = 400;

// A port no one listens on now (the kernel's pick, released at once).
int freePort() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof addr;
  int port = 0;
  if (fd >= 0 && ::bind(fd, reinterpret_cast<sockaddr*>(&addr), len) == 0 &&
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0) {
    port = ntohs(addr.sin_port);
  }
  if (fd >= 0) ::close(fd);
  return port;
}

double msSince(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

std::unique_ptr<httplib::Client> clientOf(int port) {
  auto c = std::make_unique<httplib::Client>("127.0.0.1", port);
  c->set_connection_timeout(2, 0);
  c->set_read_timeout(60, 0);
  return c;
}

json getJson(httplib::Client& c, const std::string& path) {
  auto r = c.Get(path.c_str());
  if (!r || r->status != 200) {
    ADD_FAILURE() << path << ": " << (r ? std::to_string(r->status) + " " + r->body : "no answer");
    return json();
  }
  return json::parse(r->body, nullptr, false);
}

std::string createSession(httplib::Client& c, const std::string& name) {
  auto r = c.Post("/v1/sessions", json{{"name", name}}.dump(), "application/json");
  EXPECT_TRUE(r && r->status == 201) << (r ? r->body : "no answer");
  return r && r->status == 201 ? json::parse(r->body)["id"].get<std::string>() : "";
}

// What a robot's client does with a frame: post it until the server takes it, waiting on 503s
// and refused connections, for at most `budget`. A 409 says an earlier attempt was stored and
// its answer lost: the frame is in the map. Returns the final status (0: no answer in time).
int postUntilTaken(int port, const std::string& id, const dataset::FrameMessage& m,
                   std::chrono::milliseconds budget = std::chrono::seconds(30)) {
  const auto until = Clock::now() + budget;
  int status = 0;
  while (Clock::now() < until) {
    auto c = clientOf(port);
    auto r = c->Post(("/v1/sessions/" + id + "/frames").c_str(), test::frameForm(m));
    status = r ? r->status : 0;
    if (status == 201 || status == 409) return status;
    if (status != 0 && status != 503) return status;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return status;
}

// `semmap args...` to its end (killed after 120 s): its exit code and standard output.
std::pair<int, std::string> runCli(const std::vector<std::string>& args,
                                   const std::filesystem::path& dir) {
  std::filesystem::create_directories(dir);
  const std::string out_path = (dir / "cli.out").string();
  std::vector<std::string> argv = {SEMMAP_CLI_PATH};
  argv.insert(argv.end(), args.begin(), args.end());
  std::vector<char*> c;
  for (auto& a : argv) c.push_back(a.data());
  c.push_back(nullptr);
  const int out = ::open(out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    ::dup2(out, 1);
    ::execv(c[0], c.data());
    ::_exit(127);
  }
  ::close(out);
  int status = 0;
  const auto until = Clock::now() + std::chrono::seconds(120);
  while (::waitpid(pid, &status, WNOHANG) == 0) {
    if (Clock::now() > until) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  std::ifstream in(out_path);
  const std::string text((std::istreambuf_iterator<char>(in)), {});
  return {WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status), text};
}

// What a client compares: the objects and the whole map, as JSON.
struct MapAnswer {
  json objects;
  std::string map;
};

MapAnswer answerOf(httplib::Client& c, const std::string& id) {
  MapAnswer a;
  a.objects = getJson(c, "/v1/sessions/" + id + "/objects");
  auto r = c.Get(("/v1/sessions/" + id + "/map?format=json").c_str());
  EXPECT_TRUE(r && r->status == 200);
  if (r) a.map = r->body;
  return a;
}

// The frames of the synthetic sequence, as one server fuses them: the reference of every test.
const MapAnswer& reference() {
  static const MapAnswer answer = [] {
    test::Daemon solo(test::uniqueTempDir("semmap-fleet-solo"));
    solo.start();
    auto c = solo.newClient();
    const std::string id = createSession(*c, "reference");
    for (const auto& m : test::syntheticFrames())
      EXPECT_EQ(postUntilTaken(solo.port(), id, m), 201);
    MapAnswer a = answerOf(*c, id);
    solo.stop();
    return a;
  }();
  return answer;
}

// Three replicas and the balancer, on a fresh database.
class Fleet : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!test::haproxyOrSkip()) GTEST_SKIP() << "no haproxy binary; install-deps.sh installs it";
    SEMMAP_PG_DATABASE_OR_SKIP(uri_, "fleet");
    dir_ = test::uniqueTempDir("semmap-fleet");
    for (int i = 0; i < 3; ++i) addReplica();
    for (auto& r : replicas_) {
      r->start();
      if (HasFatalFailure()) return;
    }
    std::vector<std::string> env = {"SEMMAP_FLEET_AS_CALLER=1"};
    for (std::size_t i = 0; i < replicas_.size(); ++i) {
      env.push_back("SEMMAP_REPLICA_" + std::to_string(i + 1) +
                    "=127.0.0.1:" + std::to_string(ports_[i]));
    }
    balancer_ = std::make_unique<test::Haproxy>(dir_ / "haproxy", "semmap-fleet.cfg", env,
                                                "SEMMAP_FLEET_BIND");
    ASSERT_TRUE(balancer_->ready()) << balancer_->log();
  }
  void TearDown() override {
    balancer_.reset();
    for (auto& r : replicas_) {
      if (r->pid() > 0) ::kill(r->pid(), SIGCONT);
    }
    replicas_.clear();
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }

  void addReplica() {
    const std::size_t i = replicas_.size();
    const int port = freePort();
    ports_.push_back(port);
    ids_.push_back("r" + std::to_string(i + 1));
    replicas_.push_back(std::make_unique<test::Daemon>(
        dir_ / ids_.back(),
        std::vector<std::string>{"--store", uri_, "--replica-id", ids_.back(), "--port",
                                 std::to_string(port), "--lease-ms", std::to_string(kLeaseMs),
                                 "--renew-ms", std::to_string(kRenewMs), "--max-sessions",
                                 std::to_string(maxSessions())}));
  }
  // Each replica's --max-sessions (0: no limit).
  virtual int maxSessions() const { return 0; }

  int lb() const { return balancer_->port(); }
  // Which replica (index) holds session `id` now, by the fleet's listing; -1 for none.
  int ownerOf(const std::string& id) {
    auto c = clientOf(lb());
    const json list = getJson(*c, "/v1/sessions");
    if (!list.is_object()) return -1;
    for (const json& s : list["sessions"]) {
      if (s["id"] != id || !s.contains("owner")) continue;
      for (std::size_t i = 0; i < ids_.size(); ++i) {
        if (ids_[i] == s["owner"]) return static_cast<int>(i);
      }
    }
    return -1;
  }
  std::int64_t sql(const std::string& query) const { return test::PgServer::queryInt(uri_, query); }
  // The store's own check, as copy-store and the service run it.
  std::string integrity() const {
    auto store = server::openStore(uri_, "", server::SyncMode::kFull);
    if (!store.ok()) return store.error().message;
    auto check = (*store)->integrityCheck();
    return check.ok() ? *check : check.error().message;
  }
  // The stamps of the session's frame log, in order of sequence, and whether the sequences are
  // 1, 2, ... without a gap.
  std::vector<double> loggedStamps(const std::string& id, bool& contiguous) {
    auto c = clientOf(lb());
    const json log = getJson(*c, "/v1/sessions/" + id + "/frames?limit=500");
    std::vector<double> stamps;
    contiguous = true;
    std::uint32_t expected = 1;
    for (const json& f : log["frames"]) {
      stamps.push_back(f["stamp"].get<double>());
      contiguous = contiguous && f["sequence"].get<std::uint32_t>() == expected++;
    }
    return stamps;
  }

  std::string uri_;
  std::filesystem::path dir_;
  std::vector<std::unique_ptr<test::Daemon>> replicas_;
  std::vector<int> ports_;
  std::vector<std::string> ids_;
  std::unique_ptr<test::Haproxy> balancer_;
};

double stampOf(const dataset::FrameMessage& m) { return json::parse(m.meta)["stamp"]; }

struct StreamEvent {
  std::uint64_t id = 0;
  std::string type;
  json data;
};

// The session's event stream at replica `port`, from `last_id` (none: from now), until `enough`
// holds for the events read or `timeout` passes.
std::vector<StreamEvent> readEvents(
    int port, const std::string& id, std::optional<std::uint64_t> last_id,
    const std::function<bool(const std::vector<StreamEvent>&)>& enough,
    std::chrono::seconds timeout) {
  std::vector<StreamEvent> events;
  std::string buffer;
  const auto until = Clock::now() + timeout;
  httplib::Headers headers;
  if (last_id) headers.emplace("Last-Event-ID", std::to_string(*last_id));
  auto c = clientOf(port);
  c->set_read_timeout(15, 0);
  c->Get(("/v1/sessions/" + id + "/events").c_str(), headers, [&](const char* data, std::size_t n) {
    buffer.append(data, n);
    for (std::size_t end; (end = buffer.find("\n\n")) != std::string::npos;) {
      const std::string block = buffer.substr(0, end);
      buffer.erase(0, end + 2);
      StreamEvent e;
      std::istringstream lines(block);
      for (std::string line; std::getline(lines, line);) {
        if (line.rfind("id: ", 0) == 0) e.id = std::stoull(line.substr(4));
        if (line.rfind("event: ", 0) == 0) e.type = line.substr(7);
        if (line.rfind("data: ", 0) == 0) e.data = json::parse(line.substr(6), nullptr, false);
      }
      if (!e.type.empty()) events.push_back(std::move(e));
    }
    return !enough(events) && Clock::now() < until;
  });
  return events;
}

bool hasFrame(const std::vector<StreamEvent>& events, std::uint32_t sequence) {
  return std::any_of(events.begin(), events.end(), [&](const StreamEvent& e) {
    return e.type == "frame" && e.data.value("sequence", 0u) == sequence;
  });
}

TEST_F(Fleet, FourSessionsReplayedAtOnceThroughTheBalancerEndAsOnOneServer) {
  const MapAnswer& expected = reference();
  const auto frames = test::syntheticFrames();
  std::vector<std::string> ids;
  {
    auto c = clientOf(lb());
    for (int s = 0; s < 4; ++s) ids.push_back(createSession(*c, "robot " + std::to_string(s)));
  }
  std::vector<std::thread> robots;
  std::atomic<int> taken{0};
  for (const std::string& id : ids) {
    robots.emplace_back([&, id] {
      for (const auto& m : frames) taken += postUntilTaken(lb(), id, m) == 201 ? 1 : 0;
    });
  }
  for (auto& t : robots) t.join();
  EXPECT_EQ(taken.load(), static_cast<int>(4 * frames.size()));
  auto c = clientOf(lb());
  std::set<int> owners;
  for (const std::string& id : ids) {
    const MapAnswer got = answerOf(*c, id);
    EXPECT_EQ(got.objects, expected.objects) << id;
    EXPECT_TRUE(got.map == expected.map) << id << ": the map differs from one server's";
    owners.insert(ownerOf(id));
  }
  EXPECT_EQ(owners.count(-1), 0u) << "every session has an owner";
  // The listing names every session once, with the same counts at every replica.
  for (int port : ports_) {
    auto direct = clientOf(port);
    const json list = getJson(*direct, "/v1/sessions");
    ASSERT_EQ(list["sessions"].size(), 4u);
    for (const json& s : list["sessions"]) EXPECT_EQ(s["frames"], frames.size());
  }
  EXPECT_EQ(integrity(), "ok");
}

TEST_F(Fleet, KillingTheOwnerMidReplayLosesNoAcknowledgedFrame) {
  const MapAnswer& expected = reference();
  const auto frames = test::syntheticFrames();
  std::string id;
  {
    auto c = clientOf(lb());
    id = createSession(*c, "killed");
  }
  // Three kills at random frames (the seed is printed, to replay a failure).
  const unsigned seed = std::random_device{}();
  std::mt19937 rng(seed);
  std::set<std::size_t> kills;
  while (kills.size() < 3) kills.insert(1 + rng() % (frames.size() - 2));
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::set<double> acknowledged;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    if (kills.count(i) > 0) {
      const int owner = ownerOf(id);
      ASSERT_GE(owner, 0);
      // Killed while frame i may be in flight: posted once, the kill some milliseconds later.
      int first = -1;
      std::thread robot([&] {
        auto c = clientOf(lb());
        auto r = c->Post(("/v1/sessions/" + id + "/frames").c_str(), test::frameForm(frames[i]));
        first = r ? r->status : 0;
      });
      std::this_thread::sleep_for(std::chrono::milliseconds(rng() % 80));
      replicas_[owner]->stop(SIGKILL);
      const auto killed = Clock::now();
      robot.join();
      // Not answered: sent again until taken; a 409 says the first attempt was stored.
      const int status = first == 201 ? 201 : postUntilTaken(lb(), id, frames[i]);
      ASSERT_TRUE(status == 201 || status == 409) << "frame " << i << " after the kill";
      std::cout << "frame " << i << ": first attempt " << first << ", taken (" << status << ") "
                << msSince(killed) << " ms after kill -9 of " << ids_[owner] << "\n";
      acknowledged.insert(stampOf(frames[i]));
      replicas_[owner]->start();  // back, under the same id, for the next kill
      continue;
    }
    const int status = postUntilTaken(lb(), id, frames[i]);
    ASSERT_TRUE(status == 201 || status == 409) << "frame " << i << ": " << status;
    acknowledged.insert(stampOf(frames[i]));
  }
  bool contiguous = false;
  const std::vector<double> logged = loggedStamps(id, contiguous);
  EXPECT_TRUE(contiguous) << "the frame log has a gap or a repeat";
  EXPECT_EQ(std::set<double>(logged.begin(), logged.end()), acknowledged);
  EXPECT_EQ(logged.size(), acknowledged.size()) << "a frame is in the log twice";
  auto c = clientOf(lb());
  const MapAnswer got = answerOf(*c, id);
  EXPECT_EQ(got.objects, expected.objects);
  EXPECT_TRUE(got.map == expected.map) << "the map differs from an uninterrupted one";
  EXPECT_EQ(sql("SELECT frames FROM sessions"), static_cast<std::int64_t>(frames.size()));
  EXPECT_GE(sql("SELECT epoch FROM session_leases"), 4) << "three take-overs after the creation";
  EXPECT_EQ(integrity(), "ok");
}

TEST_F(Fleet, APausedOwnerThatWakesAfterATakeOverWritesNothing) {
  const auto frames = test::syntheticFrames();
  ASSERT_GE(frames.size(), 10u);
  // Straight to r1, so that r1 holds the session.
  std::string id;
  {
    auto c = clientOf(ports_[0]);
    id = createSession(*c, "zombie");
  }
  for (std::size_t i = 0; i < 2; ++i) ASSERT_EQ(postUntilTaken(ports_[0], id, frames[i]), 201);
  // Frames in flight at r1 when it is paused.
  std::vector<int> zombie_status(3, -1);
  std::vector<std::thread> posters;
  for (std::size_t k = 0; k < 3; ++k) {
    posters.emplace_back([&, k] {
      auto c = clientOf(ports_[0]);
      c->set_read_timeout(60, 0);
      auto r = c->Post(("/v1/sessions/" + id + "/frames").c_str(), test::frameForm(frames[2 + k]));
      zombie_status[k] = r ? r->status : 0;
    });
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(40));
  ASSERT_EQ(::kill(replicas_[0]->pid(), SIGSTOP), 0);
  // Past its lease, by the database's clock (at most 15 s).
  const auto until = Clock::now() + std::chrono::seconds(15);
  while (sql("SELECT count(*) FROM session_leases WHERE expires > now()") != 0 &&
         Clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_EQ(sql("SELECT count(*) FROM session_leases WHERE expires > now()"), 0);
  const std::int64_t before_takeover = sql("SELECT frames FROM sessions");
  // r2 takes the session over and fuses.
  for (std::size_t i = 5; i < 8; ++i) ASSERT_EQ(postUntilTaken(ports_[1], id, frames[i]), 201);
  EXPECT_EQ(sql("SELECT (owner = 'r2')::int FROM session_leases"), 1);
  ASSERT_EQ(::kill(replicas_[0]->pid(), SIGCONT), 0);
  for (auto& t : posters) t.join();
  // Every frame r1 acknowledged was stored before the take-over; none after it is r1's.
  bool contiguous = false;
  const std::vector<double> logged = loggedStamps(id, contiguous);
  EXPECT_TRUE(contiguous);
  std::set<double> r1_frames = {stampOf(frames[0]), stampOf(frames[1])};
  int refused = 0;
  for (std::size_t k = 0; k < 3; ++k) {
    std::cout << "frame posted to the paused owner: " << zombie_status[k] << "\n";
    if (zombie_status[k] == 201) {
      r1_frames.insert(stampOf(frames[2 + k]));
    } else {
      ++refused;
      EXPECT_EQ(zombie_status[k], 503) << "a frame of the paused owner is refused with 503";
      EXPECT_EQ(std::count(logged.begin(), logged.end(), stampOf(frames[2 + k])), 0);
    }
  }
  ASSERT_EQ(logged.size(), r1_frames.size() + 3);
  for (std::size_t i = 0; i < logged.size(); ++i) {
    const bool from_r1 = r1_frames.count(logged[i]) > 0;
    EXPECT_EQ(from_r1, static_cast<std::int64_t>(i) < before_takeover)
        << "frame " << i + 1 << " of the log";
  }
  std::cout << refused << " of 3 frames in flight at the paused owner refused\n";
  // r1 serves the session no longer: asked directly, it forwards to r2.
  auto c = clientOf(ports_[0]);
  const json details = getJson(*c, "/v1/sessions/" + id);
  EXPECT_EQ(details.value("owner", ""), "r2");
  EXPECT_EQ(integrity(), "ok");
}

TEST_F(Fleet, SigtermHandsTheSessionsOverWithinASecond) {
  const auto frames = test::syntheticFrames();
  std::string id;
  {
    auto c = clientOf(lb());
    id = createSession(*c, "handed over");
  }
  for (std::size_t i = 0; i < 3; ++i) ASSERT_EQ(postUntilTaken(lb(), id, frames[i]), 201);
  const int owner = ownerOf(id);
  ASSERT_GE(owner, 0);
  const auto sent = Clock::now();
  ASSERT_EQ(::kill(replicas_[owner]->pid(), SIGTERM), 0);
  ASSERT_EQ(postUntilTaken(lb(), id, frames[3], std::chrono::seconds(10)), 201);
  const double ms = msSince(sent);
  std::cout << "next frame served " << ms << " ms after SIGTERM to " << ids_[owner] << "\n";
  EXPECT_LT(ms, 1000.0) << "the lease runs " << kLeaseMs << " ms: it was not waited for";
  EXPECT_EQ(replicas_[owner]->stop(SIGTERM), 0) << replicas_[owner]->logText();
  const int next = ownerOf(id);
  EXPECT_GE(next, 0);
  EXPECT_NE(next, owner);
  bool contiguous = false;
  EXPECT_EQ(loggedStamps(id, contiguous).size(), 4u);
  EXPECT_TRUE(contiguous);
}

TEST_F(Fleet, AnEventStreamIsForwardedAndResumesAtTheNextOwner) {
  const auto frames = test::syntheticFrames();
  std::string id;
  {
    auto c = clientOf(ports_[0]);
    id = createSession(*c, "watched");
  }
  for (std::size_t i = 0; i < 2; ++i) ASSERT_EQ(postUntilTaken(ports_[0], id, frames[i]), 201);
  // A viewer connected to r2, which forwards the stream of r1's session as it comes.
  std::thread robot([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    EXPECT_EQ(postUntilTaken(ports_[0], id, frames[2]), 201);
  });
  const auto seen = readEvents(
      ports_[1], id, std::nullopt, [](const auto& e) { return hasFrame(e, 3); },
      std::chrono::seconds(20));
  robot.join();
  ASSERT_TRUE(hasFrame(seen, 3)) << "frame 3's event did not come through r2";
  const std::uint64_t last = seen.back().id;
  // r1 stops; r3 takes the session with the next frame; the viewer resumes there from its id.
  ASSERT_EQ(replicas_[0]->stop(SIGTERM), 0);
  ASSERT_EQ(postUntilTaken(ports_[2], id, frames[3]), 201);
  const auto resumed = readEvents(
      ports_[2], id, last, [](const auto& e) { return hasFrame(e, 4); }, std::chrono::seconds(20));
  ASSERT_FALSE(resumed.empty());
  EXPECT_NE(resumed.front().type, "resync") << "nothing was missed: no resync";
  EXPECT_TRUE(hasFrame(resumed, 4));
  EXPECT_FALSE(hasFrame(resumed, 3)) << "frame 3's events are not sent twice";
  for (const StreamEvent& e : resumed) EXPECT_GT(e.id, last);
  // One from before frame 3 learns that it missed events.
  const auto stale = readEvents(
      ports_[2], id, seen.front().id - (1u << 20), [](const auto& e) { return !e.empty(); },
      std::chrono::seconds(20));
  ASSERT_FALSE(stale.empty());
  EXPECT_EQ(stale.front().type, "resync");
}

TEST_F(Fleet, AReplayResumedAfterATakeOverPostsNothingTwice) {
  const std::string recording = test::syntheticSequence().dir;
  const std::string server = "http://127.0.0.1:" + std::to_string(lb());
  const std::vector<std::string> replay = {"--server", server,    "replay", recording,
                                           "--name",   "resumed", "--json"};
  std::vector<std::string> first = replay;
  first.insert(first.end(), {"--limit", "6"});
  const auto [code1, out1] = runCli(first, dir_ / "cli1");
  ASSERT_EQ(code1, 0) << out1;
  const json j1 = json::parse(out1, nullptr, false);
  ASSERT_EQ(j1.value("posted", -1), 6) << out1;
  const std::string id = j1.value("session", "");
  ASSERT_FALSE(id.empty()) << out1;
  const int owner = ownerOf(id);
  ASSERT_GE(owner, 0);
  replicas_[owner]->stop(SIGKILL);
  std::vector<std::string> again = replay;
  again.push_back("--resume");
  const auto [code2, out2] = runCli(again, dir_ / "cli2");
  ASSERT_EQ(code2, 0) << out2;
  const json j2 = json::parse(out2, nullptr, false);
  const std::size_t total = test::syntheticFrames().size();
  EXPECT_EQ(j2.value("already_in_session", -1), 6);
  EXPECT_EQ(j2.value("posted", -1), static_cast<int>(total) - 6);
  bool contiguous = false;
  const std::vector<double> logged = loggedStamps(id, contiguous);
  EXPECT_EQ(logged.size(), total);
  EXPECT_EQ(std::set<double>(logged.begin(), logged.end()).size(), total);
  EXPECT_TRUE(contiguous);
  EXPECT_NE(ownerOf(id), owner);
}

// Replicas that hold one session each.
class SmallFleet : public Fleet {
 protected:
  int maxSessions() const override { return 1; }
};

TEST_F(SmallFleet, AFullReplicaSendsATakeOverToALessLoadedOne) {
  const auto frames = test::syntheticFrames();
  std::vector<std::string> ids;
  {
    // New sessions stay with their creator, full or not.
    auto c = clientOf(ports_[0]);
    for (int s = 0; s < 2; ++s) ids.push_back(createSession(*c, "placed " + std::to_string(s)));
  }
  for (const std::string& id : ids) ASSERT_EQ(postUntilTaken(ports_[0], id, frames[0]), 201);
  ASSERT_EQ(replicas_[0]->stop(SIGTERM), 0);
  // Both asked of r2: it takes the first, and, full, sends the second to r3.
  ASSERT_EQ(postUntilTaken(ports_[1], ids[0], frames[1]), 201);
  // r2's heartbeat says it is full before the second is asked for.
  std::this_thread::sleep_for(std::chrono::milliseconds(3 * kRenewMs));
  ASSERT_EQ(postUntilTaken(ports_[1], ids[1], frames[1]), 201);
  EXPECT_EQ(ownerOf(ids[0]), 1);
  EXPECT_EQ(ownerOf(ids[1]), 2);
}

}  // namespace
