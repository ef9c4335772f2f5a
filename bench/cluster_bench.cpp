// semmap_bench_cluster: semmapd replicas on one PostgreSQL (README, "Running a fleet"), as real
// processes on loopback.
//
//  1. take-over: how long after kill -9, and after SIGTERM, of a session's owner the next frame
//     is served by another replica (p50 and max over --runs runs, each on a fresh session);
//  2. forwarding: GET /objects at the owner against the same through a replica that forwards it;
//  3. ingest: frames/s of four clients, each feeding its own session, with 1, 2 and 3 replicas,
//     and each replica's CPU time per frame (/proc/PID/stat), the figure that says what N
//     machines give when two cores cannot show it.
//
//   semmap_bench_cluster --store postgresql://... [--runs 10] [--frames 40] [--queries 1000]
//                        [--lease-ms 10000] [--renew-ms 2000] [--json]
#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "bench_data.h"

// Eigen first: httplib.h pulls in <resolv.h>, whose `_res` macro breaks Eigen's headers.
#include "semmap/dataset/frame_message.h"
#include "semmap/sim/scene.h"

#include <httplib.h>
#include <netinet/in.h>
#include <nlohmann/json.hpp>

using namespace semmap;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

namespace {

double msSince(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

struct Stats {
  double p50 = 0, p99 = 0, max = 0;
};

Stats stats(std::vector<double> v) {
  Stats s;
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  auto at = [&](double q) {
    return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
  };
  s.p50 = at(0.5);
  s.p99 = at(0.99);
  s.max = v.back();
  return s;
}

int freePort() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof addr;
  int port = 0;
  if (fd >= 0 && ::bind(fd, reinterpret_cast<sockaddr*>(&addr), len) == 0 &&
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0) {
    port = ntohs(addr.sin_port);
  }
  if (fd >= 0) ::close(fd);
  return port;
}

std::unique_ptr<httplib::Client> clientOf(int port) {
  auto c = std::make_unique<httplib::Client>("127.0.0.1", port);
  c->set_connection_timeout(2, 0);
  c->set_read_timeout(60, 0);
  c->set_keep_alive(true);
  c->set_tcp_nodelay(true);
  return c;
}

// One semmapd replica, a child of this process.
class Replica {
 public:
  Replica(std::string semmapd, std::string id, std::string store, std::string dir, int lease_ms,
          int renew_ms)
      : semmapd_(std::move(semmapd)),
        id_(std::move(id)),
        store_(std::move(store)),
        dir_(std::move(dir)),
        lease_ms_(lease_ms),
        renew_ms_(renew_ms),
        port_(freePort()) {}
  ~Replica() { stop(SIGKILL); }

