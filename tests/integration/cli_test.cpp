// The `semmap` CLI against a real semmapd process: replays of recorded sequences checked against
// their ground truth, the queries, export and import, the errors and exit codes, and an
// interrupted replay resumed without posting any frame twice.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "semmap/dataset/tum_sequence.h"
#include "semmap/nav/occupancy_grid.h"
#include "semmap/nav/planner.h"
#include "semmap/sim/scene.h"
#include "server_fixture.h"
#include "test_util.h"

namespace semmap {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct CliRun {
  int code = -1;
  std::string out;
  std::string err;
};

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

/// Starts the CLI with `args`, stdout and stderr into files of `dir`; returns its pid.
pid_t spawnCli(const std::vector<std::string>& args, const fs::path& dir) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    std::vector<std::string> argv = {SEMMAP_CLI_PATH};
    argv.insert(argv.end(), args.begin(), args.end());
    std::vector<char*> c;
    for (auto& a : argv) c.push_back(a.data());
    c.push_back(nullptr);
    const int out = ::open((dir / "out").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int err = ::open((dir / "err").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(out, 1);
    ::dup2(err, 2);
    ::unsetenv("SEMMAP_SESSION");
    ::unsetenv("SEMMAP_TOKEN");
    ::execv(c[0], c.data());
    ::_exit(127);
  }
  return pid;
}

CliRun waitCli(pid_t pid, const fs::path& dir) {
  int status = 0;
  ::waitpid(pid, &status, 0);
  CliRun r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.out = slurp(dir / "out");
  r.err = slurp(dir / "err");
  return r;
}

class CliTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(test::uniqueTempDir("semmap-cli"));
    daemon_ = new test::Daemon(*dir_ / "server");
    daemon_->start();
    server_ = new std::string("http://127.0.0.1:" + std::to_string(daemon_->port()));
  }
  static void TearDownTestSuite() {
    delete daemon_;
    fs::remove_all(*dir_);
    delete dir_;
    delete server_;
  }

  /// Runs `semmap --server URL args...` to completion.
  CliRun cli(std::vector<std::string> args) {
    args.insert(args.begin(), {"--server", *server_});
    const fs::path d = test::uniqueTempDir("semmap-cli-run");
    fs::create_directories(d);
    CliRun r = waitCli(spawnCli(args, d), d);
    fs::remove_all(d);
    return r;
  }
  /// The same, expecting exit 0 and JSON on stdout.
  json cliJson(std::vector<std::string> args) {
    args.push_back("--json");
    const CliRun r = cli(args);
    EXPECT_EQ(r.code, 0) << r.err;
    const json j = json::parse(r.out, nullptr, false);
    EXPECT_FALSE(j.is_discarded()) << r.out;
    return j;
  }

  static fs::path* dir_;
  static test::Daemon* daemon_;
  static std::string* server_;
};

fs::path* CliTest::dir_ = nullptr;
test::Daemon* CliTest::daemon_ = nullptr;
std::string* CliTest::server_ = nullptr;

/// A synthetic sequence of the demo scene written into `dir`: frames x 320 x 240.
const fs::path& syntheticDir(int frames) {
  static std::map<int, fs::path> dirs;
  auto it = dirs.find(frames);
  if (it != dirs.end()) return it->second;
  struct Folders {
    std::vector<fs::path> paths;
    ~Folders() {
      for (const auto& p : paths) fs::remove_all(p);
    }
  };
  static Folders folders;
  const fs::path dir = test::uniqueTempDir("semmap-cli-seq");
  sim::RenderOptions r;
  r.intrinsics = PinholeIntrinsics{320, 240, 267.6, 269.6, 160.0, 123.8};
  const auto w = sim::writeSequence(dir.string(), sim::demoScene(), sim::demoTrajectory(frames), r,
                                    sim::MaskDegradation{}, 11);
  EXPECT_TRUE(w.ok()) << w.error().message;
  folders.paths.push_back(dir);
  return dirs.emplace(frames, dir).first->second;
}

Eigen::Vector3d boxCentre(const json& o) {
  Eigen::Vector3d c;
  for (int k = 0; k < 3; ++k) {
    c[k] = 0.5 * (o["box"]["min"][k].get<double>() + o["box"]["max"][k].get<double>());
  }
  return c;
}

