// semmapd: the semantic mapping service (routes in proto/openapi.yaml, options in the README).
#include <pthread.h>
#include <signal.h>

#include <chrono>
#include <cstdlib>
#include <iostream>
#include <string>
#include <thread>

// Eigen first: httplib.h pulls in <resolv.h>, whose `_res` macro breaks Eigen's headers.
#include "app/service.h"
#include "config.h"
#include "http/server.h"
#include "store/copy_store.h"
#include "store/open_store.h"

#include <httplib.h>
#include <nlohmann/json.hpp>

namespace {

void log(const nlohmann::json& line) { std::cout << line.dump() << std::endl; }

// semmapd copy-store --from STORE --to STORE: 0 when every session is in the target and equal,
// 1 when one was refused or the copy failed, 2 on bad arguments.
int copyStore(const std::vector<std::string>& args) {
  std::string from;
  std::string to;
  for (std::size_t i = 0; i + 1 < args.size(); i += 2) {
    if (args[i] == "--from") {
      from = args[i + 1];
    } else if (args[i] == "--to") {
      to = args[i + 1];
    } else {
      from.clear();
      break;
    }
  }
  if (args.size() != 4 || from.empty() || to.empty()) {
    std::cerr << "usage: semmapd copy-store --from STORE --to STORE (sqlite:PATH or "
                 "postgresql://...)\n";
    return 2;
  }
  for (const std::string& spec : {from, to}) {
    if (auto st = semmap::server::checkStoreSpec(spec); !st.ok()) {
      std::cerr << "semmapd copy-store: " << st.error().message << "\n";
      return 2;
    }
  }
  using semmap::server::describeStore;
  auto source = semmap::server::openStore(from, "", semmap::server::SyncMode::kFull);
  if (!source.ok()) {
    log({{"msg", "cannot open the source"},
         {"store", describeStore(from, "")},
         {"error", source.error().message}});
    return 1;
  }
  auto target = semmap::server::openStore(to, "", semmap::server::SyncMode::kFull);
  if (!target.ok()) {
    log({{"msg", "cannot open the target"},
         {"store", describeStore(to, "")},
         {"error", target.error().message}});
    return 1;
  }
  auto report = semmap::server::copyStore(
      **source, **target, [](const std::string& what, const semmap::server::SessionRow& row) {
        log({{"msg", what}, {"session", row.id}, {"name", row.name}, {"frames", row.frames}});
      });
  if (!report.ok()) {
    log({{"msg", "copy refused"}, {"error", report.error().message}});
    return 1;
  }
  log({{"msg", "done"},
       {"from", describeStore(from, "")},
       {"to", describeStore(to, "")},
       {"sessions_copied", report->copied},
       {"sessions_same", report->same},
       {"frames_copied", report->frames}});
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc > 1 && std::string(argv[1]) == "copy-store") {
    return copyStore(std::vector<std::string>(argv + 2, argv + argc));
  }
  bool help = false;
  auto config = semmap::server::parseConfig(std::vector<std::string>(argv + 1, argv + argc), help);
  if (!config.ok()) {
    std::cerr << "semmapd: " << config.error().message << "\n\n" << semmap::server::usage();
    return 2;
  }
  if (help) {
    std::cout << semmap::server::usage();
    return 0;
  }

  // SIGTERM and SIGINT are taken by one thread with sigwait, never by a handler, so that the
  // shutdown may lock and log. Blocked before any other thread starts, so all inherit the mask.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGTERM);
  sigaddset(&stop_signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  signal(SIGPIPE, SIG_IGN);

  // OpenCV refuses images beyond this many pixels before allocating them: the limit also holds
  // for formats whose size is known only to the decoder (JPEG, TIFF). A value set by the
  // operator's environment stays.
  setenv("OPENCV_IO_MAX_IMAGE_PIXELS",
         std::to_string(config->service.limits.max_image_pixels).c_str(), 0);

  const auto opened_at = std::chrono::steady_clock::now();
  auto service = semmap::server::Service::open(config->service);
  if (!service.ok()) {
    log({{"msg", "cannot start"}, {"error", service.error().message}});
    return 1;
  }
  const auto sessions = (*service)->listSessions().sessions.size();
  log({{"msg", "store opened"},
       {"data_dir", config->service.data_dir},
       {"store", semmap::server::describeStore(config->service.store, config->service.data_dir)},
       {"sessions", sessions},
       {"ms",
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - opened_at)
            .count()}});

  if (!config->web_root) {
    config->http.web_root = semmap::server::defaultWebRoot();
  } else if (*config->web_root != "none") {
    config->http.web_root = *config->web_root;
  }

  httplib::Server server;
  semmap::server::registerRoutes(server, **service, config->http);
  int port = config->port;
  if (port == 0) {
    port = server.bind_to_any_port(config->host);
  } else if (!server.bind_to_port(config->host, port)) {
    port = -1;
  }
  if (port <= 0) {
    log({{"msg", "cannot listen"}, {"host", config->host}, {"port", config->port}});
    return 1;
  }

  std::thread stopper([&] {
    int sig = 0;
    sigwait(&stop_signals, &sig);
    log({{"msg", "stopping"}, {"signal", sig == SIGTERM ? "SIGTERM" : "SIGINT"}});
    // New frames get 503 and event streams end; frames already admitted finish and are stored.
    (*service)->stop();
    (*service)->drain(std::chrono::seconds(30));
    // A replica's leases end now: its sessions move at the next request, not at their expiry.
    // Requests for them that reach this replica meanwhile are forwarded to the new owners.
    (*service)->handOff();
    server.stop();
  });
  log({{"msg", "listening"},
       {"url", "http://" + config->host + ":" + std::to_string(port) + "/"},
       {"auth", config->http.token.empty() ? "none" : "bearer"},
       {"viewer", config->http.web_root.empty() ? nlohmann::json(nullptr)
                                                : nlohmann::json(config->http.web_root)}});
  server.listen_after_bind();
  if (server.is_running()) server.stop();
  // listen_after_bind() returns only after stop(); if it failed on its own, wake the stopper.
  pthread_kill(stopper.native_handle(), SIGTERM);
  stopper.join();
  log({{"msg", "stopped"}});
  return 0;
}
