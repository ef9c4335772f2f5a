// The real semmapd process over loopback: a recorded sequence posted, queried and exported;
// the answers unchanged across a restart; every acknowledged frame kept across kill -9; on
// either store (SQLite, PostgreSQL), and through a restart of PostgreSQL while frames come in.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <map>
#include <mutex>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include <octomap/ColorOcTree.h>

#include "pg_test_server.h"
#include "server_fixture.h"
#include "store/open_store.h"

using namespace semmap;
using nlohmann::json;

namespace {

// Two regions of the demo room.
const char* const kRegions = R"({"regions": [
  {"name": "kitchen", "polygon": [[-2.5, 0.0], [0.0, 0.0], [0.0, 3.0], [-2.5, 3.0]],
   "floor_z_m": 0.0, "ceiling_z_m": 2.5},
  {"name": "living room", "polygon": [[0.0, 0.0], [2.5, 0.0], [2.5, 3.0], [0.0, 3.0]]}]})";

json getJson(httplib::Client& c, const std::string& path) {
  auto r = c.Get(path.c_str());
  EXPECT_TRUE(r) << path;
  if (!r) return json();
  EXPECT_EQ(r->status, 200) << path << ": " << r->body.substr(0, 300);
  return json::parse(r->body, nullptr, false);
}

std::string createSession(httplib::Client& c, const json& spec) {
  auto r = c.Post("/v1/sessions", spec.dump(), "application/json");
  EXPECT_TRUE(r);
  if (!r) return "";
  EXPECT_EQ(r->status, 201) << r->body;
  return json::parse(r->body)["id"];
}

json postFrame(httplib::Client& c, const std::string& id, const dataset::FrameMessage& m) {
  auto r = c.Post(("/v1/sessions/" + id + "/frames").c_str(), test::frameForm(m));
  EXPECT_TRUE(r);
  if (!r) return json();
  EXPECT_EQ(r->status, 201) << r->body.substr(0, 300);
  return json::parse(r->body, nullptr, false);
}

// The answers a client would compare: the session's counters, its objects, a nearest query
// and the whole map.
struct Answers {
  json session;
  json objects;
  json nearest;
  std::string map_json;
};

Answers answers(httplib::Client& c, const std::string& id) {
  Answers a;
  a.session = getJson(c, "/v1/sessions/" + id);
  a.session.erase("classes");  // recomputed from the map; compared through map_json
  a.objects = getJson(c, "/v1/sessions/" + id + "/objects");
  a.nearest = getJson(c, "/v1/sessions/" + id + "/nearest?class=bottle&from=0,0,0");
  auto r = c.Get(("/v1/sessions/" + id + "/map?format=json").c_str());
  EXPECT_TRUE(r && r->status == 200);
  if (r) a.map_json = r->body;
  return a;
}

// The store semmapd keeps its sessions in: the default SQLite file of its data directory, or a
// fresh database of the tests' PostgreSQL server.
enum class Store { kSqlite, kPostgres };

void PrintTo(Store s, std::ostream* out) {
  *out << (s == Store::kSqlite ? "SQLite" : "PostgreSQL");
}

std::string storeName(const ::testing::TestParamInfo<Store>& info) {
  return info.param == Store::kSqlite ? "SQLite" : "PostgreSQL";
}

class SemmapdOnStore : public ::testing::TestWithParam<Store> {
 protected:
  void SetUp() override {
    if (GetParam() == Store::kPostgres) SEMMAP_PG_DATABASE_OR_SKIP(uri_, "semmapd");
  }
  bool postgres() const { return GetParam() == Store::kPostgres; }
  /// semmapd's options for the store.
  std::vector<std::string> storeArgs() const {
    return postgres() ? std::vector<std::string>{"--store", uri_} : std::vector<std::string>{};
  }
  /// The store's own consistency check, with semmapd stopped.
  std::string integrity(const test::Daemon& daemon) const {
    auto store = server::openStore(postgres() ? uri_ : "sqlite:" + daemon.dbPath(), "",
                                   server::SyncMode::kFull);
    if (!store.ok()) return store.error().message;
    auto check = (*store)->integrityCheck();
    return check.ok() ? *check : check.error().message;
  }

