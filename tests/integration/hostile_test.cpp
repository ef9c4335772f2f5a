// Hostile but fair clients: what they send is refused at once, and what they hold open costs the
// other clients nothing (the reliability findings).
#include <sqlite3.h>
#include <unistd.h>

#include <chrono>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "raw_http.h"
#include "semmap/mapping/map_io.h"
#include "server_fixture.h"

using namespace semmap;
using nlohmann::json;

namespace {

using test::Clock;
using test::msSince;
using test::rawExchange;

std::string createSession(httplib::Client& c, const std::string& name) {
  auto r = c.Post("/v1/sessions", json{{"name", name}}.dump(), "application/json");
  EXPECT_TRUE(r && r->status == 201);
  return r && r->status == 201 ? json::parse(r->body)["id"].get<std::string>() : "";
}

}  // namespace

TEST(Hostile, TwoDifferentContentLengthsAreRefused) {
  test::InProcessServer server;
  auto c = server.client();
  const std::string id = createSession(c, "lengths");
  const std::string body = R"({"transforms": []})";
  const std::string answer = rawExchange(
      server.port(), "PUT /v1/sessions/" + id + "/transforms HTTP/1.1\r\nHost: x\r\n" +
                         "Content-Type: application/json\r\nContent-Length: " +
                         std::to_string(body.size()) + "\r\nContent-Length: 3\r\n\r\n" + body);
  EXPECT_EQ(answer.rfind("HTTP/1.1 400", 0), 0u) << answer;
}

TEST(Hostile, ChunkedAndCompressedBodiesAreRefusedUnread) {
  test::InProcessServer server;
  // The chunked body's first chunk says 200 MB: it is never read.
  const std::string chunked =
      rawExchange(server.port(),
                  "POST /v1/sessions HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                  "Transfer-Encoding: chunked\r\n\r\nBEBC200\r\n{\"name\": \"x\"");
  EXPECT_EQ(chunked.rfind("HTTP/1.1 415", 0), 0u) << chunked;
  const std::string gzip =
      rawExchange(server.port(),
                  "POST /v1/sessions HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                  "Content-Encoding: gzip\r\nContent-Length: 4\r\n\r\nabcd");
  EXPECT_EQ(gzip.rfind("HTTP/1.1 415", 0), 0u) << gzip;
  auto c = server.client();
  auto list = c.Get("/v1/sessions");
  ASSERT_TRUE(list);
  EXPECT_TRUE(json::parse(list->body)["sessions"].empty());
}

// 64 viewers open a session's event stream: the streams beyond the limit get 503 at once, and
// health and nearest queries still answer within 100 ms.
TEST(Hostile, EventStreamsNeverTakeTheRequestThreads) {
  server::HttpOptions http;
  http.max_event_streams = 16;
  test::InProcessServer server(http);
  auto c = server.client();
  const std::string id = createSession(c, "watched");
  const std::string path = "/v1/sessions/" + id + "/events";

  std::atomic<bool> stop{false};
  std::atomic<int> open{0};
  std::atomic<int> refused{0};
  std::vector<std::thread> viewers;
  for (int i = 0; i < 64; ++i) {
    viewers.emplace_back([&] {
      httplib::Client v("127.0.0.1", server.port());
      v.set_read_timeout(30, 0);
      int status = 0;
      (void)v.Get(
          path.c_str(),
          [&](const httplib::Response& r) {
            status = r.status;
            if (status == 200) ++open;
            if (status == 503) ++refused;
            return status == 200;
          },
          [&](const char*, std::size_t) { return !stop; });
    });
  }
  const auto until = Clock::now() + std::chrono::seconds(20);
  while (open + refused < 64 && Clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_EQ(open.load(), 16);
  EXPECT_EQ(refused.load(), 48);
  double worst_ms = 0.0;
  for (int i = 0; i < 20; ++i) {
    const auto t0 = Clock::now();
    auto health = c.Get("/healthz");
    auto near = c.Get(("/v1/sessions/" + id + "/nearest?class=cup&from=0,0,0").c_str());
    worst_ms = std::max(worst_ms, msSince(t0));
    ASSERT_TRUE(health && near);
    EXPECT_EQ(health->status, 200);
    EXPECT_EQ(near->status, 404);  // an empty map: no cup, but an answer
  }
  EXPECT_LT(worst_ms, 100.0);
  stop = true;
  // A frame wakes every stream so that it sees `stop` and closes.
  auto del = c.Delete(("/v1/sessions/" + id).c_str());
  EXPECT_TRUE(del && del->status == 204);
  for (std::thread& t : viewers) t.join();
}

// A store that cannot write (here, another process holds the database's write lock past the
// store's busy timeout, as a full disk or a failing drive would refuse it) makes the frames of
// that moment answer 503 with Retry-After, nothing of them is kept, and the service goes on by
// itself once the store is back.
TEST(Hostile, AStoreFaultIsA503AndThenPassesByItself) {
  test::InProcessServer server;
  auto c = server.client();
  const std::string id = createSession(c, "faulty");
  const dataset::Sequence& seq = test::syntheticSequence();
  auto first = dataset::frameMessage(seq, 0, {}, 0.1);
  auto second = dataset::frameMessage(seq, 1, {}, 0.1);
  ASSERT_TRUE(first.ok() && second.ok());
  const std::string frames = "/v1/sessions/" + id + "/frames";
  auto r = c.Post(frames.c_str(), test::frameForm(*first));
  ASSERT_TRUE(r && r->status == 201);
  const std::string before = c.Get(("/v1/sessions/" + id + "/map?format=json").c_str())->body;

  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(server.databasePath().c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db, "BEGIN EXCLUSIVE", nullptr, nullptr, nullptr), SQLITE_OK);
  r = c.Post(frames.c_str(), test::frameForm(*second));
  sqlite3_exec(db, "ROLLBACK", nullptr, nullptr, nullptr);
  sqlite3_close(db);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 503) << r->body;
  EXPECT_TRUE(r->has_header("Retry-After"));
  EXPECT_TRUE(test::isApiError(r->body)) << r->body;
  EXPECT_EQ(c.Get(("/v1/sessions/" + id + "/map?format=json").c_str())->body, before);

  r = c.Post(frames.c_str(), test::frameForm(*second));
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 201) << r->body;
  EXPECT_EQ(json::parse(r->body)["sequence"], 2);
}

