// The service in this process over loopback. The segmentation routes: bad input gets a 4xx with
// the documented error shape, the bearer token and the body limit hold. The session routes: the
// event stream, the metrics, the queue limit and sessions ingesting in parallel.
#include <algorithm>
#include <atomic>
#include <filesystem>
#include <fstream>
#include <mutex>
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

// The session routes in process: events, metrics, the queue limit, sessions in parallel.
namespace {

std::string newSession(httplib::Client& c, const std::string& name) {
  auto r = c.Post("/v1/sessions", json{{"name", name}}.dump(), "application/json");
  EXPECT_TRUE(r && r->status == 201) << (r ? r->body : "no answer");
  return r ? json::parse(r->body)["id"].get<std::string>() : "";
}

httplib::MultipartFormDataItems syntheticForm(std::size_t i) {
  auto m = dataset::frameMessage(test::syntheticSequence(), i, {}, 0.1);
  EXPECT_TRUE(m.ok());
  return test::frameForm(*m);
}

}  // namespace

TEST(Service, StreamsFrameMapAndObjectEvents) {
  test::InProcessServer s;
  auto c = s.client();
  const std::string id = newSession(c, "live");
  std::string stream;
  std::thread listener([&] {
    auto lc = s.client();
    lc.set_read_timeout(20, 0);
    auto res =
        lc.Get(("/v1/sessions/" + id + "/events").c_str(), [&](const char* data, std::size_t n) {
          stream.append(data, n);
          std::size_t objects_events = 0;
          for (auto at = stream.find("event: objects"); at != std::string::npos;
               at = stream.find("event: objects", at + 1)) {
            ++objects_events;
          }
          return objects_events < 4;
        });
    EXPECT_EQ(res.error(), httplib::Error::Canceled);  // by the receiver, once it had enough
  });
  // Post only once the stream listens: events before it are not replayed to a new listener.
  const auto events = s.service().events(id);
  ASSERT_NE(events, nullptr);
  for (int i = 0; i < 2000 && events->listeners == 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_GT(events->listeners, 0);
  // A cell reaches the export threshold after a few frames (K = 0.85), not after one.
  for (std::size_t i = 0; i < 4; ++i) {
    auto r = c.Post(("/v1/sessions/" + id + "/frames").c_str(), syntheticForm(i));
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 201) << r->body;
  }
  listener.join();
  EXPECT_NE(stream.find("event: frame\ndata: {"), std::string::npos) << stream.substr(0, 300);
  EXPECT_NE(stream.find("\"sequence\":1"), std::string::npos);
  // Every map event parses; the later ones set cells in the viewer.
  std::size_t set = 0;
  for (auto at = stream.find("event: map\ndata: "); at != std::string::npos;
       at = stream.find("event: map\ndata: ", at + 1)) {
    const std::size_t from = at + 17;
    const json map =
        json::parse(stream.substr(from, stream.find('\n', from) - from), nullptr, false);
    ASSERT_TRUE(map.is_object());
    set += map["set"].size();
  }
  EXPECT_GT(set, 0u);
  EXPECT_NE(stream.find("event: objects"), std::string::npos);
}

TEST(Service, CountsFramesErrorsAndStagesInMetrics) {
  test::InProcessServer s;
  auto c = s.client();
  const std::string id = newSession(c, "metered");
  const std::string frames = "/v1/sessions/" + id + "/frames";
  ASSERT_EQ(c.Post(frames.c_str(), syntheticForm(0))->status, 201);
  const std::string junk = "{";
  ASSERT_EQ(c.Post(frames.c_str(), test::withPart(syntheticForm(1), "meta", &junk))->status, 400);
  auto r = c.Get("/metrics");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200);
  const std::string& m = r->body;
  for (const char* line :
       {"semmap_frames_total{result=\"ok\"} 1\n", "semmap_frames_total{result=\"rejected\"} 1\n",
        "semmap_frame_stage_seconds_count{stage=\"total\"} 1\n",
        "semmap_frame_stage_seconds_count{stage=\"store\"} 1\n", "semmap_sessions 1\n",
        "semmap_errors_total{code=\"invalid_argument\"} 1\n",
        "# TYPE semmap_frame_stage_seconds histogram\n"}) {
    EXPECT_NE(m.find(line), std::string::npos) << "missing " << line << " in\n" << m;
  }
}

