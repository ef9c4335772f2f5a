#pragma once
// Servers for the tests: InProcessServer runs the service and its routes on a thread of the
// test; Daemon runs the real semmapd binary as a child process, to stop, kill and restart.

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "test_util.h"

// Eigen first: httplib.h pulls in <resolv.h>, whose `_res` macro breaks Eigen's headers.
#include "app/service.h"
#include "http/server.h"
#include "semmap/dataset/frame_message.h"
#include "semmap/sim/scene.h"

#include <httplib.h>
#include <nlohmann/json.hpp>

namespace semmap::test {

/// The service and its routes on loopback, on a free port, in this process.
class InProcessServer {
 public:
  explicit InProcessServer(server::HttpOptions http = {}, server::ServiceOptions service = {})
      : dir_(uniqueTempDir("semmap-inprocess")) {
    http.log_requests = false;
    service.data_dir = (dir_ / "data").string();
    auto s = server::Service::open(service);
    EXPECT_TRUE(s.ok()) << s.error().message;
    service_ = std::move(*s);
    server::registerRoutes(server_, *service_, http);
    port_ = server_.bind_to_any_port("127.0.0.1");
    thread_ = std::thread([this] { server_.listen_after_bind(); });
    while (!server_.is_running()) std::this_thread::yield();
  }
  ~InProcessServer() {
    service_->stop();
    server_.stop();
    thread_.join();
    service_.reset();
    std::filesystem::remove_all(dir_);
  }
  // A localization takes tens of seconds on the sanitized build, and more on a loaded machine:
  // the clients of the tests wait up to 5 minutes for an answer.
  httplib::Client client() const {
    httplib::Client c("127.0.0.1", port_);
    c.set_read_timeout(300, 0);
    return c;
  }
  int port() const { return port_; }
  server::Service& service() { return *service_; }
  /// The SQLite file of the service's store.
  std::string databasePath() const { return (dir_ / "data" / "semmap.db").string(); }

 private:
  std::filesystem::path dir_;
  std::unique_ptr<server::Service> service_;
  httplib::Server server_;
  int port_ = 0;
  std::thread thread_;
};

/// The semmapd binary as a child process with its own data directory (kept across restarts).
class Daemon {
 public:
  explicit Daemon(std::filesystem::path data_dir, std::vector<std::string> args = {})
      : data_dir_(std::move(data_dir)), args_(std::move(args)) {}
  ~Daemon() {
    if (pid_ > 0) stop(SIGKILL);
  }

  /// Starts semmapd on a free port and waits until it answers /healthz.
  void start() {
    const std::string log = (data_dir_ / "semmapd.log").string();
    std::filesystem::create_directories(data_dir_);
    const auto log_size = std::filesystem::exists(log) ? std::filesystem::file_size(log) : 0;
    // Everything the child needs is made before the fork: the test's other threads may hold
    // the allocator's locks at that moment.
    std::vector<std::string> argv = {
        SEMMAPD_PATH,     "--port", "0", "--data-dir", (data_dir_ / "db").string(),
        "--log-requests", "false"};
    argv.insert(argv.end(), args_.begin(), args_.end());
    std::vector<char*> exec_argv;
    for (auto& a : argv) exec_argv.push_back(a.data());
    exec_argv.push_back(nullptr);
    const int out = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    pid_ = ::fork();
    ASSERT_GE(pid_, 0);
    if (pid_ == 0) {
      // Gone with the test, should it die before it stops semmapd.
      ::prctl(PR_SET_PDEATHSIG, SIGKILL);
      if (out >= 0) {
        ::dup2(out, 1);
        ::dup2(out, 2);
      }
      ::execv(exec_argv[0], exec_argv.data());
      ::_exit(127);
    }
    if (out >= 0) ::close(out);
    // The port is in the "listening" line of the log.
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    port_ = 0;
    while (port_ == 0 && std::chrono::steady_clock::now() < until) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      std::ifstream in(log);
      in.seekg(static_cast<std::streamoff>(log_size));
      std::string line;
      while (std::getline(in, line)) {
        const auto j = nlohmann::json::parse(line, nullptr, false);
        if (j.is_object() && j.value("msg", "") == "listening") {
          const std::string url = j["url"];
          port_ = std::stoi(url.substr(url.rfind(':') + 1));
        }
      }
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        FAIL() << "semmapd exited at start; its log:\n" << logText();
      }
    }
    ASSERT_NE(port_, 0) << "semmapd did not start; its log:\n" << logText();
    auto c = client();
    auto r = c.Get("/healthz");
    ASSERT_TRUE(r) << logText();
  }

  /// Sends `sig` and waits for the process; returns its exit status (or 128 + signal).
  int stop(int sig = SIGTERM) {
    if (pid_ <= 0) return -1;
    ::kill(pid_, sig);
    int status = 0;
    ::waitpid(pid_, &status, 0);
    pid_ = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }

  httplib::Client client() const {
    httplib::Client c("127.0.0.1", port_);
    c.set_read_timeout(300, 0);
    c.set_connection_timeout(5, 0);
    return c;
  }
  /// A client that can be replaced after a restart.
  std::unique_ptr<httplib::Client> newClient() const {
    auto c = std::make_unique<httplib::Client>("127.0.0.1", port_);
    c->set_read_timeout(300, 0);
    c->set_connection_timeout(5, 0);
    return c;
  }
  int port() const { return port_; }
  pid_t pid() const { return pid_; }
  std::string dbPath() const { return (data_dir_ / "db" / "semmap.db").string(); }
  std::string logText() const {
    std::ifstream in(data_dir_ / "semmapd.log");
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }

 private:
  std::filesystem::path data_dir_;
  std::vector<std::string> args_;
  pid_t pid_ = -1;
  int port_ = 0;
};