  std::string uri_;
};

INSTANTIATE_TEST_SUITE_P(Stores, SemmapdOnStore,
                         ::testing::Values(Store::kSqlite, Store::kPostgres), storeName);

// Every frame of the session's log: sequence -> stamp.
std::map<std::uint32_t, double> loggedFrames(httplib::Client& c, const std::string& id) {
  std::map<std::uint32_t, double> logged;
  for (std::uint32_t after = 0;;) {
    const json page =
        getJson(c, "/v1/sessions/" + id + "/frames?after=" + std::to_string(after) + "&limit=500");
    if (!page.is_object() || page["frames"].empty()) break;
    for (const auto& f : page["frames"]) {
      logged[f["sequence"].get<std::uint32_t>()] = f["stamp"].get<double>();
    }
    after = page["frames"].back()["sequence"];
  }
  return logged;
}

}  // namespace

TEST_P(SemmapdOnStore, MapsASequenceAndAnswersTheSameAfterARestart) {
  const auto dir = test::uniqueTempDir("semmapd-restart");
  const auto frames = test::syntheticFrames();
  const std::size_t half = frames.size() / 2;
  test::Daemon daemon(dir, storeArgs());
  daemon.start();
  auto c = daemon.newClient();
  const std::string a = createSession(*c, {{"name", "restarted"}});
  for (std::size_t i = 0; i < half; ++i) postFrame(*c, a, frames[i]);

  ASSERT_EQ(daemon.stop(SIGTERM), 0) << daemon.logText();
  daemon.start();
  c = daemon.newClient();
  for (std::size_t i = half; i < frames.size(); ++i) {
    const json r = postFrame(*c, a, frames[i]);
    EXPECT_EQ(r["sequence"], i + 1);
  }
  // A second session gets every frame without a restart: the restarted one must equal it.
  const std::string b = createSession(*c, {{"name", "straight"}});
  for (const auto& f : frames) postFrame(*c, b, f);

  const Answers before = answers(*c, a);
  const Answers straight = answers(*c, b);
  EXPECT_EQ(before.session["frames"], frames.size());
  EXPECT_EQ(before.objects["objects"], straight.objects["objects"]);
  EXPECT_EQ(before.map_json, straight.map_json);
  EXPECT_EQ(before.nearest, straight.nearest);

  // The demo scene's classes and counts come back as objects.
  std::map<std::string, int> want;
  for (const auto& o : sim::demoScene().objects) ++want[o.class_name];
  std::map<std::string, int> got;
  for (const auto& o : before.objects["objects"]) ++got[o["class"].get<std::string>()];
  EXPECT_EQ(got, want) << before.objects.dump();
  EXPECT_EQ(before.nearest["object"]["class"], "bottle");

  // The .ot export opens in OctoMap with one leaf per exported cell.
  auto ot = c->Get(("/v1/sessions/" + a + "/map?format=ot").c_str());
  ASSERT_TRUE(ot);
  ASSERT_EQ(ot->status, 200);
  std::istringstream in(ot->body);
  std::unique_ptr<octomap::AbstractOcTree> tree(octomap::AbstractOcTree::read(in));
  ASSERT_NE(tree, nullptr);
  auto* colour_tree = dynamic_cast<octomap::ColorOcTree*>(tree.get());
  ASSERT_NE(colour_tree, nullptr);
  EXPECT_DOUBLE_EQ(colour_tree->getResolution(), 0.05);
  EXPECT_EQ(std::to_string(colour_tree->getNumLeafNodes()), ot->get_header_value("X-Semmap-Cells"));

  // A restart changes none of the answers.
  ASSERT_EQ(daemon.stop(SIGTERM), 0);
  daemon.start();
  c = daemon.newClient();
  const Answers after = answers(*c, a);
  EXPECT_EQ(after.session, before.session);
  EXPECT_EQ(after.objects, before.objects);
  EXPECT_EQ(after.nearest, before.nearest);
  EXPECT_EQ(after.map_json, before.map_json);
  auto ot_again = c->Get(("/v1/sessions/" + a + "/map?format=ot").c_str());
  ASSERT_TRUE(ot_again);
  EXPECT_EQ(ot_again->body, ot->body);
  const json log = getJson(*c, "/v1/sessions/" + a + "/frames?limit=1000");
  EXPECT_EQ(log["frames"].size(), frames.size());
  std::filesystem::remove_all(dir);
}

