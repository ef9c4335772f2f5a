// The client library against the service in this process: every call, its typed answer and its
// errors; and against stand-in servers: retries on 503 and on connection loss, and no retry of
// a POST that may have been taken.
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cctype>
#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "semmap/client/client.h"
#include "semmap/nav/occupancy_grid.h"
#include "server_fixture.h"

namespace semmap {
namespace {

using client::Client;
using nlohmann::json;

Client connectTo(int port, client::Options o = {}) {
  o.server = "http://127.0.0.1:" + std::to_string(port);
  auto c = Client::connect(o);
  EXPECT_TRUE(c.ok()) << c.error().message;
  return std::move(*c);
}

client::FrameParts parts(const dataset::FrameMessage& m) {
  return {m.meta, m.colour, m.depth, "", m.masks};
}

proto::SessionSpec spec(const std::string& name, bool keep_raw = false) {
  proto::SessionSpec s;
  EXPECT_TRUE(proto::fromJson({{"name", name}}, s).ok());
  s.keep_raw_frames = keep_raw;
  return s;
}

std::pair<std::string, std::string> freeGrid() {
  OccupancyGrid g;
  g.width = 200;
  g.height = 200;
  g.resolution_m = 0.05;
  g.origin = Eigen::Vector3d(-5.0, -5.0, 0.0);
  g.cells.assign(200 * 200, CellState::kFree);
  return {mapServerYaml(g, "grid.pgm"), encodePgm(g)};
}

TEST(Client, RefusesServersThatAreNotHttpUrls) {
  for (const char* bad : {"https://example.org", "ftp://host", "http://", "http://host:99999",
                          "http://host/path", "http://host:port"}) {
    client::Options o;
    o.server = bad;
    EXPECT_FALSE(Client::connect(o).ok()) << bad;
  }
  client::Options o;
  o.server = "127.0.0.1:8080";
  EXPECT_TRUE(Client::connect(o).ok());
}

TEST(Client, EveryCallGivesItsTypedAnswer) {
  test::InProcessServer server;
  Client c = connectTo(server.port());
  ASSERT_TRUE(c.health().ok());
  auto methods = c.methods();
  ASSERT_TRUE(methods.ok());
  EXPECT_NE(std::find(methods->begin(), methods->end(), "expansion"), methods->end());
  auto classes = c.classes();
  ASSERT_TRUE(classes.ok());
  EXPECT_FALSE(classes->empty());
  EXPECT_EQ(classes->front().colour.size(), 7u);

  auto created = c.createSession(spec("typed", true));
  ASSERT_TRUE(created.ok()) << created.error().message;
  const std::string id = created->id;
  EXPECT_EQ(created->name, "typed");
  EXPECT_TRUE(created->spec.keep_raw_frames);
  EXPECT_EQ(created->frames, 0u);
  EXPECT_FALSE(created->robot_pose.has_value());

  auto list = c.listSessions();
  ASSERT_TRUE(list.ok());
  ASSERT_EQ(list->size(), 1u);
  EXPECT_EQ(list->front().id, id);

  // Static transforms, as put.
  FrameEdge edge{"base_footprint", "imu", Eigen::Isometry3d::Identity()};
  edge.T_parent_child.translation() = Eigen::Vector3d(0.1, 0.0, 0.3);
  ASSERT_TRUE(c.putTransforms(id, {edge}).ok());
  auto edges = c.transforms(id);
  ASSERT_TRUE(edges.ok());
  ASSERT_EQ(edges->size(), 1u);
  EXPECT_EQ(edges->front().child, "imu");
  EXPECT_TRUE(edges->front().T_parent_child.isApprox(edge.T_parent_child));

  const auto [yaml, image] = freeGrid();
  auto grid = c.putGrid(id, yaml, image);
  ASSERT_TRUE(grid.ok()) << grid.error().message;
  EXPECT_EQ(grid->width, 200);
  EXPECT_DOUBLE_EQ(grid->resolution_m, 0.05);
  auto grid_image = c.gridImage(id);
  ASSERT_TRUE(grid_image.ok());
  EXPECT_FALSE(grid_image->empty());
  ASSERT_TRUE(c.gridYaml(id).ok());

  const auto frames = test::syntheticFrames();
  for (const auto& m : frames) {
    auto ack = c.postFrame(id, parts(m));
    ASSERT_TRUE(ack.ok()) << ack.error().message;
    EXPECT_GT(ack->kept(), 0u);
    EXPECT_GT(ack->times_ms.at("total"), 0.0);
  }
  auto log = c.frames(id, 0, 5);
  ASSERT_TRUE(log.ok());
  ASSERT_EQ(log->size(), 5u);
  EXPECT_EQ(log->front().sequence, 1u);
  EXPECT_TRUE(log->front().raw);
  auto rest = c.frames(id, 5, 1000);
  ASSERT_TRUE(rest.ok());
  EXPECT_EQ(log->size() + rest->size(), frames.size());
  auto record = c.frame(id, 2);
  ASSERT_TRUE(record.ok());
  EXPECT_EQ(record->sequence, 2u);
  auto trajectory = c.trajectory(id);
  ASSERT_TRUE(trajectory.ok());
  EXPECT_EQ(trajectory->size(), frames.size());

  auto details = c.session(id);
  ASSERT_TRUE(details.ok());
  EXPECT_EQ(details->frames, frames.size());
  EXPECT_TRUE(details->grid);
  ASSERT_TRUE(details->robot_pose.has_value());
  EXPECT_TRUE(details->robot_pose->isApprox(trajectory->back().T_map_base, 1e-6));
  EXPECT_FALSE(details->classes.empty());

  auto objects = c.objects(id);
  ASSERT_TRUE(objects.ok());
  ASSERT_FALSE(objects->objects.empty());
  EXPECT_EQ(objects->sequence, frames.size());
  const client::Object& first = objects->objects.front();
  auto one = c.object(id, first.id);
  ASSERT_TRUE(one.ok());
  EXPECT_EQ(one->class_name, first.class_name);
  auto filtered = c.objects(id, {first.class_name, std::nullopt, std::nullopt});
  ASSERT_TRUE(filtered.ok());
  for (const auto& o : filtered->objects) EXPECT_EQ(o.class_name, first.class_name);

  auto nearest = c.nearest(id, first.class_name, Eigen::Vector3f(0.0f, 0.0f, 0.0f));
  ASSERT_TRUE(nearest.ok()) << nearest.error().message;
  EXPECT_EQ(nearest->object.class_name, first.class_name);
  EXPECT_EQ(nearest->metric, "path");
  EXPECT_TRUE(nearest->path_length_m.has_value());
  auto goal = c.goal(id, {first.class_name, std::nullopt, std::nullopt});
  ASSERT_TRUE(goal.ok()) << goal.error().message;
  EXPECT_TRUE(goal->checked_against_grid);
  EXPECT_NEAR(goal->orientation.norm(), 1.0, 1e-9);
  auto by_id = c.goal(id, {"", first.id, Eigen::Vector3f(0.0f, 0.0f, 0.0f)});
  ASSERT_TRUE(by_id.ok());
  ASSERT_TRUE(by_id->object.has_value());
  EXPECT_EQ(by_id->object->id, first.id);

  // Goals in words: regions, a phrase's answer, its goal and its errors, typed.
  const std::vector<client::Region> rooms = {
      {"Kitchen", {{-2.5, 0.0}, {0.0, 0.0}, {0.0, 3.0}, {-2.5, 3.0}}, 0.0, 2.5},
      {"hall", {{0.0, 0.0}, {2.5, 0.0}, {2.5, 3.0}, {0.0, 3.0}}, std::nullopt, std::nullopt}};
  auto put = c.putRegions(id, rooms);
  ASSERT_TRUE(put.ok()) << put.error().message;
  ASSERT_EQ(put->size(), 2u);
  EXPECT_EQ(put->at(0).name, "kitchen");
  EXPECT_EQ(put->at(0).polygon, rooms[0].polygon);
  EXPECT_EQ(put->at(1).floor_z_m, std::nullopt);
  auto listed = c.regions(id);
  ASSERT_TRUE(listed.ok());
  EXPECT_EQ(listed->size(), 2u);
  auto with_regions = c.session(id);
  ASSERT_TRUE(with_regions.ok());
  EXPECT_EQ(with_regions->regions.size(), 2u);
  auto asked = c.ask(id, "the " + first.class_name, Eigen::Vector3f(0.0f, 0.0f, 0.0f));
  ASSERT_TRUE(asked.ok()) << asked.error().message;
  ASSERT_FALSE(asked->objects.empty());
  EXPECT_EQ(asked->objects[0].object.class_name, first.class_name);
  ASSERT_TRUE(asked->parse.object.has_value());
  EXPECT_EQ(asked->parse.object->determiner, "the");
  auto region_goal = c.goal(id, "go to the hall", Eigen::Vector3f(0.0f, 0.0f, 0.0f));
  ASSERT_TRUE(region_goal.ok()) << region_goal.error().message;
  EXPECT_FALSE(region_goal->goal.object.has_value());
  ASSERT_TRUE(region_goal->region.has_value());
  EXPECT_EQ(region_goal->region->name, "hall");
  EXPECT_TRUE(region_goal->query.parse.targets_region);
  auto unknown = c.ask(id, "the xyzzy");
  ASSERT_FALSE(unknown.ok());
  EXPECT_EQ(unknown.error().status, 400);
  ASSERT_TRUE(unknown.error().phrase.has_value());
  EXPECT_EQ(unknown.error().phrase->word, "xyzzy");
  EXPECT_FALSE(unknown.error().phrase->suggestions.empty());
  auto nothing = c.ask(id, "how many toothbrushes are in the kitchen");
  ASSERT_TRUE(nothing.ok()) << nothing.error().message;
  EXPECT_EQ(nothing->count, 0u);
  auto at = c.at(id, first.centroid);
  ASSERT_TRUE(at.ok());
  EXPECT_EQ(at->point, first.centroid);

  auto ot = c.exportMap(id);
  ASSERT_TRUE(ot.ok());
  client::MapQuery q;
  q.format = "json";
  q.class_name = first.class_name;
  q.box = first.box;
  q.min_probability = 0.2;
  auto map_json = c.exportMap(id, q);
  ASSERT_TRUE(map_json.ok()) << map_json.error().message;
  EXPECT_FALSE(json::parse(*map_json, nullptr, false).is_discarded());

  // The viewer's binary pages: a JSON head, then 16 bytes a cell.
  client::MapQuery page;
  page.format = "voxels";
  page.limit = 1000;
  auto first_page = c.exportMap(id, page);
  ASSERT_TRUE(first_page.ok()) << first_page.error().message;
  EXPECT_GT(first_page->size(), 16u * 1000u);
  EXPECT_LT(first_page->size(), 16u * 1000u + 64u * 1024u);

  auto copy = c.createSession(spec("copy"));
  ASSERT_TRUE(copy.ok());
  auto imported = c.importMap(copy->id, *ot);
  ASSERT_TRUE(imported.ok()) << imported.error().message;
  // The .ot holds the cells whose top class reaches the session's min_probability.
  client::MapQuery all;
  all.format = "json";
  auto exported = c.exportMap(id, all);
  ASSERT_TRUE(exported.ok());
  EXPECT_EQ(imported->cells, json::parse(*exported)["voxels"].size());

  auto replayed = c.replaySession(id, spec("replayed"));
  ASSERT_TRUE(replayed.ok()) << replayed.error().message;
  EXPECT_EQ(replayed->frames, frames.size());
  EXPECT_EQ(replayed->replayed_from, id);

  auto metrics = c.metrics();
  ASSERT_TRUE(metrics.ok());
  EXPECT_NE(metrics->find("semmap_frames"), std::string::npos);

  auto demo = c.demoSegmentation(0, "expansion");
  ASSERT_TRUE(demo.ok()) << demo.error().message;
  EXPECT_FALSE(demo->detections.empty());

  // Stateless segmentation of a recorded frame.
  const json meta = json::parse(frames.front().meta);
  auto K = proto::parseIntrinsics(meta["intrinsics"], "intrinsics");
  ASSERT_TRUE(K.ok());
  client::SegmentRequest request;
  request.depth = frames.front().depth;
  request.colour = frames.front().colour;
  request.intrinsics = *K;
  request.mask = frames.front().masks;
  request.instances = meta["instances"];
  auto segmented = c.segment(request);
  ASSERT_TRUE(segmented.ok()) << segmented.error().message;
  EXPECT_FALSE(segmented->detections.empty());

  ASSERT_TRUE(c.deleteSession(copy->id).ok());
  auto gone = c.session(copy->id);
  ASSERT_FALSE(gone.ok());
  EXPECT_EQ(gone.error().status, 404);
  EXPECT_EQ(gone.error().code, "not_found");
  EXPECT_FALSE(gone.error().transport);
}

TEST(Client, ErrorsCarryTheServersCodeAndMessage) {
  test::InProcessServer server;
  Client c = connectTo(server.port());
  auto missing = c.objects("no-such-session");
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.error().status, 404);
  EXPECT_EQ(missing.error().code, "not_found");
  EXPECT_NE(missing.error().message.find("no-such-session"), std::string::npos);

