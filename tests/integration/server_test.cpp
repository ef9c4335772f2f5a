// The HTTP API on loopback: every route of proto/openapi.yaml answers, bad input gets a 4xx with
// the documented error shape, the bearer token and the body limit hold.
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>

#include "test_util.h"

// Eigen first: httplib.h pulls in <resolv.h>, whose `_res` macro breaks Eigen's headers.
#include "http_server.h"
#include "semmap/dataset/tum_sequence.h"
#include "semmap/sim/scene.h"

#include <httplib.h>
#include <nlohmann/json.hpp>

using namespace semmap;
using nlohmann::json;

namespace {

class Server {
 public:
  explicit Server(server::HttpOptions options) {
    options.log_requests = false;
    server::registerRoutes(server_, options);
    port_ = server_.bind_to_any_port("127.0.0.1");
    thread_ = std::thread([this] { server_.listen_after_bind(); });
    while (!server_.is_running()) std::this_thread::yield();
  }
  ~Server() {
    server_.stop();
    thread_.join();
  }
  httplib::Client client() const {
    httplib::Client c("127.0.0.1", port_);
    c.set_read_timeout(30, 0);
    return c;
  }

 private:
  httplib::Server server_;
  int port_ = 0;
  std::thread thread_;
};

bool isError(const httplib::Result& r) {
  if (!r) return false;
  const json j = json::parse(r->body, nullptr, false);
  return j.is_object() && j.contains("error") && j["error"]["code"].is_string() &&
         j["error"]["message"].is_string();
}

// A small synthetic frame on disk, to post as a client would.
struct Frame {
  std::string depth, colour, mask, instances, intrinsics;
  Frame() {
    const auto dir = test::uniqueTempDir("semmap-server-test");
    std::filesystem::remove_all(dir);
    sim::RenderOptions r;
    r.intrinsics = PinholeIntrinsics{160, 120, 133.8, 134.8, 80.0, 61.9};
    const auto poses = sim::orbit(Eigen::Vector3d(0.0, 1.2, 0.3), 3.0, 1.3, -1.6, -1.6, 1);
    EXPECT_TRUE(
        sim::writeSequence(dir.string(), sim::demoScene(), poses, r, sim::MaskDegradation{}, 1)
            .ok());
    depth = *dataset::readFile((dir / "depth_imgs" / "0000_depth_raw.png").string());
    colour = *dataset::readFile((dir / "raw_imgs" / "0000_rgb_raw.png").string());
    mask = *dataset::readFile((dir / "masks" / "0000_mask.png").string());
    instances =
        json::parse(*dataset::readFile((dir / "masks" / "masks.json").string()))["instances"]
            .dump();
    intrinsics = R"({"width":160,"height":120,"fx":133.8,"fy":134.8,"cx":80.0,"cy":61.9})";
    std::filesystem::remove_all(dir);
  }
  httplib::MultipartFormDataItems items() const {
    return {{"depth", depth, "depth.png", "image/png"},
            {"colour", colour, "colour.png", "image/png"},
            {"mask", mask, "mask.png", "image/png"},
            {"instances", instances, "", ""},
            {"intrinsics", intrinsics, "", ""}};
  }
};

httplib::MultipartFormDataItems replaced(httplib::MultipartFormDataItems items,
                                         const std::string& name, const std::string& content) {
  for (auto& i : items) {
    if (i.name == name) i.content = content;
  }
  return items;
}

}  // namespace