TEST_P(SemmapdOnStore, KeepsEveryAcknowledgedFrameThroughKill9) {
  const auto dir = test::uniqueTempDir("semmapd-kill9");
  const auto frames = test::syntheticFrames();
  test::Daemon daemon(dir, storeArgs());
  daemon.start();
  auto c = daemon.newClient();
  const std::string id = createSession(*c, {{"name", "killed"}});

  // One client posts frames (the sequence again and again, with later stamps) until the server
  // dies; it notes every sequence number a 2xx answer gave it.
  std::vector<std::uint32_t> acknowledged;
  std::atomic<bool> done{false};
  std::thread poster([&] {
    auto pc = daemon.client();
    for (std::size_t n = 0; n < 10000; ++n) {
      dataset::FrameMessage m = frames[n % frames.size()];
      json meta = json::parse(m.meta);
      meta["stamp"] = 0.1 * static_cast<double>(n);
      m.meta = meta.dump();
      auto r = pc.Post(("/v1/sessions/" + id + "/frames").c_str(), test::frameForm(m));
      if (!r) break;  // the server is gone
      if (r->status == 201) acknowledged.push_back(json::parse(r->body)["sequence"]);
    }
    done = true;
  });
  std::mt19937 rng(std::random_device{}());
  std::this_thread::sleep_for(
      std::chrono::milliseconds(std::uniform_int_distribution<int>(1500, 3000)(rng)));
  EXPECT_EQ(daemon.stop(SIGKILL), 128 + SIGKILL);
  poster.join();
  ASSERT_GT(acknowledged.size(), 2u) << "too few frames before the kill to test anything";

  // The database is sound, then the server comes back with every acknowledged frame.
  EXPECT_EQ(integrity(daemon), "ok");
  daemon.start();
  c = daemon.newClient();
  const json session = getJson(*c, "/v1/sessions/" + id);
  EXPECT_GE(session["frames"].get<std::uint32_t>(), acknowledged.back());
  const std::map<std::uint32_t, double> logged = loggedFrames(*c, id);
  for (std::uint32_t s : acknowledged) EXPECT_TRUE(logged.count(s)) << "frame " << s << " lost";
  EXPECT_EQ(logged.size(), session["frames"].get<std::size_t>());
  EXPECT_GT(session["cells"].get<std::size_t>(), 0u);
  // The map goes on from where the disk left it (with a stamp after every posted one).
  dataset::FrameMessage later = frames[0];
  json later_meta = json::parse(later.meta);
  later_meta["stamp"] = 1e6;
  later.meta = later_meta.dump();
  const json next = postFrame(*c, id, later);
  EXPECT_EQ(next["sequence"], session["frames"].get<std::uint32_t>() + 1);
  std::filesystem::remove_all(dir);
}