  auto s = c.createSession(spec("errors"));
  ASSERT_TRUE(s.ok());
  auto twice = c.createSession(spec("errors"));
  ASSERT_FALSE(twice.ok());
  EXPECT_EQ(twice.error().status, 409);

  client::FrameParts bad = parts(test::syntheticFrames().front());
  bad.meta = "{not json";
  auto refused = c.postFrame(s->id, bad);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error().status, 400);
  EXPECT_EQ(refused.error().code, "invalid_argument");
  EXPECT_EQ(c.session(s->id)->frames, 0u);

  // With a token: without it 401, with it fine.
  server::HttpOptions http;
  http.token = "secret-token";
  test::InProcessServer guarded(http);
  Client anonymous = connectTo(guarded.port());
  auto denied = anonymous.listSessions();
  ASSERT_FALSE(denied.ok());
  EXPECT_EQ(denied.error().status, 401);
  client::Options o;
  o.token = "secret-token";
  Client allowed = connectTo(guarded.port(), o);
  EXPECT_TRUE(allowed.listSessions().ok());
}

TEST(Client, AFrameSentAgainIsRefusedAsARepeat) {
  test::InProcessServer server;
  Client c = connectTo(server.port());
  auto s = c.createSession(spec("repeat"));
  ASSERT_TRUE(s.ok());
  const auto frames = test::syntheticFrames();
  ASSERT_TRUE(c.postFrame(s->id, parts(frames[0])).ok());
  auto again = c.postFrame(s->id, parts(frames[0]));
  ASSERT_FALSE(again.ok());
  EXPECT_EQ(again.error().status, 409);
  EXPECT_EQ(again.error().code, "conflict");
  EXPECT_NE(again.error().message.find("sequence 1"), std::string::npos) << again.error().message;
  EXPECT_EQ(c.session(s->id)->frames, 1u);
  ASSERT_TRUE(c.postFrame(s->id, parts(frames[1])).ok());
}

