// Bad input over HTTP: every case gets its 4xx and a JSON error, and the session's map, objects,
// frame log and counters are exactly what they were before; on either store.
#include <functional>

#include "pg_test_server.h"
#include "semmap/nav/occupancy_grid.h"
#include "server_fixture.h"

using namespace semmap;
using nlohmann::json;

namespace {

constexpr const char* kToken = "test-token";

// A grey PGM image of w x h pixels: a valid image of another size than the frame's.
std::string pgm(int w, int h) {
  OccupancyGrid g;
  g.width = w;
  g.height = h;
  g.cells.assign(static_cast<std::size_t>(w) * h, CellState::kFree);
  return encodePgm(g);
}

std::string withMeta(const std::string& meta, const std::function<void(json&)>& edit) {
  json j = json::parse(meta);
  edit(j);
  return j.dump();
}

struct Case {
  std::string name;
  int status;
  std::function<httplib::Result(httplib::Client&)> send;
};

enum class Store { kSqlite, kPostgres };

void PrintTo(Store s, std::ostream* out) {
  *out << (s == Store::kSqlite ? "SQLite" : "PostgreSQL");
}

class BadInput : public ::testing::TestWithParam<Store> {};

std::string storeName(const ::testing::TestParamInfo<Store>& p) {
  return p.param == Store::kSqlite ? "SQLite" : "PostgreSQL";
}

INSTANTIATE_TEST_SUITE_P(Stores, BadInput, ::testing::Values(Store::kSqlite, Store::kPostgres),
                         storeName);

}  // namespace

