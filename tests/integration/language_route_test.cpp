// Goals in words over HTTP: PUT/GET .../regions, GET .../query?q= and goal?q= on a session fused
// from the synthetic demo sequence. The grammar itself is tested on its own (the phrase table in
// tests/unit/language); here the routes must give the library's answer for the session's own
// objects and regions, say what failed in the documented error shape, and change nothing on bad
// input.
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "test_util.h"

#include "semmap/language/answer.h"
#include "semmap/language/region.h"
#include "server_fixture.h"

#include <httplib.h>
#include <nlohmann/json.hpp>

using namespace semmap;
using nlohmann::json;

namespace {

// The demo room split in two: the kitchen holds the oven, the chair and the suitcase; the
// living room the tv's right half, the cabinet and the picture frame.
const json kRegions = json::parse(R"({"regions": [
  {"name": "Kitchen", "polygon": [[-2.5, 0.0], [0.0, 0.0], [0.0, 3.0], [-2.5, 3.0]],
   "floor_z_m": 0.0, "ceiling_z_m": 2.5},
  {"name": "living  room", "polygon": [[0.0, 0.0], [2.5, 0.0], [2.5, 3.0], [0.0, 3.0]]}]})");

std::string encoded(const std::string& phrase) {
  std::string out;
  for (unsigned char ch : phrase) {
    if (std::isalnum(ch) != 0) {
      out += static_cast<char>(ch);
    } else {
      char buf[4];
      std::snprintf(buf, sizeof buf, "%%%02X", ch);
      out += buf;
    }
  }
  return out;
}

class LanguageRoutes : public ::testing::Test {
 protected:
  void SetUp() override {
    auto c = server_.client();
    auto r = c.Post("/v1/sessions", R"({"name": "words"})", "application/json");
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 201) << r->body;
    id_ = json::parse(r->body)["id"];
    for (const auto& f : test::syntheticFrames()) {
      auto p = c.Post(path("/frames").c_str(), test::frameForm(f));
      ASSERT_TRUE(p);
      ASSERT_EQ(p->status, 201) << p->body.substr(0, 300);
    }
  }

  std::string path(const std::string& rest = "") const { return "/v1/sessions/" + id_ + rest; }

  // Status and JSON body of a GET.
  std::pair<int, json> get(const std::string& rest) {
    auto c = server_.client();
    auto r = c.Get(path(rest).c_str());
    EXPECT_TRUE(r) << rest;
    if (!r) return {-1, json()};
    return {r->status, json::parse(r->body, nullptr, false)};
  }
  std::pair<int, json> putRegions(const std::string& body) {
    auto c = server_.client();
    auto r = c.Put(path("/regions").c_str(), body, "application/json");
    EXPECT_TRUE(r);
    if (!r) return {-1, json()};
    return {r->status, json::parse(r->body, nullptr, false)};
  }

  // The session's objects and regions as the library's types, read over the API.
  std::vector<SemanticObject> objects() {
    std::vector<SemanticObject> out;
    const json list = get("/objects").second;
    for (const json& o : list["objects"]) {
      SemanticObject so;
      so.id = o["id"];
      so.class_name = o["class"];
      for (int k = 0; k < 3; ++k) {
        so.centroid[k] = o["centroid"][k];
        so.box.min[k] = o["box"]["min"][k];
        so.box.max[k] = o["box"]["max"][k];
      }
      so.confidence = o["confidence"];
      so.voxels = o["voxels"];
      so.observations = o["observations"];
      so.first_seen = o["first_seen"];
      so.last_seen = o["last_seen"];
      out.push_back(so);
    }
    return out;
  }
  std::vector<Region> regions() {
    std::vector<Region> out;
    const json list = get("/regions").second;
    for (const json& r : list["regions"]) {
      Region g;
      g.name = r["name"];
      for (const json& v : r["polygon"]) g.polygon.emplace_back(v[0], v[1]);
      if (r.contains("floor_z_m")) g.floor_z_m = r["floor_z_m"].get<double>();
      if (r.contains("ceiling_z_m")) g.ceiling_z_m = r["ceiling_z_m"].get<double>();
      out.push_back(g);
    }
    return out;
  }

  test::InProcessServer server_;
  std::string id_;
};