TEST(Client, ReadsTheEventStream) {
  test::InProcessServer server;
  Client c = connectTo(server.port());
  auto s = c.createSession(spec("events"));
  ASSERT_TRUE(s.ok());
  const auto frames = test::syntheticFrames();
  std::vector<client::Event> events;
  std::atomic<bool> done{false};
  std::thread reader([&] {
    Client listener = connectTo(server.port());
    const auto read = listener.events(s->id, [&](const client::Event& e) {
      events.push_back(e);
      return !(e.type == "frame" && e.data["sequence"].get<int>() >= 2);
    });
    EXPECT_TRUE(read.ok()) << read.error().message;
    done = true;
  });
  // Frames, one at a time and each under a new stamp, until the reader has seen a second one
  // (it may subscribe late), for at most a minute.
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  for (std::size_t k = 0; !done && std::chrono::steady_clock::now() < until; ++k) {
    client::FrameParts p = parts(frames[k % frames.size()]);
    json meta = json::parse(p.meta);
    meta["stamp"] = 0.1 * static_cast<double>(k);
    p.meta = meta.dump();
    ASSERT_TRUE(c.postFrame(s->id, p).ok());
    for (int wait = 0; wait < 20 && !done; ++wait) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  ASSERT_TRUE(done) << "no second frame event within a minute";
  reader.join();
  ASSERT_FALSE(events.empty());
  EXPECT_EQ(events.back().type, "frame");
  EXPECT_GE(events.back().data["sequence"].get<int>(), 2);
  EXPECT_FALSE(events.back().id.empty());
  auto unknown = c.events("no-such-session", [](const client::Event&) { return true; });
  ASSERT_FALSE(unknown.ok());
  EXPECT_EQ(unknown.error().status, 404);
}

/// The Content-Length of a request head, 0 without one.
std::size_t contentLength(std::string head) {
  for (auto& ch : head) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  const auto at = head.find("\r\ncontent-length:");
  if (at == std::string::npos) return 0;
  return static_cast<std::size_t>(std::stoull(head.substr(at + 17)));
}

/// A stand-in server on loopback: answers each connection with `answer(n)` (n counts from 1),
/// or closes it unanswered when that is empty.
class StandIn {
 public:
  explicit StandIn(std::function<std::string(int)> answer) : answer_(std::move(answer)) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a);
    socklen_t len = sizeof a;
    ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
    ::listen(fd_, 16);
    thread_ = std::thread([this] {
      for (;;) {
        const int conn = ::accept(fd_, nullptr, nullptr);
        if (conn < 0 || stop_) {
          if (conn >= 0) ::close(conn);
          return;
        }
        // Read the whole request, its body too: closing a socket with unread data resets the
        // connection, and the client, maybe still writing, would see a failed write instead of
        // a request sent whole and an answer lost.
        std::string request;
        char buf[4096];
        std::size_t head_end = std::string::npos;
        std::size_t expected = std::string::npos;
        while (expected == std::string::npos || request.size() < expected) {
          const auto n = ::recv(conn, buf, sizeof buf, 0);
          if (n <= 0) break;
          request.append(buf, static_cast<std::size_t>(n));
          if (head_end == std::string::npos &&
              (head_end = request.find("\r\n\r\n")) != std::string::npos) {
            expected = head_end + 4 + contentLength(request.substr(0, head_end));
          }
        }
        const std::string reply = answer_(++connections_);
        if (!reply.empty()) ::send(conn, reply.data(), reply.size(), MSG_NOSIGNAL);
        ::close(conn);
      }
    });
  }
  ~StandIn() {
    stop_ = true;
    ::shutdown(fd_, SHUT_RDWR);
    // Wake accept() with one last connection.
    const int wake = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(static_cast<std::uint16_t>(port_));
    ::connect(wake, reinterpret_cast<sockaddr*>(&a), sizeof a);
    ::close(wake);
    thread_.join();
    ::close(fd_);
  }
  int port() const { return port_; }
  int connections() const { return connections_; }

 private:
  std::function<std::string(int)> answer_;
  int fd_ = -1;
  int port_ = 0;
  std::atomic<int> connections_{0};
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