TEST_P(BadInput, EveryCaseGetsA4xxAndChangesNothing) {
  server::HttpOptions http;
  http.token = kToken;
  http.max_body_bytes = 8u << 20;
  server::ServiceOptions service;
  if (GetParam() == Store::kPostgres) SEMMAP_PG_DATABASE_OR_SKIP(service.store, "bad_input");
  service.limits.max_instances = 16;
  service.limits.max_image_pixels = 320 * 240;
  test::InProcessServer server(http, service);
  auto c = server.client();
  c.set_bearer_token_auth(kToken);

  const dataset::Sequence& seq = test::syntheticSequence();
  auto first = dataset::frameMessage(seq, 0, {}, 0.1);
  auto second = dataset::frameMessage(seq, 1, {}, 0.1);
  ASSERT_TRUE(first.ok() && second.ok());
  auto r = c.Post("/v1/sessions", R"({"name": "kitchen"})", "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 201) << r->body;
  const std::string id = json::parse(r->body)["id"];
  const std::string frames = "/v1/sessions/" + id + "/frames";
  for (const auto* m : {&*first, &*second}) {
    r = c.Post(frames.c_str(), test::frameForm(*m));
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 201) << r->body;
  }

  // The bad frames carry a stamp the session does not hold, so that each fails for its own
  // reason, not as a repeat.
  dataset::FrameMessage fresh = *second;
  fresh.meta = withMeta(fresh.meta, [](json& j) { j["stamp"] = 0.25; });
  const auto form = test::frameForm(fresh);
  const std::string meta = fresh.meta;
  auto post = [&](const httplib::MultipartFormDataItems& items) {
    return [items, frames](httplib::Client& cl) { return cl.Post(frames.c_str(), items); };
  };
  auto postMeta = [&](const std::function<void(json&)>& edit) {
    const std::string m = withMeta(meta, edit);
    return post(test::withPart(form, "meta", &m));
  };
  auto part = [&](const std::string& name, const std::string& content) {
    return post(test::withPart(form, name, &content));
  };
  auto without = [&](const std::string& name) { return post(test::withPart(form, name, nullptr)); };
  auto identity = [](const std::string& parent, const std::string& child) {
    return json{{"parent", parent},
                {"child", child},
                {"translation", {0, 0, 0}},
                {"rotation", {0, 0, 0, 1}}};
  };
  const std::string truncated = second->depth.substr(0, second->depth.size() / 2);
  // JSON has no NaN; a number too large for a double is the nearest a client can send.
  std::string infinite = meta;
  {
    const std::size_t at = infinite.find("\"translation\":[") + 15;
    infinite.replace(at, infinite.find(',', at) - at, "1e999");
  }

  std::vector<Case> cases = {
      {"malformed meta JSON", 400, part("meta", "{\"stamp\": 1,")},
      {"meta missing", 400, without("meta")},
      {"meta not an object", 400, part("meta", "[1, 2]")},
      {"unknown meta field", 400, postMeta([](json& j) { j["stmp"] = 1; })},
      {"stamp missing", 400, postMeta([](json& j) { j.erase("stamp"); })},
      {"a stamp the session holds", 409, postMeta([](json& j) { j["stamp"] = 0.1; })},
      {"depth missing", 400, without("depth")},
      {"depth and cloud", 400, part("cloud", "VERSION .7\n")},
      {"depth not an image", 400, part("depth", "not a png")},
      {"truncated depth PNG", 400, part("depth", truncated)},
      {"truncated masks PNG", 400, part("masks", second->masks.substr(0, 100))},
      {"intrinsics of another size", 400,
       postMeta([](json& j) { j["intrinsics"]["width"] = 321; })},
      {"negative focal length", 400, postMeta([](json& j) { j["intrinsics"]["fx"] = -1.0; })},
      {"colour of another size", 400, part("color", pgm(200, 100))},
      {"depth_scale 0", 400, postMeta([](json& j) { j["depth_scale"] = 0; })},
      {"mask id not listed", 400, postMeta([](json& j) { j["instances"] = json::array(); })},
      {"instances without masks", 400, without("masks")},
      {"box of three numbers", 400, postMeta([](json& j) {
         j["instances"][0]["box"] = {1, 2, 3};
       })},
      {"box of zero width", 400, postMeta([](json& j) {
         j["instances"][0]["box"] = {10, 10, 0, 5};
       })},
      {"box of strings", 400, postMeta([](json& j) {
         j["instances"][0]["box"] = {"1", "2", "3", "4"};
       })},
      {"box-only instance whose id is in the masks part", 400, postMeta([](json& j) {
         j["instances"][0]["box"] = {10, 10, 20, 20};
       })},
      {"box outside the image", 400,
       [&](httplib::Client& cl) {
         const std::string m = withMeta(meta, [](json& j) {
           j["instances"] =
               json::array({{{"id", 1}, {"class", "cup"}, {"box", {400, 10, 20, 20}}}});
         });
         return cl.Post(frames.c_str(),
                        test::withPart(test::withPart(form, "masks", nullptr), "meta", &m));
       }},
      {"box and RLE on one instance", 400,
       [&](httplib::Client& cl) {
         const std::string m = withMeta(meta, [](json& j) {
           j["instances"] =
               json::array({{{"id", 1},
                             {"class", "cup"},
                             {"box", {10, 10, 20, 20}},
                             {"rle", {{"size", {240, 320}}, {"counts", {0, 76800}}}}}});
         });
         return cl.Post(frames.c_str(),
                        test::withPart(test::withPart(form, "masks", nullptr), "meta", &m));
       }},
      {"an instance with neither mask nor box beside a box-only one", 400,
       [&](httplib::Client& cl) {
         const std::string m = withMeta(meta, [](json& j) {
           j["instances"] = json::array({{{"id", 1}, {"class", "cup"}, {"box", {10, 10, 20, 20}}},
                                         {{"id", 2}, {"class", "cup"}}});
         });
         return cl.Post(frames.c_str(),
                        test::withPart(test::withPart(form, "masks", nullptr), "meta", &m));
       }},
      {"score above 1", 400, postMeta([](json& j) { j["instances"][0]["score"] = 1.5; })},
      {"duplicate instance ids", 400,
       postMeta([](json& j) { j["instances"].push_back(j["instances"][0]); })},
      {"too many instances", 413, postMeta([](json& j) {
         for (int i = 100; i < 120; ++i) j["instances"].push_back({{"id", i}, {"class", "cup"}});
       })},
      {"image beyond the pixel limit", 413, part("color", pgm(400, 300))},
      {"infinite translation", 400, part("meta", infinite)},
      {"NaN-free but non-unit quaternion", 400, postMeta([](json& j) {
         j["transforms"][0]["rotation"] = {0, 0, 0, 2};
       })},
      {"transform without rotation", 400,
       postMeta([](json& j) { j["transforms"][0].erase("rotation"); })},
      {"loop in the frame tree", 400, postMeta([&](json& j) {
         j["transforms"].push_back(identity("camera_optical_frame", "map"));
       })},
      {"no path from the sensor to the map", 400,
       postMeta([](json& j) { j["transforms"].erase(1); })},
      {"covariance not positive semi-definite", 400,
       postMeta([](json& j) { j["covariance"][0] = -0.01; })},
      {"asymmetric covariance", 400, postMeta([](json& j) { j["covariance"][1] = 0.5; })},
      {"covariance of 35 numbers", 400, postMeta([](json& j) { j["covariance"].erase(35); })},
      {"cloud that is not a PCD", 400,
       [&](httplib::Client& cl) {
         auto items = test::withPart(form, "depth", nullptr);
         const std::string junk = "# not a pcd\nFIELDS x";
         items = test::withPart(items, "cloud", &junk);
         return cl.Post(frames.c_str(), items);
       }},
      {"frame as JSON, not multipart", 415,
       [&](httplib::Client& cl) { return cl.Post(frames.c_str(), meta, "application/json"); }},
      {"unknown session", 404,
       [&](httplib::Client& cl) { return cl.Post("/v1/sessions/ffffffffffff/frames", form); }},
      {"oversized body", 413,
       [&](httplib::Client& cl) {
         return cl.Post(frames.c_str(), std::string(9u << 20, 'x'),
                        "multipart/form-data; boundary=x");
       }},
      {"no token", 401,
       [&](httplib::Client&) {
         httplib::Client bare = server.client();
         return bare.Post(frames.c_str(), form);
       }},
      {"wrong token", 401,
       [&](httplib::Client&) {
         httplib::Client wrong = server.client();
         wrong.set_bearer_token_auth("guess");
         return wrong.Get(("/v1/sessions/" + id).c_str());
       }},
      {"session spec malformed", 400,
       [](httplib::Client& cl) {
         return cl.Post("/v1/sessions", "{\"name\":", "application/json");
       }},
      {"session spec with unknown field", 400,
       [](httplib::Client& cl) {
         return cl.Post("/v1/sessions", R"({"name": "x", "voxel": 0.05})", "application/json");
       }},
      {"session naming a 2D segmenter the server does not have", 400,
       [](httplib::Client& cl) {
         return cl.Post("/v1/sessions", R"({"name": "x", "segmenter_2d": "yolo"})",
                        "application/json");
       }},
      {"session with a segmenter_2d that is no name", 400,
       [](httplib::Client& cl) {
         return cl.Post("/v1/sessions", R"({"name": "x", "segmenter_2d": 3})", "application/json");
       }},
      {"session name taken", 409,
       [](httplib::Client& cl) {
         return cl.Post("/v1/sessions", R"({"name": "kitchen"})", "application/json");
       }},
      {"session with K = 1", 400,
       [](httplib::Client& cl) {
         return cl.Post("/v1/sessions", R"({"name": "y", "fusion": {"k": 1.0}})",
                        "application/json");
       }},
      {"static transforms forming a loop", 400,
       [&](httplib::Client& cl) {
         const json body = {
             {"transforms",
              {identity("base_footprint", "base_link"), identity("base_link", "base_footprint")}}};
         return cl.Put(("/v1/sessions/" + id + "/transforms").c_str(), body.dump(),
                       "application/json");
       }},
      {"grid YAML malformed", 400,
       [&](httplib::Client& cl) {
         const httplib::MultipartFormDataItems items = {{"yaml", "resolution: [", "", ""},
                                                        {"image", pgm(10, 10), "g.pgm", ""}};
         return cl.Put(("/v1/sessions/" + id + "/grid").c_str(), items);
       }},
      {"map import of garbage", 400,
       [&](httplib::Client& cl) {
         return cl.Put(("/v1/sessions/" + id + "/map").c_str(), "# Octomap OcTree file\n???",
                       "application/octet-stream");
       }},
      {"nearest without a class", 400,
       [&](httplib::Client& cl) { return cl.Get(("/v1/sessions/" + id + "/nearest").c_str()); }},
      {"nearest from a malformed point", 400,
       [&](httplib::Client& cl) {
         return cl.Get(("/v1/sessions/" + id + "/nearest?class=cup&from=1,2").c_str());
       }},
      {"meta nested 100000 levels deep", 400,
       part("meta", "{\"stamp\": 0, \"instances\": " + std::string(100000, '[') +
                        std::string(100000, ']') + "}")},
      {"invalid UTF-8 in the path", 404,
       [](httplib::Client& cl) { return cl.Get("/v1/sessions/%FF%FE/objects"); }},
      {"import with a default class that is not UTF-8", 400,
       [&](httplib::Client& cl) {
         return cl.Put(("/v1/sessions/" + id + "/map?default_class=%FF").c_str(), "x",
                       "application/octet-stream");
       }},
      {"nearest of a class that is not UTF-8", 404,
       [&](httplib::Client& cl) {
         return cl.Get(("/v1/sessions/" + id + "/nearest?class=%FF&from=0,0,0").c_str());
       }},
      {"export in an unknown format", 400,
       [&](httplib::Client& cl) {
         return cl.Get(("/v1/sessions/" + id + "/map?format=obj").c_str());
       }},
      // Hostile but fair clients (reliability findings).
      {"a method name that is not UTF-8, in the demo", 400,
       [](httplib::Client& cl) { return cl.Get("/v1/demo/frames/0/segmentation?method=%FF%FE"); }},
      {"two meta parts", 400,
       [&](httplib::Client& cl) {
         auto items = form;
         items.push_back({"meta", "{garbage", "", "application/json"});
         return cl.Post(frames.c_str(), items);
       }},
      {"two depth parts", 400,
       [&](httplib::Client& cl) {
         auto items = form;
         items.push_back({"depth", second->depth, "depth.png", "image/png"});
         return cl.Post(frames.c_str(), items);
       }},
      {"color and colour", 400,
       [&](httplib::Client& cl) {
         auto items = form;
         items.push_back({"colour", second->colour, "colour.png", ""});
         return cl.Post(frames.c_str(), items);
       }},
      {"more header lines than the limit", 400,
       [&](httplib::Client& cl) {
         httplib::Headers many;
         for (int i = 0; i < 150; ++i) many.emplace("X-Line-" + std::to_string(i), "1");
         return cl.Get(("/v1/sessions/" + id).c_str(), many);
       }},
      {"a dot-dot segment under the viewer's assets", 400,
       [](httplib::Client& cl) { return cl.Get("/assets/../cmake_install.cmake"); }},
      {"a dot-dot segment written %2e%2e", 400,
       [](httplib::Client& cl) { return cl.Get("/assets/%2e%2e/CMakeCache.txt"); }},
  };
  ASSERT_GE(cases.size(), 25u);

  auto state = [&] {
    json s;
    s["session"] = json::parse(c.Get(("/v1/sessions/" + id).c_str())->body);
    s["objects"] = json::parse(c.Get(("/v1/sessions/" + id + "/objects").c_str())->body);
    s["frames"] = json::parse(c.Get((frames + "?limit=1000").c_str())->body);
    s["map"] = c.Get(("/v1/sessions/" + id + "/map?format=json").c_str())->body;
    s["transforms"] = json::parse(c.Get(("/v1/sessions/" + id + "/transforms").c_str())->body);
    s["sessions"] = json::parse(c.Get("/v1/sessions")->body)["sessions"].size();
    return s;
  };
  const json before = state();
  ASSERT_EQ(before["session"]["frames"], 2);
  ASSERT_GT(before["session"]["cells"].get<int>(), 0);
  for (const Case& k : cases) {
    auto res = k.send(c);
    ASSERT_TRUE(res) << k.name << ": no answer";
    EXPECT_EQ(res->status, k.status) << k.name << ": " << res->body.substr(0, 300);
    EXPECT_TRUE(test::isApiError(res->body)) << k.name << ": " << res->body.substr(0, 300);
    EXPECT_EQ(state(), before) << k.name << " changed the session";
  }
  // The session still takes frames.
  auto third = dataset::frameMessage(seq, 2, {}, 0.1);
  ASSERT_TRUE(third.ok());
  r = c.Post(frames.c_str(), test::frameForm(*third));
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 201) << r->body;
  EXPECT_EQ(json::parse(r->body)["sequence"], 3);
}