TEST_F(LanguageRoutes, RegionsArePutListedAndInTheDetails) {
  auto [status, none] = get("/regions");
  ASSERT_EQ(status, 200);
  EXPECT_TRUE(none["regions"].empty());
  auto [put_status, put] = putRegions(kRegions.dump());
  ASSERT_EQ(put_status, 200) << put.dump();
  ASSERT_EQ(put["regions"].size(), 2u);
  // Names canonical; vertices and heights as given.
  EXPECT_EQ(put["regions"][0]["name"], "kitchen");
  EXPECT_EQ(put["regions"][1]["name"], "living room");
  EXPECT_EQ(put["regions"][0]["polygon"], kRegions["regions"][0]["polygon"]);
  EXPECT_EQ(put["regions"][0]["ceiling_z_m"], 2.5);
  EXPECT_FALSE(put["regions"][1].contains("floor_z_m"));
  EXPECT_EQ(get("/regions").second, put);
  EXPECT_EQ(get("").second["regions"], put["regions"]);

  // Bad regions: 400, and the regions stay as they were.
  const std::vector<std::string> bad = {
      R"({"regions": [{"name": "bow tie", "polygon": [[0,0],[1,1],[1,0],[0,1]]}]})",
      R"({"regions": [{"name": "a", "polygon": [[0,0],[1,0],[0,1]]},
                      {"name": " A ", "polygon": [[5,5],[6,5],[5,6]]}]})",
      R"({"regions": [{"name": "line", "polygon": [[0,0],[1,0]]}]})",
      R"({"regions": [{"name": "flat", "polygon": [[0,0],[1,0],[2,0]]}]})",
      R"({"regions": [{"name": "upside", "polygon": [[0,0],[1,0],[0,1]], "floor_z_m": 2,
                       "ceiling_z_m": 1}]})",
      R"({"regions": [{"name": "x", "polygon": [[0,"a"],[1,0],[0,1]]}]})",
      R"({"regions": [{"name": "x/y", "polygon": [[0,0],[1,0],[0,1]]}]})",
      R"({"regions": [{"polygon": [[0,0],[1,0],[0,1]]}]})",
      R"({"regions": {"name": "x"}})",
      R"([])",
      R"({"regions": )",
  };
  for (const std::string& body : bad) {
    auto [s, answer] = putRegions(body);
    EXPECT_EQ(s, 400) << body << " -> " << answer.dump();
    EXPECT_TRUE(answer.contains("error")) << answer.dump();
  }
  json many = {{"regions", json::array()}};
  for (int i = 0; i < 257; ++i) {
    many["regions"].push_back(
        {{"name", "r" + std::to_string(i)}, {"polygon", {{i, 0}, {i + 1, 0}, {i, 1}}}});
  }
  EXPECT_EQ(putRegions(many.dump()).first, 400);
  EXPECT_EQ(get("/regions").second, put);

  // An unknown session is a 404; an empty list removes every region.
  auto c = server_.client();
  auto unknown = c.Put("/v1/sessions/ffffffffffff/regions", kRegions.dump(), "application/json");
  ASSERT_TRUE(unknown);
  EXPECT_EQ(unknown->status, 404);
  EXPECT_EQ(putRegions(R"({"regions": []})").first, 200);
  EXPECT_TRUE(get("/regions").second["regions"].empty());
}