  bool start() {
    std::filesystem::create_directories(dir_);
    std::vector<std::string> args = {semmapd_,
                                     "--port",
                                     std::to_string(port_),
                                     "--data-dir",
                                     dir_,
                                     "--store",
                                     store_,
                                     "--replica-id",
                                     id_,
                                     "--lease-ms",
                                     std::to_string(lease_ms_),
                                     "--renew-ms",
                                     std::to_string(renew_ms_),
                                     "--log-requests",
                                     "false"};
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    const int out = ::open((dir_ + "/semmapd.log").c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    pid_ = ::fork();
    if (pid_ == 0) {
      ::prctl(PR_SET_PDEATHSIG, SIGKILL);
      ::dup2(out, 1);
      ::dup2(out, 2);
      ::execv(argv[0], argv.data());
      ::_exit(127);
    }
    ::close(out);
    const auto until = Clock::now() + std::chrono::seconds(30);
    while (Clock::now() < until) {
      auto c = clientOf(port_);
      auto r = c->Get("/healthz");
      if (r && r->status == 200) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return false;
  }
  void stop(int sig) {
    if (pid_ <= 0) return;
    ::kill(pid_, sig);
    int status = 0;
    ::waitpid(pid_, &status, 0);
    pid_ = -1;
  }
  void signal(int sig) const { ::kill(pid_, sig); }
  // User and system CPU time of the process so far, in seconds.
  double cpuSeconds() const {
    std::ifstream in("/proc/" + std::to_string(pid_) + "/stat");
    std::string stat((std::istreambuf_iterator<char>(in)), {});
    std::istringstream fields(stat.substr(stat.rfind(')') + 2));
    std::string f;
    double ticks = 0;
    for (int i = 3; i <= 15 && fields >> f; ++i) {
      if (i == 14 || i == 15) ticks += std::stod(f);
    }
    return ticks / static_cast<double>(::sysconf(_SC_CLK_TCK));
  }
  int port() const { return port_; }
  const std::string& id() const { return id_; }

 private:
  std::string semmapd_, id_, store_, dir_;
  int lease_ms_, renew_ms_;
  int port_;
  pid_t pid_ = -1;
};

httplib::MultipartFormDataItems form(const dataset::FrameMessage& m, std::size_t n) {
  json meta = json::parse(m.meta);
  meta["stamp"] = 0.1 * static_cast<double>(n);
  httplib::MultipartFormDataItems items = {{"meta", meta.dump(), "", "application/json"},
                                           {"color", m.colour, "color.png", "image/png"},
                                           {"depth", m.depth, "depth.png", "image/png"}};
  if (!m.masks.empty()) items.push_back({"masks", m.masks, "masks.png", "image/png"});
  return items;
}

std::string createSession(int port, const std::string& name) {
  auto c = clientOf(port);
  auto r = c->Post("/v1/sessions", json{{"name", name}}.dump(), "application/json");
  if (!r || r->status != 201) {
    std::cerr << "cannot create a session: " << (r ? r->body : "no answer") << "\n";
    std::exit(1);
  }
  return json::parse(r->body)["id"];
}

// Posts frame n until a replica takes it (retrying 503s and refused connections, at most 60 s);
// the time it took.
double postUntilTaken(int port, const std::string& id, const dataset::FrameMessage& m,
                      std::size_t n) {
  const auto start = Clock::now();
  while (msSince(start) < 60000) {
    auto c = clientOf(port);
    auto r = c->Post(("/v1/sessions/" + id + "/frames").c_str(), form(m, n));
    if (r && (r->status == 201 || r->status == 409)) return msSince(start);
    if (r && r->status != 503) {
      std::cerr << "frame refused: " << r->status << " " << r->body << "\n";
      std::exit(1);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::cerr << "no replica took the frame within 60 s\n";
  std::exit(1);
}

}  // namespace

int main(int argc, char** argv) {
  std::string store;
  int runs = 10, frames = 40, queries = 1000, lease_ms = 10000, renew_ms = 2000;
  bool as_json = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has = i + 1 < argc;
    if (a == "--store" && has) {
      store = argv[++i];
    } else if (a == "--runs" && has) {
      runs = std::max(1, std::atoi(argv[++i]));
    } else if (a == "--frames" && has) {
      frames = std::max(4, std::atoi(argv[++i]));
    } else if (a == "--queries" && has) {
      queries = std::max(10, std::atoi(argv[++i]));
    } else if (a == "--lease-ms" && has) {
      lease_ms = std::atoi(argv[++i]);
    } else if (a == "--renew-ms" && has) {
      renew_ms = std::atoi(argv[++i]);
    } else if (a == "--json") {
      as_json = true;
    } else {
      std::cerr << "usage: semmap_bench_cluster --store postgresql://... [--runs 10] "
                   "[--frames 40] [--queries 1000] [--lease-ms 10000] [--renew-ms 2000] "
                   "[--json]\n";
      return 2;
    }
  }
  if (store.rfind("postgres", 0) != 0) {
    std::cerr << "semmap_bench_cluster needs --store postgresql://... (an empty database)\n";
    return 2;
  }
  // semmapd beside this program: build/bin/.
  const std::string semmapd =
      std::filesystem::read_symlink("/proc/self/exe").parent_path().string() + "/semmapd";
  const std::string tmp = "/tmp/semmap-bench-cluster-" + std::to_string(::getpid());
  const std::string seq_dir = tmp + "/seq";
  sim::RenderOptions render;
  const auto w = sim::writeSequence(seq_dir, sim::demoScene(), sim::demoTrajectory(12), render,
                                    sim::MaskDegradation{}, 7);
  if (!w.ok()) {
    std::cerr << w.error().message << "\n";
    return 1;
  }
  auto seq = dataset::openSequence(seq_dir);
  if (!seq.ok()) return 1;
  std::vector<dataset::FrameMessage> messages;
  for (std::size_t i = 0; i < seq->frames.size(); ++i) {
    auto m = dataset::frameMessage(*seq, i, {}, 0.1);
    if (!m.ok()) return 1;
    messages.push_back(*m);
  }
  auto frameAt = [&](std::size_t n) -> const dataset::FrameMessage& {
    return messages[n % messages.size()];
  };

  std::vector<std::unique_ptr<Replica>> fleet;
  for (int i = 0; i < 3; ++i) {
    fleet.push_back(std::make_unique<Replica>(semmapd, "b" + std::to_string(i + 1), store,
                                              tmp + "/r" + std::to_string(i + 1), lease_ms,
                                              renew_ms));
    if (!fleet.back()->start()) {
      std::cerr << "replica " << i + 1 << " did not start\n";
      return 1;
    }
  }

  // 1. Take-over after kill -9 and after SIGTERM of the owner (replica 1 or 2 in turn; the
  // next frame is posted to replica 3, which takes the session over).
  std::vector<double> after_kill, after_term;
  for (int run = 0; run < 2 * runs; ++run) {
    Replica& owner = *fleet[run % 2];
    const std::string id = createSession(owner.port(), "takeover " + std::to_string(run));
    for (std::size_t n = 0; n < 3; ++n) postUntilTaken(owner.port(), id, frameAt(n), n);
    const bool kill = run < runs;
    const auto start = Clock::now();
    owner.signal(kill ? SIGKILL : SIGTERM);
    postUntilTaken(fleet[2]->port(), id, frameAt(3), 3);
    (kill ? after_kill : after_term).push_back(msSince(start));
    owner.stop(SIGKILL);
    if (!owner.start()) return 1;
  }

  // 2. A query at the owner, and through a replica that forwards it.
  const std::string queried = createSession(fleet[0]->port(), "queried");
  for (std::size_t n = 0; n < messages.size(); ++n) {
    postUntilTaken(fleet[0]->port(), queried, frameAt(n), n);
  }
  auto timeQueries = [&](int port) {
    auto c = clientOf(port);
    std::vector<double> ms;
    const std::string path = "/v1/sessions/" + queried + "/objects";
    for (int q = 0; q < queries; ++q) {
      const auto t = Clock::now();
      auto r = c->Get(path.c_str());
      if (!r || r->status != 200) {
        std::cerr << "query failed\n";
        std::exit(1);
      }
      ms.push_back(msSince(t));
    }
    return stats(ms);
  };
  const Stats direct = timeQueries(fleet[0]->port());
  const Stats forwarded = timeQueries(fleet[1]->port());

  // 3. Four clients, four sessions, on 1, 2 and 3 replicas (sessions created round robin, each
  // client posting to its session's owner).
  json ingest = json::array();
  for (int replicas = 1; replicas <= 3; ++replicas) {
    std::vector<std::string> ids;
    std::vector<int> owner_of;
    for (int s = 0; s < 4; ++s) {
      owner_of.push_back(s % replicas);
      ids.push_back(createSession(fleet[s % replicas]->port(),
                                  "ingest " + std::to_string(replicas) + "-" + std::to_string(s)));
    }
    std::vector<double> cpu_before;
    for (auto& r : fleet) cpu_before.push_back(r->cpuSeconds());
    const auto start = Clock::now();
    std::vector<std::thread> clients;
    for (int s = 0; s < 4; ++s) {
      clients.emplace_back([&, s] {
        for (int n = 0; n < frames; ++n) {
          postUntilTaken(fleet[owner_of[s]]->port(), ids[s], frameAt(n), n);
        }
      });
    }
    for (auto& t : clients) t.join();
    const double wall = msSince(start) / 1000.0;
    json per_replica = json::array();
    for (int r = 0; r < replicas; ++r) {
      const int sessions = static_cast<int>(std::count(owner_of.begin(), owner_of.end(), r));
      const double cpu = fleet[r]->cpuSeconds() - cpu_before[r];
      per_replica.push_back({{"replica", fleet[r]->id()},
                             {"frames", sessions * frames},
                             {"cpu_ms_per_frame", 1000.0 * cpu / (sessions * frames)}});
    }
    ingest.push_back({{"replicas", replicas},
                      {"frames", 4 * frames},
                      {"seconds", wall},
                      {"frames_per_s", 4 * frames / wall},
                      {"per_replica", per_replica}});
  }

  const Stats kill = stats(after_kill);
  const Stats term = stats(after_term);
  const json out = {{"lease_ms", lease_ms},
                    {"renew_ms", renew_ms},
                    {"runs", runs},
                    {"takeover_after_kill9_ms", {{"p50", kill.p50}, {"max", kill.max}}},
                    {"takeover_after_sigterm_ms", {{"p50", term.p50}, {"max", term.max}}},
                    {"objects_query_ms",
                     {{"direct", {{"p50", direct.p50}, {"p99", direct.p99}}},
                      {"forwarded", {{"p50", forwarded.p50}, {"p99", forwarded.p99}}}}},
                    {"ingest", ingest}};
  if (as_json) {
    std::cout << out.dump(2) << "\n";
  } else {
    std::printf("lease %d ms, renewed every %d ms, %d runs\n", lease_ms, renew_ms, runs);
    std::printf("next frame after kill -9 of the owner: p50 %.0f ms, max %.0f ms\n", kill.p50,
                kill.max);
    std::printf("next frame after SIGTERM of the owner: p50 %.0f ms, max %.0f ms\n", term.p50,
                term.max);
    std::printf(
        "GET /objects at the owner: p50 %.2f ms, p99 %.2f ms; forwarded: p50 %.2f ms, "
        "p99 %.2f ms\n",
        direct.p50, direct.p99, forwarded.p50, forwarded.p99);
    for (const json& i : ingest) {
      std::printf("%d replica(s), 4 clients: %.1f frames/s;", i["replicas"].get<int>(),
                  i["frames_per_s"].get<double>());
      for (const json& r : i["per_replica"]) {
        std::printf(" %s %.1f ms CPU/frame", r["replica"].get<std::string>().c_str(),
                    r["cpu_ms_per_frame"].get<double>());
      }
      std::printf("\n");
    }
  }
  fleet.clear();
  std::filesystem::remove_all(tmp);
  return 0;
}