struct Truth {
  std::string class_name;
  Eigen::Vector3d box_centre;
};

/// The scene's objects: classes from objects.json, box centres from truth_objects.txt.
std::vector<Truth> truthOf(const fs::path& dir) {
  const json objects = json::parse(slurp(dir / "objects.json"))["objects"];
  auto seq = dataset::openSequence(dir.string());
  EXPECT_TRUE(seq.ok());
  std::vector<Truth> truth;
  for (std::size_t k = 0; k < objects.size() && k < seq->gt_boxes.size(); ++k) {
    truth.push_back({objects[k]["class"], seq->gt_boxes[k].centre_W});
  }
  return truth;
}

TEST_F(CliTest, ReplaysASyntheticSequenceAndFindsEveryObjectWhereItIs) {
  const fs::path& seq = syntheticDir(24);
  const json replay = cliJson({"replay", seq.string(), "--name", "synthetic"});
  EXPECT_EQ(replay["posted"], 24);
  EXPECT_EQ(replay["failed"], 0);
  EXPECT_EQ(replay["interrupted"], false);
  const json objects = cliJson({"--session", "synthetic", "objects"})["objects"];
  const std::vector<Truth> truth = truthOf(seq);
  ASSERT_EQ(truth.size(), 10u);
  // Every true object has its own map object of its class, the nearest one by box centre.
  std::set<int> used;
  double worst = 0.0;
  for (const Truth& t : truth) {
    int best = -1;
    double best_d = 1e9;
    for (const json& o : objects) {
      if (o["class"] != t.class_name || used.count(o["id"].get<int>()) != 0) continue;
      const double d = (boxCentre(o) - t.box_centre).norm();
      if (d < best_d) {
        best_d = d;
        best = o["id"];
      }
    }
    ASSERT_GE(best, 0) << "no " << t.class_name << " in the map: " << objects.dump();
    used.insert(best);
    EXPECT_LT(best_d, 0.12) << t.class_name;
    worst = std::max(worst, best_d);
    std::cout << "  " << t.class_name << ": box centre " << best_d * 100 << " cm from the truth\n";
  }
  // And the map holds nothing else.
  EXPECT_EQ(objects.size(), truth.size()) << objects.dump();
  RecordProperty("worst_box_centre_error_cm", std::to_string(worst * 100));

  // The table form names every object too.
  const CliRun table = cli({"--session", "synthetic", "objects"});
  EXPECT_EQ(table.code, 0);
  for (const Truth& t : truth) EXPECT_NE(table.out.find(t.class_name), std::string::npos);
}

TEST_F(CliTest, NearestAndGoalGiveTheRightObjectAndAFreeReachablePose) {
  const fs::path& seq = syntheticDir(24);
  cliJson({"replay", seq.string(), "--name", "navigation"});
  const json grid = cliJson({"-s", "navigation", "grid", "set", (seq / "grid.yaml").string()});
  EXPECT_GT(grid["width"].get<int>(), 0);

  // Two bottles: from a point beside each, that one is the nearest.
  const std::vector<Truth> truth = truthOf(seq);
  for (const Truth& t : truth) {
    if (t.class_name != "bottle") continue;
    const Eigen::Vector3d from = t.box_centre + Eigen::Vector3d(0.0, -0.4, 0.0);
    const std::string from_arg = std::to_string(from.x()) + "," + std::to_string(from.y()) + ",0";
    const json n = cliJson({"-s", "navigation", "nearest", "bottle", "--from", from_arg});
    EXPECT_LT((boxCentre(n["object"]) - t.box_centre).norm(), 0.12) << n.dump();
    EXPECT_EQ(n["metric"], "path");
  }

  // The goal next to the oven: free on the floor plan, reachable from the start, facing it.
  const Eigen::Vector2d start(0.0, -1.0);
  const json g = cliJson({"-s", "navigation", "goal", "oven", "--from", "0,-1,0"});
  EXPECT_EQ(g["object"]["class"], "oven");
  EXPECT_TRUE(g["checked_against_grid"].get<bool>());
  auto plan = loadMapServer((seq / "grid.yaml").string());
  ASSERT_TRUE(plan.ok()) << plan.error().message;
  const GridPlanner planner(*plan, NavOptions{});
  const Eigen::Vector2d goal(g["goal"]["position"][0].get<double>(),
                             g["goal"]["position"][1].get<double>());
  const auto cell = plan->cellOf(goal);
  ASSERT_TRUE(cell.has_value());
  EXPECT_TRUE(planner.traversable(cell->x(), cell->y()));
  auto distances = planner.distancesFrom(start);
  ASSERT_TRUE(distances.ok()) << distances.error().message;
  const float d =
      (*distances)[static_cast<std::size_t>(cell->y()) * static_cast<std::size_t>(plan->width) +
                   static_cast<std::size_t>(cell->x())];
  EXPECT_TRUE(std::isfinite(d));
  EXPECT_NEAR(g["goal"]["path_length_m"].get<double>(), d, 0.05);
  const Eigen::Vector2d to_oven = boxCentre(g["object"]).head<2>() - goal;
  const double yaw = g["goal"]["yaw"];
  EXPECT_GT(to_oven.normalized().dot(Eigen::Vector2d(std::cos(yaw), std::sin(yaw))), 0.9);

  // The human-readable forms.
  const CliRun nearest = cli({"-s", "navigation", "nearest", "oven", "--from", "0,-1,0"});
  EXPECT_EQ(nearest.code, 0) << nearest.err;
  EXPECT_EQ(nearest.out.rfind("oven ", 0), 0u) << nearest.out;
  const CliRun goal_table = cli({"-s", "navigation", "goal", "oven"});
  EXPECT_EQ(goal_table.code, 0) << goal_table.err;
  EXPECT_NE(goal_table.out.find("next to oven"), std::string::npos) << goal_table.out;
}