TEST(Service, AnswersA503WithRetryAfterWhenTheQueueIsFull) {
  server::ServiceOptions o;
  o.queue_frames = 1;
  o.frame_workers = 1;
  test::InProcessServer s({}, o);
  auto c = s.client();
  const std::string id = newSession(c, "busy");
  // One frame, under another stamp for every post (the session refuses a stamp it holds).
  auto m0 = dataset::frameMessage(test::syntheticSequence(), 0, {}, 0.1);
  ASSERT_TRUE(m0.ok());
  auto form = [&](int n) {
    dataset::FrameMessage f = *m0;
    json meta = json::parse(f.meta);
    meta["stamp"] = 0.1 * n;
    f.meta = meta.dump();
    return test::frameForm(f);
  };
  std::mutex m;
  std::vector<std::uint32_t> accepted;
  int refused = 0;
  std::vector<std::thread> clients;
  for (int t = 0; t < 8; ++t) {
    clients.emplace_back([&, t] {
      auto tc = s.client();
      for (int k = 0; k < 3; ++k) {
        auto r = tc.Post(("/v1/sessions/" + id + "/frames").c_str(), form(3 * t + k));
        ASSERT_TRUE(r);
        std::lock_guard lock(m);
        if (r->status == 201) {
          accepted.push_back(json::parse(r->body)["sequence"]);
        } else {
          EXPECT_EQ(r->status, 503) << r->body;
          EXPECT_EQ(r->get_header_value("Retry-After"), "1");
          EXPECT_TRUE(test::isApiError(r->body));
          ++refused;
        }
      }
    });
  }
  for (auto& t : clients) t.join();
  EXPECT_GT(refused, 0) << "eight clients at once never filled a queue of one";
  // The accepted frames are exactly the session's frames, numbered without gaps.
  std::sort(accepted.begin(), accepted.end());
  for (std::size_t i = 0; i < accepted.size(); ++i) EXPECT_EQ(accepted[i], i + 1);
  const json session = json::parse(c.Get(("/v1/sessions/" + id).c_str())->body);
  EXPECT_EQ(session["frames"], accepted.size());
}

TEST(Service, SessionsIngestInParallelAsTheyWouldAlone) {
  test::InProcessServer s;
  auto c = s.client();
  const std::size_t n = test::syntheticSequence().frames.size();
  std::vector<httplib::MultipartFormDataItems> forms;
  for (std::size_t i = 0; i < n; ++i) forms.push_back(syntheticForm(i));
  const std::string alone = newSession(c, "alone");
  for (const auto& f : forms)
    ASSERT_EQ(c.Post(("/v1/sessions/" + alone + "/frames").c_str(), f)->status, 201);
  const std::string a = newSession(c, "a");
  const std::string b = newSession(c, "b");
  std::atomic<bool> done{false};
  auto feed = [&](const std::string& id) {
    auto fc = s.client();
    for (const auto& f : forms) {
      auto r = fc.Post(("/v1/sessions/" + id + "/frames").c_str(), f);
      EXPECT_TRUE(r && r->status == 201);
    }
  };
  // A reader polls objects meanwhile: every answer is whole and the sequence never goes back.
  std::thread reader([&] {
    auto rc = s.client();
    std::uint32_t last = 0;
    while (!done) {
      auto r = rc.Get(("/v1/sessions/" + a + "/objects").c_str());
      ASSERT_TRUE(r && r->status == 200);
      const json j = json::parse(r->body);
      EXPECT_GE(j["sequence"].get<std::uint32_t>(), last);
      last = j["sequence"];
    }
  });
  std::thread ta(feed, a);
  std::thread tb(feed, b);
  ta.join();
  tb.join();
  done = true;
  reader.join();
  auto map = [&](const std::string& id) {
    return c.Get(("/v1/sessions/" + id + "/map?format=json").c_str())->body;
  };
  auto objects = [&](const std::string& id) {
    return json::parse(c.Get(("/v1/sessions/" + id + "/objects").c_str())->body)["objects"];
  };
  EXPECT_EQ(map(a), map(alone));
  EXPECT_EQ(map(b), map(alone));
  EXPECT_EQ(objects(a), objects(alone));
  EXPECT_EQ(objects(b), objects(alone));
}

