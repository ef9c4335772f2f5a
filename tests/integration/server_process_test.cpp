// The real semmapd process over loopback: a recorded sequence posted, queried and exported;
// the answers unchanged across a restart; every acknowledged frame kept across kill -9.
#include <sqlite3.h>

#include <atomic>
#include <map>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include <octomap/ColorOcTree.h>

#include "server_fixture.h"

using namespace semmap;
using nlohmann::json;

namespace {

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

}  // namespace

TEST(Semmapd, MapsASequenceAndAnswersTheSameAfterARestart) {
  const auto dir = test::uniqueTempDir("semmapd-restart");
  const auto frames = test::syntheticFrames();
  const std::size_t half = frames.size() / 2;
  test::Daemon daemon(dir);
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

TEST(Semmapd, KeepsEveryAcknowledgedFrameThroughKill9) {
  const auto dir = test::uniqueTempDir("semmapd-kill9");
  const auto frames = test::syntheticFrames();
  test::Daemon daemon(dir);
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
  {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(daemon.dbPath().c_str(), &db), SQLITE_OK);
    sqlite3_stmt* st = nullptr;
    ASSERT_EQ(sqlite3_prepare_v2(db, "PRAGMA integrity_check", -1, &st, nullptr), SQLITE_OK);
    ASSERT_EQ(sqlite3_step(st), SQLITE_ROW);
    EXPECT_STREQ(reinterpret_cast<const char*>(sqlite3_column_text(st, 0)), "ok");
    sqlite3_finalize(st);
    sqlite3_close(db);
  }
  daemon.start();
  c = daemon.newClient();
  const json session = getJson(*c, "/v1/sessions/" + id);
  EXPECT_GE(session["frames"].get<std::uint32_t>(), acknowledged.back());
  std::set<std::uint32_t> logged;
  for (std::uint32_t after = 0;;) {
    const json page =
        getJson(*c, "/v1/sessions/" + id + "/frames?after=" + std::to_string(after) + "&limit=500");
    if (page["frames"].empty()) break;
    for (const auto& f : page["frames"]) logged.insert(f["sequence"].get<std::uint32_t>());
    after = page["frames"].back()["sequence"];
  }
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