TEST_F(CliTest, ExportThenImportGivesTheSameMap) {
  const fs::path& seq = syntheticDir(24);
  cliJson({"replay", seq.string(), "--name", "original", "--limit", "12"});
  const fs::path out = test::uniqueTempDir("semmap-cli-export");
  fs::create_directories(out);
  const std::string a = (out / "a.ot").string();
  const std::string b = (out / "b.ot").string();
  const json exported = cliJson({"-s", "original", "export", "--format", "ot", "-o", a});
  EXPECT_GT(exported["bytes"].get<std::size_t>(), 1000u);
  cliJson({"session", "create", "copy"});
  const json imported = cliJson({"-s", "copy", "import", a});
  // The same map: every exported cell with its class and probability (as OctoMap's float
  // log-odds carry it), whatever order the classes were met in.
  auto cells = [&](const std::string& session) {
    const std::string file = (out / (session + ".json")).string();
    cliJson({"-s", session, "export", "--format", "json", "-o", file});
    const json m = json::parse(slurp(file));
    std::map<std::array<double, 3>, std::pair<std::string, double>> by_centre;
    for (const json& v : m["voxels"]) {
      by_centre[{v[0].get<double>(), v[1].get<double>(), v[2].get<double>()}] = {
          m["classes"][v[3].get<std::size_t>()]["name"].get<std::string>(), v[4].get<double>()};
    }
    return by_centre;
  };
  const auto before = cells("original");
  const auto after = cells("copy");
  EXPECT_EQ(imported["cells"].get<std::size_t>(), before.size());
  ASSERT_EQ(before.size(), after.size());
  ASSERT_GT(before.size(), 1000u);
  std::size_t same = 0;
  for (const auto& [centre, cell] : before) {
    const auto it = after.find(centre);
    if (it != after.end() && it->second.first == cell.first &&
        std::abs(it->second.second - cell.second) < 1e-4) {
      ++same;
    }
  }
  EXPECT_EQ(same, before.size());
  // Exported again, the copy gives the same tree.
  cliJson({"-s", "copy", "export", "--format", "ot", "-o", b});
  EXPECT_EQ(slurp(a).size(), slurp(b).size());
  // The objects regrouped from the imported map are the original's: same classes and boxes.
  auto objects = [&](const std::string& session) {
    std::vector<std::string> list;
    const json answer = cliJson({"-s", session, "objects"});
    for (const json& o : answer["objects"]) {
      list.push_back(o["class"].get<std::string>() + " " + o["box"].dump());
    }
    std::sort(list.begin(), list.end());
    return list;
  };
  EXPECT_EQ(objects("original"), objects("copy"));
  // Other formats: JSON is parseable, PLY has its header.
  const std::string j = (out / "map.json").string();
  cliJson({"-s", "original", "export", "--format", "json", "-o", j});
  EXPECT_FALSE(json::parse(slurp(j), nullptr, false).is_discarded());
  const CliRun ply = cli({"-s", "original", "export", "--format", "ply", "-o", "-"});
  EXPECT_EQ(ply.code, 0);
  EXPECT_EQ(ply.out.rfind("ply\n", 0), 0u);
  fs::remove_all(out);
}