TEST(Service, ReplaysKeptRawFramesIntoANewSession) {
  test::InProcessServer s;
  auto c = s.client();
  auto r = c.Post("/v1/sessions", R"({"name": "recorded", "keep_raw_frames": true})",
                  "application/json");
  ASSERT_TRUE(r && r->status == 201);
  const std::string id = json::parse(r->body)["id"];
  for (std::size_t i = 0; i < 4; ++i) {
    ASSERT_EQ(c.Post(("/v1/sessions/" + id + "/frames").c_str(), syntheticForm(i))->status, 201);
  }
  const json log = json::parse(c.Get(("/v1/sessions/" + id + "/frames").c_str())->body);
  ASSERT_EQ(log["frames"].size(), 4u);
  EXPECT_TRUE(log["frames"][0]["raw"].get<bool>());
  auto map = [&](const std::string& sid) {
    return c.Get(("/v1/sessions/" + sid + "/map?format=json").c_str())->body;
  };

  // The same parameters give the same map; others give another.
  r = c.Post(("/v1/sessions/" + id + "/replay").c_str(), R"({"name": "again"})",
             "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 201) << r->body;
  const json again = json::parse(r->body);
  EXPECT_EQ(again["replayed_frames"], 4);
  EXPECT_EQ(again["frames"], 4);
  EXPECT_EQ(map(again["id"]), map(id));
  r = c.Post(("/v1/sessions/" + id + "/replay").c_str(),
             R"({"name": "slower", "fusion": {"k": 0.5}})", "application/json");
  ASSERT_TRUE(r && r->status == 201) << r->body;
  EXPECT_NE(map(json::parse(r->body)["id"]), map(id));

  // Without raw frames there is nothing to replay; the name stays free.
  r = c.Post(("/v1/sessions/" + json::parse(r->body)["id"].get<std::string>() + "/replay").c_str(),
             R"({"name": "nothing"})", "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 409);
  EXPECT_TRUE(test::isApiError(r->body));
  EXPECT_EQ(json::parse(c.Get("/v1/sessions")->body)["sessions"].size(), 3u);
}

TEST(Service, AnOtExportImportedBackGivesTheSameCellsAndClasses) {
  test::InProcessServer s;
  auto c = s.client();
  const std::string id = newSession(c, "round trip");
  for (std::size_t i = 0; i < 6; ++i) {
    ASSERT_EQ(c.Post(("/v1/sessions/" + id + "/frames").c_str(), syntheticForm(i))->status, 201);
  }
  const std::string path = "/v1/sessions/" + id + "/map";
  auto ot = c.Get((path + "?format=ot").c_str());
  ASSERT_TRUE(ot && ot->status == 200);
  const json before = json::parse(c.Get((path + "?format=json").c_str())->body);
  auto r = c.Put(path.c_str(), ot->body, "application/octet-stream");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  const json after = json::parse(c.Get((path + "?format=json").c_str())->body);
  // Class names by index, then every voxel: same key and class, p as OctoMap's float log-odds
  // carry it.
  auto names = [](const json& m) {
    std::vector<std::string> n;
    for (const auto& cl : m["classes"]) n.push_back(cl["name"]);
    return n;
  };
  ASSERT_EQ(before["voxels"].size(), after["voxels"].size());
  ASSERT_GT(before["voxels"].size(), 0u);
  const auto nb = names(before);
  const auto na = names(after);
  for (std::size_t i = 0; i < before["voxels"].size(); ++i) {
    const json& b = before["voxels"][i];
    const json& a = after["voxels"][i];
    for (int k = 0; k < 3; ++k) EXPECT_EQ(a[k], b[k]);
    EXPECT_EQ(na.at(a[3].get<std::size_t>()), nb.at(b[3].get<std::size_t>()));
    EXPECT_NEAR(a[4].get<double>(), b[4].get<double>(), 1e-4);
  }
  EXPECT_EQ(std::count(na.begin(), na.end(), "unknown"), 0);
}