TEST(Server, AnswersEveryDocumentedRoute) {
  Server s({});
  auto c = s.client();
  std::ifstream f(std::string(SEMMAP_SOURCE_DIR) + "/proto/openapi.yaml");
  ASSERT_TRUE(f) << "proto/openapi.yaml not found";
  std::stringstream text;
  text << f.rdbuf();
  // Paths are the two-space-indented keys under "paths:".
  const std::string doc = text.str();
  const auto paths_at = doc.find("\npaths:\n");
  ASSERT_NE(paths_at, std::string::npos);
  std::istringstream in(doc.substr(paths_at));
  std::string line;
  std::set<std::string> paths;
  while (std::getline(in, line)) {
    // std::regex is avoided: GCC 12 warns inside it under the sanitizers.
    if (line.size() > 4 && line.compare(0, 3, "  /") == 0 && line.back() == ':') {
      paths.insert(line.substr(2, line.size() - 3));
    }
  }
  EXPECT_EQ(paths, (std::set<std::string>{"/healthz", "/v1/classes", "/v1/methods", "/v1/segment",
                                          "/v1/demo/frames/{frame}/segmentation"}));
  for (const auto& p : paths) {
    std::string concrete = p;
    if (const auto at = concrete.find("{frame}"); at != std::string::npos)
      concrete.replace(at, 7, "3");
    auto r =
        p == "/v1/segment" ? c.Post(concrete.c_str(), Frame().items()) : c.Get(concrete.c_str());
    ASSERT_TRUE(r) << p;
    EXPECT_EQ(r->status, 200) << p << ": " << r->body.substr(0, 200);
    EXPECT_TRUE(json::parse(r->body, nullptr, false).is_object()) << p;
  }
}

TEST(Server, SegmentsAPostedFrame) {
  Server s({});
  auto c = s.client();
  const Frame frame;
  auto r = c.Post("/v1/segment", frame.items());
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  const json j = json::parse(r->body);
  EXPECT_EQ(j["method"], "expansion");
  ASSERT_EQ(j["detections"].size(), sim::demoScene().objects.size());
  std::size_t kept = 0;
  for (const auto& d : j["detections"]) kept += d["points"].get<std::size_t>();
  EXPECT_GT(kept, 1000u);
}

TEST(Server, RejectsBadInputWithA4xx) {
  Server s({});
  auto c = s.client();
  const Frame frame;
  const auto items = frame.items();
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"intrinsics", "{not json"},
      {"intrinsics", R"({"width":161,"height":120,"fx":133.8,"fy":134.8,"cx":80,"cy":62})"},
      {"intrinsics", R"({"width":160,"height":120,"fx":-1,"fy":134.8,"cx":80,"cy":62})"},
      {"depth", "not a png"},
      {"depth", frame.colour},
      {"mask", "not a png"},
      {"instances", R"([{"id": 1, "class": ""}])"},
      {"instances", "[]"},
  };
  for (const auto& [name, content] : cases) {
    auto r = c.Post("/v1/segment", replaced(items, name, content));
    ASSERT_TRUE(r) << name;
    EXPECT_EQ(r->status, 400) << name << " = " << content.substr(0, 40) << ": " << r->body;
    EXPECT_TRUE(isError(r)) << r->body;
  }
  auto with_options = items;
  with_options.push_back({"options", R"({"method": "watershed"})", "", ""});
  auto r = c.Post("/v1/segment", with_options);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
  with_options.back().content = R"({"depth_scale": 0})";
  r = c.Post("/v1/segment", with_options);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
  r = c.Post("/v1/segment", "{}", "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 415);
  EXPECT_TRUE(isError(r));
  r = c.Get("/v1/demo/frames/99/segmentation");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 404);
  EXPECT_TRUE(isError(r));
  r = c.Get("/v1/demo/frames/1/segmentation?method=magic");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
  r = c.Get("/v1/nothing");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 404);
  EXPECT_TRUE(isError(r));
}

TEST(Server, RequiresTheBearerTokenWhenConfigured) {
  server::HttpOptions o;
  o.token = "s3cret";
  Server s(o);
  auto c = s.client();
  auto r = c.Get("/v1/methods");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 401);
  EXPECT_TRUE(isError(r));
  r = c.Get("/healthz");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  r = c.Get("/v1/methods", {{"Authorization", "Bearer s3cret"}});
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
}

TEST(Server, RefusesBodiesOverTheLimit) {
  server::HttpOptions o;
  o.max_body_bytes = 1000;
  Server s(o);
  auto c = s.client();
  auto r = c.Post("/v1/segment", std::string(5000, 'x'), "multipart/form-data; boundary=x");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 413);
}