TEST_F(CliTest, SessionsAreCreatedListedShownAndDeleted) {
  const json created = cliJson({"session", "create", "lifecycle", "--voxel", "0.04"});
  const std::string id = created["id"];
  EXPECT_DOUBLE_EQ(created["spec"]["voxel_m"].get<double>(), 0.04);
  const CliRun list = cli({"session", "list"});
  EXPECT_EQ(list.code, 0);
  EXPECT_NE(list.out.find(id), std::string::npos);
  EXPECT_NE(list.out.find("lifecycle"), std::string::npos);
  EXPECT_EQ(cliJson({"session", "show", "lifecycle"})["id"], id);
  EXPECT_EQ(cli({"session", "delete", id}).code, 0);
  const CliRun gone = cli({"session", "show", id});
  EXPECT_EQ(gone.code, 4);
  EXPECT_NE(gone.err.find(id), std::string::npos) << gone.err;
  // A taken name is refused by the server (409).
  cliJson({"session", "create", "twice"});
  const CliRun twice = cli({"session", "create", "twice"});
  EXPECT_EQ(twice.code, 1);
  EXPECT_NE(twice.err.find("409"), std::string::npos) << twice.err;
}

TEST_F(CliTest, ErrorsAreClearAndExitNonZero) {
  // Server down.
  const fs::path d = test::uniqueTempDir("semmap-cli-errors");
  fs::create_directories(d);
  CliRun down = waitCli(spawnCli({"--server", "http://127.0.0.1:1", "session", "list"}, d), d);
  EXPECT_EQ(down.code, 3);
  EXPECT_NE(down.err.find("cannot reach http://127.0.0.1:1"), std::string::npos) << down.err;
  // Unknown session, command, option; missing arguments.
  const CliRun unknown = cli({"--session", "no-such-session", "objects"});
  EXPECT_EQ(unknown.code, 4);
  EXPECT_NE(unknown.err.find("no-such-session"), std::string::npos) << unknown.err;
  EXPECT_EQ(cli({"frobnicate"}).code, 2);
  EXPECT_EQ(cli({"objects", "--frobnicate"}).code, 2);
  EXPECT_EQ(cli({"nearest"}).code, 2);
  EXPECT_EQ(cli({"objects"}).code, 2);  // no session
  EXPECT_EQ(cli({"nearest", "oven", "--from", "1,2"}).code, 2);
  // A class the map does not hold.
  cliJson({"session", "create", "empty"});
  const CliRun none = cli({"-s", "empty", "nearest", "oven", "--from", "0,0,0"});
  EXPECT_EQ(none.code, 4);
  EXPECT_FALSE(none.err.empty());
  // Bad folder.
  const CliRun folder = cli({"replay", (d / "nothing-here").string()});
  EXPECT_EQ(folder.code, 5);
  EXPECT_NE(folder.err.find("is not a folder"), std::string::npos) << folder.err;
  const CliRun not_tum = cli({"replay", d.string()});
  EXPECT_EQ(not_tum.code, 5);
  EXPECT_NE(not_tum.err.find("cannot open"), std::string::npos) << not_tum.err;
  // Missing files: named, and nothing is created or posted.
  const fs::path broken = d / "broken";
  fs::copy(syntheticDir(24), broken, fs::copy_options::recursive);
  auto seq = dataset::openSequence(broken.string());
  ASSERT_TRUE(seq.ok());
  fs::remove(seq->frames[5].depth_path);
  const CliRun missing = cli({"replay", broken.string(), "--name", "broken"});
  EXPECT_EQ(missing.code, 5);
  EXPECT_NE(missing.err.find(fs::path(seq->frames[5].depth_path).filename().string()),
            std::string::npos)
      << missing.err;
  EXPECT_EQ(cli({"session", "show", "broken"}).code, 4);
  // --help everywhere, exit 0.
  for (const char* command : {"session", "replay", "objects", "nearest", "ask", "goal", "regions",
                              "export", "import", "grid", "health"}) {
    const CliRun help = cli({command, "--help"});
    EXPECT_EQ(help.code, 0) << command;
    EXPECT_EQ(help.out.rfind("usage: semmap", 0), 0u) << command << ": " << help.out;
  }
  EXPECT_EQ(cli({"--help"}).code, 0);
  fs::remove_all(d);
}