// PostgreSQL restarted (pg_ctl restart -m fast) while a client posts frames: every frame answered
// 2xx is in the frame log afterwards, the frames refused meanwhile are 503s with Retry-After (never
// a 500), the service goes on by itself once PostgreSQL is back, and the map equals that of a
// session fed the logged frames without a restart. The server is this test's own: a restart of
// the shared one would break the other tests.
TEST(SemmapdOnPostgres, FramesDuringARestartOfPostgresAreKeptOrRefusedWith503) {
  std::string probe;
  SEMMAP_PG_DATABASE_OR_SKIP(probe, "probe");
  auto pg = test::PgServer::start();
  ASSERT_EQ(pg->unusable(), "");
  const std::string uri = pg->freshDatabase("restarted");
  const auto dir = test::uniqueTempDir("semmapd-pg-restart");
  const auto frames = test::syntheticFrames();
  test::Daemon daemon(dir, {"--store", uri});
  daemon.start();
  auto c = daemon.newClient();
  const std::string id = createSession(*c, {{"name", "through a restart"}});

  // The poster's record: each frame's stamp, and its answer's status (and sequence when 2xx).
  struct Posted {
    double stamp;
    int status;
    std::uint32_t sequence;
    bool retry_after;
  };
  std::mutex mutex;
  std::vector<Posted> posted;
  std::atomic<bool> stop{false};
  auto acknowledged = [&] {
    std::lock_guard lock(mutex);
    return std::count_if(posted.begin(), posted.end(),
                         [](const Posted& p) { return p.status == 201; });
  };
  std::thread poster([&] {
    auto pc = daemon.client();
    for (std::size_t n = 0; n < 2000 && !stop; ++n) {
      dataset::FrameMessage m = frames[n % frames.size()];
      json meta = json::parse(m.meta);
      const double stamp = 0.1 * static_cast<double>(n);
      meta["stamp"] = stamp;
      m.meta = meta.dump();
      auto r = pc.Post(("/v1/sessions/" + id + "/frames").c_str(), test::frameForm(m));
      Posted p{stamp, r ? r->status : -1, 0, r && r->has_header("Retry-After")};
      if (r && r->status == 201) p.sequence = json::parse(r->body)["sequence"];
      std::lock_guard lock(mutex);
      posted.push_back(p);
    }
  });
  auto waitFor = [&](std::ptrdiff_t n) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (acknowledged() < n && std::chrono::steady_clock::now() < until) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return acknowledged() >= n;
  };
  const bool before = waitFor(5);
  const bool restarted = before && pg->restartFast();
  const std::ptrdiff_t at_restart = acknowledged();
  const bool after = restarted && waitFor(at_restart + 5);
  stop = true;
  poster.join();
  ASSERT_TRUE(before) << "no frames before the restart; semmapd's log:\n" << daemon.logText();
  ASSERT_TRUE(restarted) << "pg_ctl restart failed";
  ASSERT_TRUE(after) << "semmapd did not go on after PostgreSQL came back; its log:\n"
                     << daemon.logText();

  std::set<std::uint32_t> acked;
  std::size_t refused = 0;
  for (const Posted& p : posted) {
    EXPECT_TRUE(p.status == 201 || p.status == 503) << "stamp " << p.stamp << ": " << p.status;
    if (p.status == 201) acked.insert(p.sequence);
    if (p.status == 503) {
      ++refused;
      EXPECT_TRUE(p.retry_after) << "a 503 without Retry-After";
    }
  }
  std::cout << "[          ] " << posted.size() << " frames posted, " << acked.size()
            << " acknowledged, " << refused << " refused with 503 during the restart\n";

  const std::map<std::uint32_t, double> logged = loggedFrames(*c, id);
  for (std::uint32_t s : acked) EXPECT_TRUE(logged.count(s)) << "frame " << s << " lost";
  // A frame whose commit reached the disk just before its connection broke is logged though it
  // was refused (the client's repeat of it gets 409): the log is what the map was made of.
  std::set<double> logged_stamps;
  for (const auto& [sequence, stamp] : logged) logged_stamps.insert(stamp);
  const std::string straight = createSession(*c, {{"name", "no restart"}});
  for (const Posted& p : posted) {
    if (!logged_stamps.count(p.stamp)) continue;
    dataset::FrameMessage m =
        frames[static_cast<std::size_t>(std::lround(p.stamp * 10.0)) % frames.size()];
    json meta = json::parse(m.meta);
    meta["stamp"] = p.stamp;
    m.meta = meta.dump();
    postFrame(*c, straight, m);
  }
  const Answers restarted_answers = answers(*c, id);
  const Answers straight_answers = answers(*c, straight);
  EXPECT_EQ(restarted_answers.session["frames"], logged.size());
  EXPECT_EQ(restarted_answers.map_json, straight_answers.map_json);
  EXPECT_EQ(restarted_answers.objects["objects"], straight_answers.objects["objects"]);
  EXPECT_EQ(restarted_answers.nearest, straight_answers.nearest);
  EXPECT_EQ(daemon.stop(SIGTERM), 0);
  std::filesystem::remove_all(dir);
}