// Every phrase answers over HTTP what the library answers for the same objects, regions and
// viewpoint: the same objects in the same order, the same reading, count and ambiguity.
TEST_F(LanguageRoutes, PhrasesAnswerWhatTheLibraryAnswers) {
  ASSERT_EQ(putRegions(kRegions.dump()).first, 200);
  const auto objs = objects();
  const auto regs = regions();
  ASSERT_GE(objs.size(), 8u);
  const Eigen::Vector3d from(0.0, 0.0, 0.0);
  const std::vector<std::string> phrases = {
      "the oven",
      "the bottle",
      "all bottles",
      "how many bottles are in the kitchen",
      "how many chairs are in the living room",
      "the nearest bottle",
      "the second nearest bottle",
      "the largest object",
      "the bottle nearest to the cup",
      "the cup next to the bottle",
      "the chair in the kitchen",
      "a bottle between the cup and the box",
      "the tv left of the cabinet",
      "find the cabinet in the living room",
      "the smallest thing in the kitchen",
      "the picture frame",
      "televisions",
      "the oven near the chair in the kitchen",
      "the cup near the bottle in the living room",
  };
  std::size_t answered = 0;
  std::string refused;
  for (const std::string& phrase : phrases) {
    SCOPED_TRACE(phrase);
    auto [status, a] = get("/query?q=" + encoded(phrase) + "&from=0,0,0");
    const auto want = answerPhrase(phrase, objs, regs, Viewpoint::at(from));
    if (!want.ok()) {
      EXPECT_EQ(status, want.error().code == ErrorCode::kNotFound ? 404 : 400) << a.dump();
      EXPECT_EQ(a["error"]["message"], want.error().message);
      refused += "\n  " + phrase + ": " + want.error().message;
      continue;
    }
    ASSERT_EQ(status, 200) << a.dump();
    ++answered;
    EXPECT_EQ(a["phrase"], phrase);
    EXPECT_EQ(a["reading"], want->reading);
    EXPECT_EQ(a["count"], want->count);
    EXPECT_EQ(a["ambiguous"], want->ambiguous);
    EXPECT_EQ(a["rank_by"], want->rank_by);
    ASSERT_EQ(a["objects"].size(), want->objects.size());
    for (std::size_t i = 0; i < want->objects.size(); ++i) {
      EXPECT_EQ(a["objects"][i]["object"]["id"], want->objects[i].object.id);
      EXPECT_DOUBLE_EQ(a["objects"][i]["rank_value"].get<double>(), want->objects[i].rank_value);
    }
    EXPECT_EQ(a["parse"]["object"]["head_class"], want->parse.object.head_class);
  }
  // Most of the phrases denote something in this scene, so that the comparison is of answers.
  EXPECT_GE(answered, phrases.size() - 3) << "refused:" << refused;

  // What the scene holds, independent of the library: one oven, two bottles, "the" of two
  // bottles is ambiguous, and "how many" counts.
  auto [s1, oven] = get("/query?q=the%20oven&from=0,0,0");
  ASSERT_EQ(s1, 200);
  ASSERT_EQ(oven["objects"].size(), 1u);
  EXPECT_EQ(oven["objects"][0]["object"]["class"], "oven");
  EXPECT_FALSE(oven["ambiguous"]);
  auto [s2, bottles] = get("/query?q=the%20bottle&from=0,0,0");
  ASSERT_EQ(s2, 200);
  EXPECT_EQ(bottles["objects"].size(), 2u);
  EXPECT_TRUE(bottles["ambiguous"]);
  auto [s3, count] = get("/query?q=how%20many%20bottles&from=0,0,0");
  ASSERT_EQ(s3, 200);
  EXPECT_EQ(count["count"], 2);
  EXPECT_EQ(count["parse"]["object"]["determiner"], "how many");
  // Nested relations come back as structured JSON.
  auto [s4, nested] = get("/query?q=" + encoded("the cup near the bottle in the living room"));
  ASSERT_EQ(s4, 200) << nested.dump();
  const json& np = nested["parse"]["object"];
  EXPECT_EQ(np["head_class"], "cup");
  ASSERT_EQ(np["relations"].size(), 1u);
  EXPECT_EQ(np["relations"][0]["relation"], "near");
  EXPECT_EQ(np["relations"][0]["objects"][0]["head_class"], "bottle");
  EXPECT_EQ(np["relations"][0]["objects"][0]["relations"][0]["relation"], "in region");
  EXPECT_EQ(np["relations"][0]["objects"][0]["relations"][0]["region"], "living room");
  // Without from, the robot's last pose is the viewpoint.
  auto [s5, nearest] = get("/query?q=the%20nearest%20bottle");
  ASSERT_EQ(s5, 200) << nearest.dump();
  EXPECT_TRUE(nearest["objects"][0].contains("distance_m"));
}