// regions set/list/clear, ask and goal in words: the tables name what the JSON answers, and a
// word the server does not know exits 1 with the closest known words.
TEST_F(CliTest, RegionsAskAndGoalInWords) {
  const fs::path& seq = syntheticDir(24);
  cliJson({"replay", seq.string(), "--name", "words"});
  const fs::path d = test::uniqueTempDir("semmap-cli-words");
  fs::create_directories(d);
  {
    std::ofstream out(d / "regions.json");
    out << R"([{"name": "Kitchen", "polygon": [[-2.5, 0], [0, 0], [0, 3], [-2.5, 3]]},
               {"name": "hall", "polygon": [[0, 0], [2.5, 0], [2.5, 3], [0, 3]],
                "floor_z_m": 0, "ceiling_z_m": 2.5}])";
  }
  const json put = cliJson({"-s", "words", "regions", "set", (d / "regions.json").string()});
  ASSERT_EQ(put["regions"].size(), 2u) << put.dump();
  EXPECT_EQ(put["regions"][0]["name"], "kitchen");
  const CliRun table = cli({"-s", "words", "regions"});
  EXPECT_EQ(table.code, 0) << table.err;
  EXPECT_NE(table.out.find("kitchen"), std::string::npos) << table.out;
  EXPECT_NE(table.out.find("2.50"), std::string::npos) << table.out;

  // ask: the words need no quotes; the table lists what the JSON answers.
  const json oven = cliJson({"-s", "words", "ask", "the", "oven", "in", "the", "kitchen"});
  ASSERT_EQ(oven["objects"].size(), 1u) << oven.dump();
  EXPECT_EQ(oven["objects"][0]["object"]["class"], "oven");
  const CliRun asked = cli({"-s", "words", "ask", "the bottle", "--from", "0,0,0"});
  EXPECT_EQ(asked.code, 0) << asked.err;
  EXPECT_NE(asked.out.find("reading: the bottle"), std::string::npos) << asked.out;
  EXPECT_NE(asked.out.find("ambiguous"), std::string::npos) << asked.out;
  const json count = cliJson({"-s", "words", "ask", "how many bottles"});
  EXPECT_EQ(count["count"], 2) << count.dump();
  EXPECT_EQ(cli({"-s", "words", "ask", "how many bottles"}).out.rfind("reading: ", 0), 0u);

  // goal: next to an object, or inside a region.
  const json g = cliJson({"-s", "words", "goal", "go to the oven", "--from", "0,-1,0"});
  EXPECT_EQ(g["object"]["class"], "oven") << g.dump();
  const CliRun region = cli({"-s", "words", "goal", "go to the kitchen", "--from", "0,-1,0"});
  EXPECT_EQ(region.code, 0) << region.err;
  EXPECT_NE(region.out.find("inside region kitchen"), std::string::npos) << region.out;

  // Errors: an unknown word (1, with suggestions), nothing denoted (4), bad command lines (2).
  const CliRun unknown = cli({"-s", "words", "ask", "the xyzzy"});
  EXPECT_EQ(unknown.code, 1) << unknown.err;
  EXPECT_NE(unknown.err.find("xyzzy"), std::string::npos) << unknown.err;
  EXPECT_NE(unknown.err.find("closest known words"), std::string::npos) << unknown.err;
  EXPECT_EQ(cli({"-s", "words", "ask", "the cup on the oven"}).code, 4);
  EXPECT_EQ(cli({"-s", "words", "ask"}).code, 2);
  EXPECT_EQ(cli({"-s", "words", "goal", "the oven", "--object", "3"}).code, 2);
  EXPECT_EQ(cli({"-s", "words", "regions", "set", (d / "missing.json").string()}).code, 5);
  EXPECT_EQ(cli({"-s", "words", "regions", "clear"}).code, 0);
  EXPECT_TRUE(cliJson({"-s", "words", "regions"})["regions"].empty());
  fs::remove_all(d);
}