// PostgreSQL gone: /healthz answers 503 saying the store is unreachable, a frame gets 503 with
// Retry-After, and /metrics counts the store's errors beside the commits' latency.
TEST(SemmapdOnPostgres, HealthzAndMetricsTellAnUnreachableStore) {
  std::string probe;
  SEMMAP_PG_DATABASE_OR_SKIP(probe, "probe");
  auto pg = test::PgServer::start();
  ASSERT_EQ(pg->unusable(), "");
  const auto dir = test::uniqueTempDir("semmapd-pg-gone");
  const auto frames = test::syntheticFrames();
  test::Daemon daemon(dir, {"--store", pg->freshDatabase("gone")});
  daemon.start();
  auto c = daemon.newClient();
  auto health = c->Get("/healthz");
  ASSERT_TRUE(health);
  EXPECT_EQ(health->status, 200);
  EXPECT_EQ(json::parse(health->body)["store"], "ok");
  const std::string id = createSession(*c, {{"name", "soon alone"}});
  postFrame(*c, id, frames[0]);

  pg.reset();  // stops the server
  health = c->Get("/healthz");
  ASSERT_TRUE(health);
  EXPECT_EQ(health->status, 503) << health->body;
  EXPECT_TRUE(health->has_header("Retry-After"));
  const json h = json::parse(health->body, nullptr, false);
  EXPECT_EQ(h["status"], "unavailable") << health->body;
  EXPECT_EQ(h["store"], "unreachable") << health->body;
  EXPECT_FALSE(h.value("error", "").empty()) << health->body;
  auto r = c->Post(("/v1/sessions/" + id + "/frames").c_str(), test::frameForm(frames[1]));
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 503) << r->body;
  EXPECT_TRUE(r->has_header("Retry-After"));

  auto metrics = c->Get("/metrics");
  ASSERT_TRUE(metrics);
  ASSERT_EQ(metrics->status, 200);
  auto value = [&](const std::string& series) {
    const std::size_t at = metrics->body.find("\n" + series + " ");
    return at == std::string::npos ? -1.0 : std::stod(metrics->body.substr(at + series.size() + 2));
  };
  EXPECT_GE(value("semmap_store_errors_total{op=\"commit_frame\"}"), 1.0) << metrics->body;
  EXPECT_GE(value("semmap_store_errors_total{op=\"ping\"}"), 1.0) << metrics->body;
  EXPECT_EQ(value("semmap_store_commit_seconds_count{result=\"ok\"}"), 1.0) << metrics->body;
  EXPECT_GE(value("semmap_store_commit_seconds_count{result=\"failed\"}"), 1.0) << metrics->body;
  EXPECT_EQ(daemon.stop(SIGTERM), 0);
  std::filesystem::remove_all(dir);
}

