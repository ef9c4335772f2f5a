// semmap-server: the HTTP service. This version serves 3D segmentation of posted frames and of
// the built-in synthetic demo.
//   semmap-server [--host 127.0.0.1] [--port 8080] [--token TOKEN] [--max-body-mb 64]
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <iostream>
#include <string>

// Eigen first: httplib.h pulls in <resolv.h>, whose `_res` macro breaks Eigen's headers.
#include "segment_api.h"
#include "semmap/core/class_registry.h"

#include <httplib.h>
#include <nlohmann/json.hpp>

namespace {

using nlohmann::json;
using semmap::server::Reply;

httplib::Server* g_server = nullptr;

void onSignal(int) {
  if (g_server != nullptr) g_server->stop();
}

void send(httplib::Response& res, const Reply& r) {
  res.status = r.status;
  res.set_content(r.body, "application/json");
}

// One structured log line per request.
void logRequest(const httplib::Request& req, const httplib::Response& res) {
  std::cout << json{{"msg", "request"},
                    {"method", req.method},
                    {"path", req.path},
                    {"status", res.status}}
                   .dump()
            << std::endl;
}

std::string field(const httplib::Request& req, const char* name) {
  return req.has_file(name) ? req.get_file_value(name).content : std::string();
}

constexpr const char* kIndex = R"(<!doctype html>
<html><head><meta charset="utf-8"><title>semmap</title></head>
<body><h1>semmap</h1>
<p>Semantic 3D mapping service. Endpoints of this version:</p>
<ul>
<li><code>GET /healthz</code></li>
<li><code>GET /v1/classes</code>: class names and colours</li>
<li><code>GET /v1/methods</code>: 3D segmentation methods</li>
<li><code>POST /v1/segment</code>: multipart form with <code>depth</code>, <code>intrinsics</code>,
<code>mask</code> + <code>instances</code> (or <code>rle_instances</code>), optional <code>colour</code> and <code>options</code></li>
<li><a href="/v1/demo/frames/0/segmentation"><code>GET /v1/demo/frames/{0..23}/segmentation?method=expansion</code></a>:
the built-in synthetic scene, segmented</li>
</ul></body></html>
)";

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
  server.set_payload_max_length(static_cast<std::size_t>(max_body_mb) * 1024 * 1024);
  server.set_logger(logRequest);
  server.set_pre_routing_handler([&token](const httplib::Request& req, httplib::Response& res) {
    if (token.empty() || req.path == "/healthz") return httplib::Server::HandlerResponse::Unhandled;
    if (req.get_header_value("Authorization") == "Bearer " + token) {
      return httplib::Server::HandlerResponse::Unhandled;
    }
    send(res,
         Reply{401, json{{"error",
                          {{"code", "unauthorized"}, {"message", "missing or wrong bearer token"}}}}
                        .dump()});
    return httplib::Server::HandlerResponse::Handled;
  });
  server.set_error_handler([](const httplib::Request&, httplib::Response& res) {
    if (!res.body.empty()) return;
    const std::string code = res.status == 404   ? "not_found"
                             : res.status == 413 ? "payload_too_large"
                                                 : "http_error";
    res.set_content(
        json{{"error", {{"code", code}, {"message", "HTTP " + std::to_string(res.status)}}}}.dump(),
        "application/json");
  });

  server.Get("/", [](const httplib::Request&, httplib::Response& res) {
    res.set_content(kIndex, "text/html");
  });
  server.Get("/healthz", [](const httplib::Request&, httplib::Response& res) {
    res.set_content(R"({"status":"ok"})", "application/json");
  });
  server.Get("/v1/classes", [](const httplib::Request&, httplib::Response& res) {
    json classes = json::array();
    for (const auto& [name, colour] : semmap::ClassRegistry{}.entries()) {
      classes.push_back({{"name", name}, {"colour", semmap::toHexColour(colour)}});
    }
    res.set_content(json{{"classes", classes}}.dump(), "application/json");
  });
  server.Get("/v1/methods", [](const httplib::Request&, httplib::Response& res) {
    json names = json::array();
    for (const char* n : semmap::kSegmenterNames) names.push_back(n);
    res.set_content(json{{"methods", names}}.dump(), "application/json");
  });
  server.Post("/v1/segment", [](const httplib::Request& req, httplib::Response& res) {
    if (!req.is_multipart_form_data()) {
      send(res,
           semmap::server::errorReply(semmap::makeError(
               semmap::ErrorCode::kUnsupported, "POST /v1/segment takes multipart/form-data")));
      return;
    }
    semmap::server::SegmentRequest r;
    r.colour = field(req, "colour");
    r.depth = field(req, "depth");
    r.mask = field(req, "mask");
    r.instances = field(req, "instances");
    r.rle_instances = field(req, "rle_instances");
    r.intrinsics = field(req, "intrinsics");
    r.options = field(req, "options");
    send(res, semmap::server::segment(r));
  });
  server.Get(R"(/v1/demo/frames/(\d+)/segmentation)", [](const httplib::Request& req,
                                                         httplib::Response& res) {
    const std::string method =
        req.has_param("method") ? req.get_param_value("method") : "expansion";
    send(res, semmap::server::demoSegmentation(std::atoi(req.matches[1].str().c_str()), method));
  });

  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
  if (!server.bind_to_port(host, port)) {
    std::cerr << json{{"msg", "cannot listen"}, {"host", host}, {"port", port}}.dump() << std::endl;
    return 1;
  }
  std::cout << json{{"msg", "listening"},
                    {"url", "http://" + host + ":" + std::to_string(port) + "/"}}
                   .dump()
            << std::endl;
  server.listen_after_bind();
  return 0;
}