// localize: a frame of the recording that the session was not built from is found within the
// issue's bounds, printed with its error against the recording's pose.
TEST_F(CliTest, LocalizeFindsARecordedFrameInTheMap) {
  const fs::path& seq = syntheticDir(24);
  cliJson({"replay", seq.string(), "--name", "located", "--limit", "12"});
  // One call: on the sanitized build a localization without a prior takes about a minute.
  const CliRun table =
      cli({"-s", "located", "--timeout", "600", "localize", seq.string(), "--frame", "18"});
  EXPECT_EQ(table.code, 0) << table.out << table.err;
  EXPECT_NE(table.out.find("base_footprint at"), std::string::npos) << table.out;
  const auto at = table.out.find("error against the recording's pose: ");
  ASSERT_NE(at, std::string::npos) << table.out;
  const double error_cm = std::stod(table.out.substr(at + 36));
  EXPECT_LE(error_cm, 5.0) << table.out;
  EXPECT_EQ(cli({"-s", "located", "localize", seq.string(), "--frame", "999"}).code, 5);
  EXPECT_EQ(cli({"-s", "located", "localize", seq.string()}).code, 2);
  // The map is unchanged: still the 12 frames replayed.
  EXPECT_EQ(cliJson({"session", "show", "located"})["frames"], 12);
}