std::string httpAnswer(int status, const std::string& body, const std::string& extra = "") {
  return "HTTP/1.1 " + std::to_string(status) + " X\r\nContent-Type: application/json\r\n" + extra +
         "Content-Length: " + std::to_string(body.size()) + "\r\nConnection: close\r\n\r\n" + body;
}

client::Options fastRetries() {
  client::Options o;
  o.max_attempts = 4;
  o.backoff_initial_s = 0.01;
  o.backoff_max_s = 0.02;
  o.timeout_s = 5;
  return o;
}

TEST(Client, RetriesWhenTheServerIsBusy) {
  const std::string busy = httpAnswer(
      503, R"({"error":{"code":"unavailable","message":"queue full"}})", "Retry-After: 0.01\r\n");
  StandIn server([&](int n) { return n < 3 ? busy : httpAnswer(200, R"({"status":"ok"})"); });
  Client c = connectTo(server.port(), fastRetries());
  EXPECT_TRUE(c.health().ok());
  EXPECT_EQ(server.connections(), 3);
  // A frame refused with 503 was not taken, so it is sent again too.
  StandIn posts([&](int n) {
    return n < 2 ? busy
                 : httpAnswer(201, R"({"sequence":1,"stamp":0,"detections":[],"objects":0,)"
                                   R"("fusion":{"observed_cells":0,"decayed_cells":0,)"
                                   R"("pruned_cells":0,"cells":0},"T_map_sensor":)"
                                   R"({"translation":[0,0,0],"rotation":[0,0,0,1]},)"
                                   R"("times_ms":{"total":1.5}})");
  });
  Client p = connectTo(posts.port(), fastRetries());
  auto ack = p.postFrame("s", {"{}", "c", "d", "", ""});
  ASSERT_TRUE(ack.ok()) << ack.error().message;
  EXPECT_EQ(posts.connections(), 2);
  // Always busy: the last answer, after max_attempts.
  StandIn always([&](int) { return busy; });
  Client a = connectTo(always.port(), fastRetries());
  auto h = a.health();
  ASSERT_FALSE(h.ok());
  EXPECT_EQ(h.error().status, 503);
  EXPECT_EQ(h.error().code, "unavailable");
  EXPECT_EQ(always.connections(), 4);
}