// semmapd copy-store moves every session from SQLite into PostgreSQL and back: the copy answers
// as the original did, with the same .ot bytes; run again it copies nothing; a session that
// differs in the target is refused, not overwritten.
TEST(SemmapdCopyStore, SqliteToPostgresToSqliteGivesTheSameAnswers) {
  std::string uri;
  SEMMAP_PG_DATABASE_OR_SKIP(uri, "copy");
  const auto dir = test::uniqueTempDir("semmapd-copy");
  const auto frames = test::syntheticFrames();
  test::Daemon original(dir / "original");
  original.start();
  auto c = original.newClient();
  const std::string a = createSession(*c, {{"name", "copied"}, {"keep_raw_frames", true}});
  const std::string b = createSession(*c, {{"name", "second"}});
  for (std::size_t i = 0; i < frames.size(); ++i) postFrame(*c, i % 2 ? a : b, frames[i]);
  auto regions = c->Put(("/v1/sessions/" + a + "/regions").c_str(), kRegions, "application/json");
  ASSERT_TRUE(regions && regions->status == 200);
  const Answers answers_a = answers(*c, a);
  const Answers answers_b = answers(*c, b);
  auto ot = c->Get(("/v1/sessions/" + a + "/map?format=ot").c_str());
  ASSERT_TRUE(ot && ot->status == 200);
  ASSERT_EQ(original.stop(SIGTERM), 0);

  // Runs semmapd copy-store; its exit status, and its output in `out`.
  auto copy = [&](const std::string& from, const std::string& to, std::string& out) {
    const std::string log = (dir / "copy.log").string();
    const std::string line = std::string("'") + SEMMAPD_PATH + "' copy-store --from '" + from +
                             "' --to '" + to + "' >'" + log + "' 2>&1";
    const int status = std::system(line.c_str());
    std::ifstream in(log);
    std::stringstream text;
    text << in.rdbuf();
    out = text.str();
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  };
  std::string out;
  const std::string source = "sqlite:" + original.dbPath();
  ASSERT_EQ(copy(source, uri, out), 0) << out;
  EXPECT_NE(out.find("\"sessions_copied\":2"), std::string::npos) << out;
  // Again: nothing to copy, both found equal.
  ASSERT_EQ(copy(source, uri, out), 0) << out;
  EXPECT_NE(out.find("\"sessions_same\":2"), std::string::npos) << out;
  EXPECT_NE(out.find("\"sessions_copied\":0"), std::string::npos) << out;

  std::filesystem::create_directories(dir / "back" / "db");
  test::Daemon back(dir / "back");
  ASSERT_EQ(copy(uri, "sqlite:" + back.dbPath(), out), 0) << out;
  test::Daemon on_postgres(dir / "on-postgres", {"--store", uri});
  for (test::Daemon* d : {&on_postgres, &back}) {
    d->start();
    auto dc = d->newClient();
    const Answers copied_a = answers(*dc, a);
    const Answers copied_b = answers(*dc, b);
    EXPECT_EQ(copied_a.session, answers_a.session);
    EXPECT_EQ(copied_a.session["regions"].size(), 2u);
    EXPECT_EQ(copied_a.objects, answers_a.objects);
    EXPECT_EQ(copied_a.nearest, answers_a.nearest);
    EXPECT_EQ(copied_a.map_json, answers_a.map_json);
    EXPECT_EQ(copied_b.session, answers_b.session);
    EXPECT_EQ(copied_b.map_json, answers_b.map_json);
    auto ot_copy = dc->Get(("/v1/sessions/" + a + "/map?format=ot").c_str());
    ASSERT_TRUE(ot_copy);
    EXPECT_TRUE(ot_copy->body == ot->body) << "the .ot bytes differ";
    const json log = getJson(*dc, "/v1/sessions/" + a + "/frames?limit=100");
    EXPECT_EQ(log["frames"].size(), answers_a.session["frames"].get<std::size_t>());
    for (const auto& f : log["frames"]) EXPECT_TRUE(f.value("raw", false)) << f.dump();
    ASSERT_EQ(d->stop(SIGTERM), 0);
  }

  // A target whose copy of a session differs (one frame's metadata) is not overwritten.
  ASSERT_EQ(test::PgServer::exec(
                uri, "UPDATE frames SET meta = '{}' WHERE session = '" + a + "' AND sequence = 1"),
            "");
  EXPECT_EQ(copy(source, uri, out), 1) << out;
  EXPECT_NE(out.find("differs in the frame log"), std::string::npos) << out;
  EXPECT_EQ(test::PgServer::queryInt(uri, "SELECT count(*) FROM frames WHERE meta = '{}'"), 1);
  std::filesystem::remove_all(dir);
}

