#pragma once
// HAProxy with one of the configurations the project ships (packaging/haproxy/), as a child of
// the test. It listens on a socket the test opened (handed over as fd@3 in the variable that
// names the bind address), so no other test can take its port in between; stopped by PID, and
// by the kernel should the test die first. Needs HAProxy: tests skip without it, and fail
// without it when SEMMAP_REQUIRE_HAPROXY=1 (CI, whose install-deps.sh installs it).

#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <httplib.h>

namespace semmap::test {

inline std::string haproxyPath() {
  for (const char* p : {"/usr/sbin/haproxy", "/usr/bin/haproxy", "/usr/local/sbin/haproxy"}) {
    if (::access(p, X_OK) == 0) return p;
  }
  return "";
}

/// Whether HAProxy is here; a failure when it is not and SEMMAP_REQUIRE_HAPROXY=1.
inline bool haproxyOrSkip() {
  if (!haproxyPath().empty()) return true;
  const char* required = std::getenv("SEMMAP_REQUIRE_HAPROXY");
  if (required != nullptr && std::string(required) == "1") {
    ADD_FAILURE() << "SEMMAP_REQUIRE_HAPROXY=1 but no haproxy binary (scripts/install-deps.sh "
                     "installs it)";
  }
  return false;
}

class Haproxy {
 public:
  /// packaging/haproxy/`config` with `env` added to the environment and `bind_variable` set to
  /// the test's socket.
  Haproxy(std::filesystem::path dir, const std::string& config, std::vector<std::string> env,
          const std::string& bind_variable)
      : dir_(std::move(dir)) {
    const int listener = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t len = sizeof addr;
    if (listener < 0 || ::bind(listener, reinterpret_cast<sockaddr*>(&addr), len) != 0 ||
        ::listen(listener, 1024) != 0 ||
        ::getsockname(listener, reinterpret_cast<sockaddr*>(&addr), &len) != 0) {
      ADD_FAILURE() << "cannot open HAProxy's socket";
      return;
    }
    port_ = ntohs(addr.sin_port);
    // Everything the child needs is made before the fork.
    env.push_back(bind_variable + "=fd@3");
    for (char** e = environ; *e != nullptr; ++e) env.emplace_back(*e);
    std::vector<char*> envp;
    for (auto& e : env) envp.push_back(e.data());
    envp.push_back(nullptr);
    std::vector<std::string> args = {
        haproxyPath(), "-db", "-f",
        std::string(SEMMAP_SOURCE_DIR) + "/packaging/haproxy/" + config};
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    std::filesystem::create_directories(dir_);
    const int out = ::open((dir_ / "haproxy.log").c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    pid_ = ::fork();
    if (pid_ == 0) {
      ::prctl(PR_SET_PDEATHSIG, SIGKILL);
      if (out >= 0) {
        ::dup2(out, 1);
        ::dup2(out, 2);
      }
      ::dup2(listener, 3);  // dup2 clears close-on-exec
      ::execve(argv[0], argv.data(), envp.data());
      ::_exit(127);
    }
    if (out >= 0) ::close(out);
    ::close(listener);
  }
  ~Haproxy() { stop(); }
  Haproxy(Haproxy&& o) noexcept
      : dir_(std::move(o.dir_)), port_(o.port_), pid_(std::exchange(o.pid_, -1)) {}
  Haproxy(const Haproxy&) = delete;
  Haproxy& operator=(const Haproxy&) = delete;
  Haproxy& operator=(Haproxy&&) = delete;

  /// Waits (at most 20 s) until /healthz answers 200 through HAProxy.
  bool ready() {
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (pid_ > 0 && std::chrono::steady_clock::now() < until) {
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return false;
      }
      httplib::Client c("127.0.0.1", port_);
      c.set_connection_timeout(1, 0);
      auto r = c.Get("/healthz");
      if (r && r->status == 200) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return false;
  }
  void stop() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGTERM);
    int status = 0;
    ::waitpid(pid_, &status, 0);
    pid_ = -1;
  }
  httplib::Client client() const {
    httplib::Client c("127.0.0.1", port_);
    c.set_connection_timeout(5, 0);
    c.set_read_timeout(60, 0);
    return c;
  }
  int port() const { return port_; }
  std::string log() const {
    std::ifstream in(dir_ / "haproxy.log");
    return std::string(std::istreambuf_iterator<char>(in), {});
  }

 private:
  std::filesystem::path dir_;
  int port_ = 0;
  pid_t pid_ = -1;
};

}  // namespace semmap::test