TEST_F(CliTest, AnInterruptedReplayResumesWithoutPostingAnyFrameTwice) {
  const fs::path& seq = syntheticDir(48);
  const fs::path d = test::uniqueTempDir("semmap-cli-resume");
  fs::create_directories(d);
  const std::vector<std::string> args = {"--server", *server_,      "replay", seq.string(),
                                         "--name",   "interrupted", "--json"};
  const pid_t pid = spawnCli(args, d);
  // Ctrl-C once the server holds a few frames of it.
  auto c = daemon_->client();
  std::string id;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (std::chrono::steady_clock::now() < until) {
    const auto r = c.Get("/v1/sessions");
    if (r && r->status == 200) {
      const json list = json::parse(r->body);
      for (const json& s : list["sessions"]) {
        if (s["name"] == "interrupted" && s["frames"].get<int>() >= 5) id = s["id"];
      }
    }
    if (!id.empty()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  if (id.empty()) {
    ::kill(pid, SIGKILL);
    const CliRun r = waitCli(pid, d);
    FAIL() << "the replay posted no 5 frames: " << r.out << r.err;
  }
  ::kill(pid, SIGINT);
  const CliRun first = waitCli(pid, d);
  ASSERT_EQ(first.code, 130) << "the replay ended before the interrupt: " << first.out << first.err;
  EXPECT_NE(first.err.find("--resume"), std::string::npos) << first.err;
  const json j1 = json::parse(first.out);
  EXPECT_TRUE(j1["interrupted"].get<bool>());
  const int posted_first = j1["posted"];
  EXPECT_LT(posted_first, 48);

  // Without --resume the name is taken; with it, the rest is posted.
  EXPECT_EQ(
      waitCli(spawnCli({"--server", *server_, "replay", seq.string(), "--name", "interrupted"}, d),
              d)
          .code,
      1);
  std::vector<std::string> resume = args;
  resume.push_back("--resume");
  const CliRun second = waitCli(spawnCli(resume, d), d);
  ASSERT_EQ(second.code, 0) << second.err;
  const json j2 = json::parse(second.out);
  EXPECT_EQ(j2["posted"].get<int>() + posted_first, 48);
  EXPECT_EQ(j2["already_in_session"], posted_first);

  // The frame log: every frame once, in order.
  const auto log = c.Get("/v1/sessions/" + id + "/frames?limit=1000");
  ASSERT_TRUE(log);
  const json frames = json::parse(log->body)["frames"];
  ASSERT_EQ(frames.size(), 48u);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    EXPECT_NEAR(frames[i]["stamp"].get<double>(), static_cast<double>(i) / 30.0, 1e-9) << i;
  }
  // A third run has nothing left to post.
  const json j3 = json::parse(waitCli(spawnCli(resume, d), d).out);
  EXPECT_EQ(j3["posted"], 0);
  EXPECT_EQ(j3["already_in_session"], 48);
  fs::remove_all(d);
}

TEST_F(CliTest, ReplaysTheRecordedCabinetIntoOneCabinet) {
  SKIP_WITHOUT_CABINET();
  const json replay = cliJson({"replay", test::cabinetDir(), "--name", "cabinet"});
  EXPECT_GT(replay["posted"].get<int>(), 50);
  const json objects = cliJson({"-s", "cabinet", "objects"})["objects"];
  ASSERT_EQ(objects.size(), 1u) << objects.dump();
  EXPECT_EQ(objects[0]["class"], "cabinet");
  auto seq = dataset::openSequence(test::cabinetDir());
  ASSERT_TRUE(seq.ok());
  const double error = (boxCentre(objects[0]) - seq->gt_boxes.front().centre_W).norm();
  std::cout << "  cabinet box centre " << error * 100 << " cm from the truth\n";
  RecordProperty("cabinet_box_centre_error_cm", std::to_string(error * 100));
  EXPECT_LT(error, 0.05);
  const json nearest = cliJson({"-s", "cabinet", "nearest", "cabinet"});
  EXPECT_EQ(nearest["object"]["id"], objects[0]["id"]);
}

TEST_F(CliTest, ReplayNamesTheFormatAndRefusesOtherLayoutsBeforeCreatingAnything) {
  const CliRun tum = cli({"replay", syntheticDir(24).string(), "--name", "fmt", "--limit", "2"});
  EXPECT_EQ(tum.code, 0) << tum.err;
  EXPECT_NE(tum.err.find("tum recording (detected)"), std::string::npos) << tum.err;

  // The refusals come from the first pass: index files and empty images are enough.
  const fs::path d = test::uniqueTempDir("semmap-cli-formats");
  const fs::path bench = d / "rgbd_dataset_freiburg2_shifted";
  fs::create_directories(bench / "rgb");
  fs::create_directories(bench / "depth");
  std::ofstream(bench / "rgb.txt") << "1.000000 rgb/1.000000.png\n";
  std::ofstream(bench / "depth.txt") << "6.000000 depth/6.000000.png\n";
  std::ofstream(bench / "groundtruth.txt") << "1.0 0 0 1 0 0 0 1\n";
  const CliRun no_masks = cli({"replay", bench.string(), "--name", "bench"});
  EXPECT_EQ(no_masks.code, 5);
  EXPECT_NE(no_masks.err.find("--allow-empty"), std::string::npos) << no_masks.err;
  const CliRun never = cli({"replay", bench.string(), "--name", "bench", "--allow-empty"});
  EXPECT_EQ(never.code, 5);
  EXPECT_NE(never.err.find("no depth image of depth.txt"), std::string::npos) << never.err;
  EXPECT_EQ(cli({"session", "show", "bench"}).code, 4);

  const fs::path scene = d / "scene0000_00";
  for (const char* sub : {"color", "depth", "pose", "intrinsic"})
    fs::create_directories(scene / sub);
  for (const char* f : {"intrinsic_color.txt", "intrinsic_depth.txt"}) {
    std::ofstream(scene / "intrinsic" / f)
        << "577.6 0 318.9 0\n0 578.7 238.5 0\n0 0 1 0\n0 0 0 1\n";
  }
  std::ofstream(scene / "color" / "0.jpg") << "";
  std::ofstream(scene / "depth" / "0.png") << "";
  const CliRun no_pose = cli({"replay", scene.string(), "--allow-empty"});
  EXPECT_EQ(no_pose.code, 5);
  EXPECT_NE(no_pose.err.find("pose/0.txt"), std::string::npos) << no_pose.err;
  EXPECT_EQ(cli({"session", "show", "scene0000_00"}).code, 4);

  const CliRun usage = cli({"replay", scene.string(), "--format", "kitti"});
  EXPECT_EQ(usage.code, 2);
  EXPECT_NE(usage.err.find("unknown format"), std::string::npos) << usage.err;
  fs::remove_all(d);
}

}  // namespace
}  // namespace semmap