// Regions survive a kill -9: the restarted server lists them and answers the same phrase.
TEST(Semmapd, RegionsSurviveAKill) {
  const auto dir = test::uniqueTempDir("semmapd-regions");
  const auto frames = test::syntheticFrames();
  test::Daemon daemon(dir);
  daemon.start();
  auto c = daemon.newClient();
  const std::string id = createSession(*c, {{"name", "regions"}});
  for (const auto& f : frames) postFrame(*c, id, f);
  auto put = c->Put(("/v1/sessions/" + id + "/regions").c_str(), kRegions, "application/json");
  ASSERT_TRUE(put);
  ASSERT_EQ(put->status, 200) << put->body;
  const std::string phrase = "/query?q=how%20many%20bottles%20are%20in%20the%20kitchen";
  const json before = getJson(*c, "/v1/sessions/" + id + phrase);
  ASSERT_GT(before["count"].get<int>(), 0) << before.dump();
  ASSERT_EQ(daemon.stop(SIGKILL), 128 + SIGKILL);
  daemon.start();
  c = daemon.newClient();
  EXPECT_EQ(getJson(*c, "/v1/sessions/" + id + "/regions"), json::parse(put->body));
  EXPECT_EQ(getJson(*c, "/v1/sessions/" + id + phrase), before);
  ASSERT_EQ(daemon.stop(SIGTERM), 0);
  std::filesystem::remove_all(dir);
}

TEST(Semmapd, StopsGracefullyOnSigterm) {
  const auto dir = test::uniqueTempDir("semmapd-sigterm");
  test::Daemon daemon(dir);
  daemon.start();
  EXPECT_EQ(daemon.stop(SIGTERM), 0);
  const std::string log = daemon.logText();
  EXPECT_NE(log.find("\"stopping\""), std::string::npos) << log;
  EXPECT_NE(log.find("\"stopped\""), std::string::npos) << log;
  std::filesystem::remove_all(dir);
}

TEST(Semmapd, MapsTheRecordedCabinetIntoOneCabinet) {
  SKIP_WITHOUT_CABINET();
  auto seq = dataset::openSequence(test::cabinetDir());
  ASSERT_TRUE(seq.ok()) << seq.error().message;
  ASSERT_FALSE(seq->gt_boxes.empty());
  const auto dir = test::uniqueTempDir("semmapd-cabinet");
  test::Daemon daemon(dir);
  daemon.start();
  auto c = daemon.newClient();
  const std::string id = createSession(*c, {{"name", "cabinet"}});
  std::size_t posted = 0;
  for (std::size_t i = 0; i < seq->frames.size(); ++i) {
    auto m = dataset::frameMessage(*seq, i, {}, 1.0 / 30.0);
    if (!m.ok()) continue;  // a frame without a ground-truth pose
    postFrame(*c, id, *m);
    ++posted;
  }
  EXPECT_GT(posted, 50u);
  const json objects = getJson(*c, "/v1/sessions/" + id + "/objects");
  ASSERT_EQ(objects["objects"].size(), 1u) << objects.dump();
  const json& cabinet = objects["objects"][0];
  EXPECT_EQ(cabinet["class"], "cabinet");
  const Eigen::Vector3d gt = seq->gt_boxes.front().centre_W;
  double error2 = 0.0;
  for (int k = 0; k < 3; ++k) {
    const double centre =
        0.5 * (cabinet["box"]["min"][k].get<double>() + cabinet["box"]["max"][k].get<double>());
    error2 += (centre - gt[k]) * (centre - gt[k]);
  }
  EXPECT_LT(std::sqrt(error2), 0.05) << cabinet.dump();
  EXPECT_EQ(getJson(*c, "/v1/sessions/" + id + "/nearest?class=cabinet")["object"]["id"],
            cabinet["id"]);
  std::filesystem::remove_all(dir);
}