TEST(Client, RetriesIdempotentCallsOnConnectionLossButNeverRepostsAFrame) {
  StandIn gets(
      [&](int n) { return n < 3 ? std::string() : httpAnswer(200, R"({"sessions":[]})"); });
  Client g = connectTo(gets.port(), fastRetries());
  auto list = g.listSessions();
  ASSERT_TRUE(list.ok()) << list.error().message;
  EXPECT_EQ(gets.connections(), 3);

  // The connection breaks after the frame was sent: the server may have taken it.
  StandIn posts([&](int) { return std::string(); });
  Client p = connectTo(posts.port(), fastRetries());
  auto ack = p.postFrame("s", {"{}", "c", "d", "", ""});
  ASSERT_FALSE(ack.ok());
  EXPECT_TRUE(ack.error().transport);
  EXPECT_EQ(posts.connections(), 1);

  // Nothing listens: every attempt fails to connect, and says so.
  int port = 0;
  {
    StandIn gone([](int) { return std::string(); });
    port = gone.port();
  }
  Client none = connectTo(port, fastRetries());
  auto h = none.health();
  ASSERT_FALSE(h.ok());
  EXPECT_TRUE(h.error().transport);
  EXPECT_EQ(h.error().status, 0);
  EXPECT_NE(h.error().message.find("cannot reach"), std::string::npos);
}