TEST_F(LanguageRoutes, ErrorsSayWhatFailed) {
  ASSERT_EQ(putRegions(kRegions.dump()).first, 200);
  // A word not understood: 400 with the word, its position, its offset and suggestions.
  auto [s1, word] = get("/query?q=" + encoded("the xyzzy near the oven"));
  ASSERT_EQ(s1, 400) << word.dump();
  EXPECT_EQ(word["error"]["code"], "invalid_argument");
  EXPECT_EQ(word["error"]["phrase"]["word"], "xyzzy");
  EXPECT_EQ(word["error"]["phrase"]["position"], 1);
  EXPECT_EQ(word["error"]["phrase"]["offset"], 4);
  EXPECT_FALSE(word["error"]["phrase"]["suggestions"].empty());
  // A typo within one edit is read and reported.
  auto [s2, typo] = get("/query?q=" + encoded("the ovne"));
  ASSERT_EQ(s2, 200) << typo.dump();
  ASSERT_EQ(typo["parse"]["corrections"].size(), 1u);
  EXPECT_EQ(typo["parse"]["corrections"][0]["written"], "ovne");
  EXPECT_EQ(typo["parse"]["corrections"][0]["read_as"], "oven");
  // Nothing denoted: 404 with the part that found nothing.
  auto [s3, none] = get("/query?q=" + encoded("the cup on the oven"));
  ASSERT_EQ(s3, 404) << none.dump();
  EXPECT_EQ(none["error"]["code"], "not_found");
  EXPECT_FALSE(none["error"]["phrase"]["failed_part"].get<std::string>().empty()) << none.dump();
  // A corrected word that then finds nothing says how it was read.
  auto [s4, misread] = get("/query?q=" + encoded("the tabel"));
  ASSERT_EQ(s4, 404) << misread.dump();
  EXPECT_NE(misread["error"]["message"].get<std::string>().find(R"(read "tabel" as "table")"),
            std::string::npos)
      << misread.dump();
  // A missing phrase, a bad from, an unknown session, a phrase too long.
  EXPECT_EQ(get("/query").first, 400);
  EXPECT_FALSE(get("/query").second["error"].contains("phrase"));
  EXPECT_EQ(get("/query?q=the%20oven&from=1,2").first, 400);
  EXPECT_EQ(get("/query?q=the%20oven&from=nan,0,0").first, 400);
  EXPECT_EQ(get("/query?q=" + std::string(1025, 'a')).first, 400);
  // Longer than the HTTP layer takes: its 414, with a message that says what the limit is.
  auto [s5, too_long] = get("/query?q=" + std::string(9000, 'a'));
  ASSERT_EQ(s5, 414) << too_long.dump();
  EXPECT_EQ(too_long["error"]["code"], "invalid_argument");
  EXPECT_NE(too_long["error"]["message"].get<std::string>().find("longer than 8192 bytes"),
            std::string::npos)
      << too_long.dump();
  auto c = server_.client();
  auto unknown = c.Get("/v1/sessions/ffffffffffff/query?q=the%20oven");
  ASSERT_TRUE(unknown);
  EXPECT_EQ(unknown->status, 404);
  // The goal route: one of q, class and object; the phrase's errors.
  EXPECT_EQ(get("/goal?q=the%20oven&class=oven").first, 400);
  EXPECT_EQ(get("/goal?q=the%20xyzzy").first, 400);
  EXPECT_EQ(get("/goal?q=" + encoded("how many toothbrushes")).first, 404);
  EXPECT_EQ(get("/goal?q=" + encoded("go to the garage")).first, 400);
}

