// semmap-server: the HTTP service. This version serves 3D segmentation of posted frames and of
// the built-in synthetic demo (routes in proto/openapi.yaml).
//   semmap-server [--host 127.0.0.1] [--port 8080] [--token TOKEN] [--max-body-mb 64]
#include <csignal>
#include <cstdlib>
#include <iostream>
#include <string>

// Eigen first: httplib.h pulls in <resolv.h>, whose `_res` macro breaks Eigen's headers.
#include "http_server.h"
#include "segment_api.h"

#include <httplib.h>
#include <nlohmann/json.hpp>

namespace {

httplib::Server* g_server = nullptr;

void onSignal(int) {
  if (g_server != nullptr) g_server->stop();
}

}  // namespace

int main(int argc, char** argv) {
  std::string host = "127.0.0.1";
  int port = 8080;
  std::string token;
  long max_body_mb = 64;
  if (const char* env = std::getenv("SEMMAP_TOKEN")) token = env;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has = i + 1 < argc;
    if (a == "--host" && has) {
      host = argv[++i];
    } else if (a == "--port" && has) {
      port = std::atoi(argv[++i]);
    } else if (a == "--token" && has) {
      token = argv[++i];
    } else if (a == "--max-body-mb" && has) {
      max_body_mb = std::atol(argv[++i]);
    } else {
      std::cerr << "usage: semmap-server [--host 127.0.0.1] [--port 8080] [--token TOKEN] "
                   "[--max-body-mb 64]\n";
      return 2;
    }
  }
  if (port <= 0 || port > 65535 || max_body_mb <= 0 || max_body_mb > 4096) {
    std::cerr << "semmap-server: --port must be in [1, 65535] and --max-body-mb in [1, 4096]\n";
    return 2;
  }

  httplib::Server server;
  g_server = &server;
  semmap::server::HttpOptions http;
  http.token = token;
  http.max_body_bytes = static_cast<std::size_t>(max_body_mb) * 1024 * 1024;
  semmap::server::registerRoutes(server, http);

  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
  if (!server.bind_to_port(host, port)) {
    std::cerr << nlohmann::json{{"msg", "cannot listen"}, {"host", host}, {"port", port}}.dump()
              << std::endl;
    return 1;
  }
  std::cout << nlohmann::json{{"msg", "listening"},
                              {"url", "http://" + host + ":" + std::to_string(port) + "/"}}
                   .dump()
            << std::endl;
  server.listen_after_bind();
  return 0;
}
