#include "http_server.h"

// Eigen first: httplib.h pulls in <resolv.h>, whose `_res` macro breaks Eigen's headers.
#include "segment_api.h"
#include "semmap/core/class_registry.h"

#include <httplib.h>
#include <nlohmann/json.hpp>

#include <iostream>

namespace semmap::server {

namespace {

using nlohmann::json;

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

void registerRoutes(httplib::Server& server, const HttpOptions& options) {
  server.set_payload_max_length(options.max_body_bytes);
  if (options.log_requests) server.set_logger(logRequest);
  server.set_pre_routing_handler([token = options.token](const httplib::Request& req,
                                                         httplib::Response& res) {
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
      send(res, errorReply(semmap::makeError(semmap::ErrorCode::kUnsupported,
                                             "POST /v1/segment takes multipart/form-data")));
      return;
    }
    SegmentRequest r;
    r.colour = field(req, "colour");
    r.depth = field(req, "depth");
    r.mask = field(req, "mask");
    r.instances = field(req, "instances");
    r.rle_instances = field(req, "rle_instances");
    r.intrinsics = field(req, "intrinsics");
    r.options = field(req, "options");
    send(res, segment(r));
  });
  server.Get(R"(/v1/demo/frames/(\d+)/segmentation)",
             [](const httplib::Request& req, httplib::Response& res) {
               const std::string method =
                   req.has_param("method") ? req.get_param_value("method") : "expansion";
               send(res, demoSegmentation(std::atoi(req.matches[1].str().c_str()), method));
             });
}

}  // namespace semmap::server