TEST_F(LanguageRoutes, GoalsForObjectsAndRegions) {
  ASSERT_EQ(putRegions(kRegions.dump()).first, 200);
  // An object's goal is the goal route's for that object.
  auto [s1, g] = get("/goal?q=" + encoded("go to the oven") + "&from=0,0,0");
  ASSERT_EQ(s1, 200) << g.dump();
  ASSERT_TRUE(g["object"].is_object());
  EXPECT_EQ(g["object"]["class"], "oven");
  EXPECT_TRUE(g["query"]["goal"]);
  EXPECT_EQ(g["query"]["parse"]["order"], "go to");
  auto [s2, by_id] = get("/goal?object=" + g["object"]["id"].dump() + "&from=0,0,0");
  ASSERT_EQ(s2, 200);
  EXPECT_EQ(g["goal"], by_id["goal"]);
  // A region's goal lies inside it and names no object.
  auto [s3, kitchen] = get("/goal?q=" + encoded("take me to the kitchen") + "&from=0,0,0");
  ASSERT_EQ(s3, 200) << kitchen.dump();
  EXPECT_TRUE(kitchen["object"].is_null());
  EXPECT_EQ(kitchen["region"]["name"], "kitchen");
  const auto regs = regions();
  const Eigen::Vector3d p(kitchen["goal"]["position"][0], kitchen["goal"]["position"][1], 0.0);
  EXPECT_TRUE(regionContains(regs[0], p)) << p.transpose();
  // With a grid, the region's goal is a reachable free cell inside it.
  const auto dir = test::uniqueTempDir("semmap-language-grid");
  ASSERT_TRUE(
      sim::writeSequence(dir.string(), sim::demoScene(), sim::demoTrajectory(1), {}, {}, 1).ok());
  auto c = server_.client();
  const std::string yaml = *dataset::readFile((dir / "grid.yaml").string());
  const std::string image = *dataset::readFile((dir / "grid.pgm").string());
  auto grid = c.Put(path("/grid").c_str(),
                    httplib::MultipartFormDataItems{{"yaml", yaml, "grid.yaml", ""},
                                                    {"image", image, "grid.pgm", ""}});
  ASSERT_TRUE(grid);
  ASSERT_EQ(grid->status, 200) << grid->body;
  auto [s4, gridded] = get("/goal?q=" + encoded("go to the living room") + "&from=0,-1,0");
  ASSERT_EQ(s4, 200) << gridded.dump();
  EXPECT_TRUE(gridded["checked_against_grid"]);
  const Eigen::Vector3d q(gridded["goal"]["position"][0], gridded["goal"]["position"][1], 0.0);
  EXPECT_TRUE(regionContains(regs[1], q)) << q.transpose();
  EXPECT_GT(gridded["goal"]["path_length_m"].get<double>(), 0.0);
  std::filesystem::remove_all(dir);
}

// A replay takes the regions along with the frames, transforms and grid.
TEST(LanguageReplay, AReplayedSessionHasTheRegions) {
  test::InProcessServer server;
  auto c = server.client();
  auto r =
      c.Post("/v1/sessions", R"({"name": "kept", "keep_raw_frames": true})", "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 201) << r->body;
  const std::string id = json::parse(r->body)["id"];
  const auto frames = test::syntheticFrames();
  for (std::size_t i = 0; i < 3; ++i) {
    auto p = c.Post(("/v1/sessions/" + id + "/frames").c_str(), test::frameForm(frames[i]));
    ASSERT_TRUE(p);
    ASSERT_EQ(p->status, 201) << p->body.substr(0, 300);
  }
  auto put =
      c.Put(("/v1/sessions/" + id + "/regions").c_str(), kRegions.dump(), "application/json");
  ASSERT_TRUE(put);
  ASSERT_EQ(put->status, 200) << put->body;
  auto replayed = c.Post(("/v1/sessions/" + id + "/replay").c_str(), R"({"name": "again"})",
                         "application/json");
  ASSERT_TRUE(replayed);
  ASSERT_EQ(replayed->status, 201) << replayed->body.substr(0, 300);
  const json details = json::parse(replayed->body);
  EXPECT_EQ(details["regions"], json::parse(put->body)["regions"]);
  EXPECT_EQ(details["replayed_frames"], 3);
}

}  // namespace