// An import is a change like a frame: it takes a place in the frame queue and runs on a frame
// worker. A stopping server refuses it as it refuses frames (503, Retry-After, nothing changed),
// and the imports of two sessions in parallel both land whole.
TEST(Hostile, AnImportRunsInTheFrameQueue) {
  test::InProcessServer server;
  auto c = server.client();
  SemanticMap tree(FusionOptions{});
  const ClassId cup = tree.classId("cup");
  for (int i = 0; i < 2000; ++i)
    tree.setProbability(VoxelKey{i % 20, (i / 20) % 10, i / 200}, cup, 0.9f);
  const std::string ot = exportColorOcTree(tree).bytes;
  std::vector<std::string> ids = {createSession(c, "import-a"), createSession(c, "import-b")};
  std::vector<std::thread> imports;
  std::vector<int> statuses(ids.size(), 0);
  for (std::size_t k = 0; k < ids.size(); ++k) {
    imports.emplace_back([&, k] {
      auto cl = server.client();
      auto r = cl.Put(("/v1/sessions/" + ids[k] + "/map").c_str(), ot, "application/octet-stream");
      statuses[k] = r ? r->status : -1;
    });
  }
  for (std::thread& t : imports) t.join();
  for (std::size_t k = 0; k < ids.size(); ++k) {
    EXPECT_EQ(statuses[k], 200);
    auto details = c.Get(("/v1/sessions/" + ids[k]).c_str());
    ASSERT_TRUE(details && details->status == 200);
    EXPECT_EQ(json::parse(details->body)["cells"], 2000);
  }
  server.service().stop();
  auto r = c.Put(("/v1/sessions/" + ids[0] + "/map").c_str(), ot, "application/octet-stream");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 503) << r->body;
  EXPECT_TRUE(r->has_header("Retry-After"));
  EXPECT_NE(r->body.find("stopping"), std::string::npos) << r->body;
  auto after = c.Get(("/v1/sessions/" + ids[0]).c_str());
  ASSERT_TRUE(after && after->status == 200);
  EXPECT_EQ(json::parse(after->body)["cells"], 2000);
}