/// The multipart form of a recorded frame.
inline httplib::MultipartFormDataItems frameForm(const dataset::FrameMessage& m) {
  httplib::MultipartFormDataItems items = {{"meta", m.meta, "", "application/json"},
                                           {"color", m.colour, "color.png", "image/png"},
                                           {"depth", m.depth, "depth.png", "image/png"}};
  if (!m.masks.empty()) items.push_back({"masks", m.masks, "masks.png", "image/png"});
  return items;
}

/// The form with part `name` replaced by `content` (added when absent), or removed when
/// `content` is nullptr.
inline httplib::MultipartFormDataItems withPart(httplib::MultipartFormDataItems items,
                                                const std::string& name,
                                                const std::string* content) {
  bool found = false;
  for (auto it = items.begin(); it != items.end();) {
    if (it->name == name) {
      found = true;
      if (content == nullptr) {
        it = items.erase(it);
        continue;
      }
      it->content = *content;
    }
    ++it;
  }
  if (!found && content != nullptr) items.push_back({name, *content, name, ""});
  return items;
}

/// Whether the body is {"error": {"code": string, "message": string}}.
inline bool isApiError(const std::string& body) {
  const auto j = nlohmann::json::parse(body, nullptr, false);
  return j.is_object() && j.contains("error") && j["error"].is_object() &&
         j["error"].contains("code") && j["error"]["code"].is_string() &&
         j["error"].contains("message") && j["error"]["message"].is_string();
}

/// A synthetic recorded sequence of the demo scene (frames x 320 x 240), written once per test
/// program into a temporary folder.
inline const dataset::Sequence& syntheticSequence() {
  // Removed when the test program ends.
  struct Folder {
    std::filesystem::path path = uniqueTempDir("semmap-synthetic-seq");
    ~Folder() { std::filesystem::remove_all(path); }
  };
  static const Folder folder;
  static const dataset::Sequence seq = [] {
    const auto& dir = folder.path;
    sim::RenderOptions r;
    r.intrinsics = PinholeIntrinsics{320, 240, 267.6, 269.6, 160.0, 123.8};
    const auto poses = sim::demoTrajectory(12);
    const auto w =
        sim::writeSequence(dir.string(), sim::demoScene(), poses, r, sim::MaskDegradation{}, 7);
    EXPECT_TRUE(w.ok()) << w.error().message;
    auto s = dataset::openSequence(dir.string());
    EXPECT_TRUE(s.ok()) << s.error().message;
    return *s;
  }();
  return seq;
}

/// The synthetic sequence's frames as the API takes them, 0.1 s apart.
inline std::vector<dataset::FrameMessage> syntheticFrames() {
  const dataset::Sequence& seq = syntheticSequence();
  std::vector<dataset::FrameMessage> frames;
  for (std::size_t i = 0; i < seq.frames.size(); ++i) {
    auto m = dataset::frameMessage(seq, i, {}, 0.1);
    EXPECT_TRUE(m.ok()) << m.error().message;
    if (m.ok()) frames.push_back(*m);
  }
  return frames;
}

}  // namespace semmap::test