// The replicas of a fleet: a server that refuses the connection gives way to the next one, a
// frame included (a refused connection took nothing), and the client stays with the one that
// answered.
TEST(Client, TheNextServerIsTriedWhenOneRefusesTheConnection) {
  int gone_port = 0;
  {
    StandIn gone([](int) { return std::string(); });
    gone_port = gone.port();
  }
  StandIn live([&](int) {
    return httpAnswer(201, R"({"sequence":1,"stamp":0,"detections":[],"objects":0,)"
                           R"("fusion":{"observed_cells":0,"decayed_cells":0,)"
                           R"("pruned_cells":0,"cells":0},"T_map_sensor":)"
                           R"({"translation":[0,0,0],"rotation":[0,0,0,1]},)"
                           R"("times_ms":{"total":1.5}})");
  });
  client::Options o = fastRetries();
  o.server =
      "http://127.0.0.1:" + std::to_string(gone_port) + ",127.0.0.1:" + std::to_string(live.port());
  auto c = Client::connect(o);
  ASSERT_TRUE(c.ok()) << c.error().message;
  auto ack = c->postFrame("s", {"{}", "c", "d", "", ""});
  ASSERT_TRUE(ack.ok()) << ack.error().message;
  EXPECT_EQ(live.connections(), 1);
  ASSERT_TRUE(c->postFrame("s", {"{}", "c", "d", "", ""}).ok());
  EXPECT_EQ(live.connections(), 2);
  // None answers: the error names the last one tried.
  o.server = "http://127.0.0.1:" + std::to_string(gone_port) +
             ",http://127.0.0.1:" + std::to_string(gone_port);
  auto none = Client::connect(o);
  ASSERT_TRUE(none.ok());
  auto h = none->health();
  ASSERT_FALSE(h.ok());
  EXPECT_TRUE(h.error().transport);
  // A list with a bad entry is refused whole.
  o.server = "http://127.0.0.1:8080,ftp://host";
  EXPECT_FALSE(Client::connect(o).ok());
}

TEST(Client, PostsAfterTheServerClosedAnIdleConnection) {
  test::InProcessServer server;
  Client c = connectTo(server.port());
  auto s = c.createSession(spec("idle"));
  ASSERT_TRUE(s.ok());
  const auto frames = test::syntheticFrames();
  ASSERT_TRUE(c.postFrame(s->id, parts(frames[0])).ok());
  // Past the server's keep-alive timeout (5 s), which closes the connection the client keeps.
  std::this_thread::sleep_for(std::chrono::milliseconds(5500));
  auto again = c.postFrame(s->id, parts(frames[1]));
  ASSERT_TRUE(again.ok()) << again.error().message;
  EXPECT_EQ(again->sequence, 2u);
}

TEST(Client, AMalformedAnswerIsAnErrorNotACrash) {
  StandIn server([](int) { return httpAnswer(200, R"({"sessions":[{"id":3}]})"); });
  Client c = connectTo(server.port(), fastRetries());
  auto list = c.listSessions();
  ASSERT_FALSE(list.ok());
  EXPECT_EQ(list.error().code, "bad_answer");
}

}  // namespace
}  // namespace semmap
