// The segmentation routes on loopback: bad input gets a 4xx with the documented error shape, the
// bearer token and the body limit hold.
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>

#include "test_util.h"

#include "semmap/dataset/tum_sequence.h"
#include "semmap/sim/scene.h"
#include "server_fixture.h"

#include <httplib.h>
#include <nlohmann/json.hpp>

using namespace semmap;
using nlohmann::json;

namespace {

// The segmentation routes need no session; the server runs in this process.
class Server : public test::InProcessServer {
 public:
  explicit Server(server::HttpOptions options) : InProcessServer(std::move(options)) {}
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
