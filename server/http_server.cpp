#include "http_server.h"

// Eigen first: httplib.h pulls in <resolv.h>, whose `_res` macro breaks Eigen's headers.
#include "segment_api.h"
#include "semmap/core/class_registry.h"
#include "service.h"

#include <httplib.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <functional>
#include <iostream>
#include <map>
#include <memory>

namespace semmap::server {

using namespace proto;  // the API's JSON forms

namespace {

using nlohmann::json;
using Params = std::map<std::string, std::string>;
using Handler = std::function<void(const httplib::Request&, httplib::Response&, const Params&)>;

struct Route {
  const char* method;
  const char* path;  // OpenAPI template: {name} is one path segment
  Handler handler;
};

void sendError(httplib::Response& res, int status, const std::string& code,
               const std::string& message) {
  res.status = status;
  res.set_content(dumpSafe(json{{"error", {{"code", code}, {"message", message}}}}),
                  "application/json");
  if (status == 503) res.set_header("Retry-After", "1");
}

void sendError(httplib::Response& res, const Error& e) {
  sendError(res, httpStatus(e.code), errorCodeName(e.code), e.message);
}

void send(httplib::Response& res, const Result<json>& r, int status = 200) {
  if (!r.ok()) return sendError(res, r.error());
  res.status = status;
  res.set_content(dumpSafe(*r), "application/json");
}

void send(httplib::Response& res, const Status& s, int status = 204) {
  if (!s.ok()) return sendError(res, s.error());
  res.status = status;
}

// 201 with the new session's address.
void sendCreated(httplib::Response& res, const Result<json>& r) {
  if (r.ok()) res.set_header("Location", "/v1/sessions/" + (*r)["id"].get<std::string>());
  send(res, r, 201);
}

void sendReply(httplib::Response& res, const Reply& r) {
  res.status = r.status;
  res.set_content(r.body, "application/json");
}

std::string field(const httplib::Request& req, const char* name) {
  return req.has_file(name) ? req.get_file_value(name).content : std::string();
}

std::string param(const httplib::Request& req, const char* name) {
  return req.has_param(name) ? req.get_param_value(name) : std::string();
}

bool isJson(const httplib::Request& req) {
  const std::string type = req.get_header_value("Content-Type");
  return type.rfind("application/json", 0) == 0;
}

// The JSON body of a request, or an error already sent.
std::optional<json> jsonBody(const httplib::Request& req, httplib::Response& res) {
  if (!isJson(req)) {
    sendError(res, 415, "unsupported", "the body must be application/json");
    return std::nullopt;
  }
  json j = parseRequestJson(req.body);
  if (j.is_discarded()) {
    sendError(res, 400, "invalid_argument",
              "the body is not valid JSON (or nested deeper than 64 levels)");
    return std::nullopt;
  }
  return j;
}

Result<std::uint32_t> parseCount(const std::string& text, const std::string& name) {
  if (text.empty() || text.size() > 10 ||
      text.find_first_not_of("0123456789") != std::string::npos ||
      std::stoull(text) > 0xFFFFFFFFull) {
    return makeError(ErrorCode::kInvalidArgument, name + " must be a non-negative integer");
  }
  return static_cast<std::uint32_t>(std::stoull(text));
}

Result<float> parseFraction(const std::string& text, const std::string& name) {
  if (text.empty()) return 0.0f;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end != text.c_str() + text.size() || !(v >= 0.0 && v <= 1.0)) {
    return makeError(ErrorCode::kInvalidArgument, name + " must be a number in [0, 1]");
  }
  return static_cast<float>(v);
}

Result<std::optional<Eigen::Vector3f>> optionalPoint(const httplib::Request& req,
                                                     const char* name) {
  if (!req.has_param(name)) return std::optional<Eigen::Vector3f>();
  auto p = parsePoint(req.get_param_value(name), name);
  if (!p.ok()) return p.error();
  return std::optional<Eigen::Vector3f>(*p);
}

Result<std::optional<Aabb>> optionalBox(const httplib::Request& req) {
  if (!req.has_param("box")) return std::optional<Aabb>();
  auto b = parseBox(req.get_param_value("box"), "box");
  if (!b.ok()) return b.error();
  return std::optional<Aabb>(*b);
}

// The viewer's voxel pages: at most this many cells each unless `limit` says fewer.
constexpr std::uint32_t kDefaultPageCells = 1u << 18;
constexpr std::uint32_t kMaxPageCells = 1u << 20;

// `after` (a page's "next" cursor, a packed cell key) and `limit` of format=voxels.
Result<std::pair<std::optional<std::uint64_t>, std::size_t>> pageParameters(
    const httplib::Request& req) {
  std::optional<std::uint64_t> after;
  if (req.has_param("after")) {
    const std::string text = param(req, "after");
    // Packed keys use 63 bits: 19 digits at most, below 2^63.
    if (text.empty() || text.size() > 19 ||
        text.find_first_not_of("0123456789") != std::string::npos ||
        std::stoull(text) >= (std::uint64_t{1} << 63)) {
      return makeError(ErrorCode::kInvalidArgument,
                       "after must be the \"next\" cursor of an earlier page");
    }
    after = std::stoull(text);
  }
  std::uint32_t limit = kDefaultPageCells;
  if (req.has_param("limit")) {
    auto l = parseCount(param(req, "limit"), "limit");
    if (!l.ok()) return l.error();
    if (*l < 1 || *l > kMaxPageCells) {
      return makeError(ErrorCode::kInvalidArgument,
                       "limit must be in [1, " + std::to_string(kMaxPageCells) + "]");
    }
    limit = *l;
  }
  return std::pair{after, static_cast<std::size_t>(limit)};
}

// Compares in time independent of where the strings differ, so that the token cannot be guessed
// byte by byte from response times.
bool sameSecret(const std::string& a, const std::string& b) {
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  for (std::size_t i = 0; i < b.size(); ++i) {
    diff |= static_cast<unsigned char>((i < a.size() ? a[i] : 0) ^ b[i]);
  }
  return diff == 0;
}

constexpr const char* kIndex = R"(<!doctype html>
<html><head><meta charset="utf-8"><title>semmap</title></head>
<body><h1>semmap</h1>
<p>Semantic 3D mapping service. The API is under <code>/v1</code>; its contract is
<code>proto/openapi.yaml</code>. A few places to start:</p>
<ul>
<li><a href="/v1/sessions"><code>GET /v1/sessions</code></a>: the sessions and their counters</li>
<li><a href="/v1/classes"><code>GET /v1/classes</code></a>: class names and default colours</li>
<li><a href="/metrics"><code>GET /metrics</code></a>: Prometheus metrics</li>
<li><a href="/v1/demo/frames/0/segmentation"><code>GET /v1/demo/frames/{0..23}/segmentation</code></a>:
the built-in synthetic scene, segmented</li>
</ul>
<p>The web viewer is not served: this server has no built viewer (build the target
<code>semmap_web</code>, which needs node and npm, or give <code>--web-root</code>).</p>
</body></html>
)";

std::vector<Route> routes(Service* svc) {
  using Req = httplib::Request;
  using Res = httplib::Response;
  std::vector<Route> r;
  r.push_back({"GET", "/",
               [](const Req&, Res& res, const Params&) { res.set_content(kIndex, "text/html"); }});
  r.push_back({"GET", "/healthz", [](const Req&, Res& res, const Params&) {
                 res.set_content(R"({"status":"ok"})", "application/json");
               }});
  r.push_back({"GET", "/metrics", [svc](const Req&, Res& res, const Params&) {
                 res.set_content(svc->renderMetrics(), "text/plain; version=0.0.4");
               }});
  r.push_back({"GET", "/v1/classes", [](const Req&, Res& res, const Params&) {
                 json classes = json::array();
                 for (const auto& [name, colour] : ClassRegistry{}.entries()) {
                   classes.push_back({{"name", name}, {"colour", toHexColour(colour)}});
                 }
                 res.set_content(json{{"classes", classes}}.dump(), "application/json");
               }});
  r.push_back({"GET", "/v1/methods", [](const Req&, Res& res, const Params&) {
                 json names = json::array();
                 for (const char* n : kSegmenterNames) names.push_back(n);
                 res.set_content(json{{"methods", names}}.dump(), "application/json");
               }});
  r.push_back({"POST", "/v1/segment", [](const Req& req, Res& res, const Params&) {
                 if (!req.is_multipart_form_data()) {
                   return sendError(res, 415, "unsupported",
                                    "POST /v1/segment takes multipart/form-data");
                 }
                 SegmentRequest s;
                 s.colour = req.has_file("color") ? field(req, "color") : field(req, "colour");
                 s.depth = field(req, "depth");
                 s.mask = field(req, "mask");
                 s.instances = field(req, "instances");
                 s.rle_instances = field(req, "rle_instances");
                 s.intrinsics = field(req, "intrinsics");
                 s.options = field(req, "options");
                 sendReply(res, segment(s));
               }});
  r.push_back({"GET", "/v1/demo/frames/{frame}/segmentation",
               [](const Req& req, Res& res, const Params& p) {
                 auto index = parseCount(p.at("frame"), "frame");
                 if (!index.ok()) return sendError(res, index.error());
                 const std::string method =
                     req.has_param("method") ? req.get_param_value("method") : "expansion";
                 sendReply(res, demoSegmentation(static_cast<int>(*index), method));
               }});

  r.push_back({"POST", "/v1/sessions", [svc](const Req& req, Res& res, const Params&) {
                 if (auto body = jsonBody(req, res)) sendCreated(res, svc->createSession(*body));
               }});
  r.push_back(
      {"POST", "/v1/sessions/{id}/replay", [svc](const Req& req, Res& res, const Params& p) {
         if (auto body = jsonBody(req, res)) {
           sendCreated(res, svc->replaySession(p.at("id"), *body));
         }
       }});
  r.push_back({"GET", "/v1/sessions", [svc](const Req&, Res& res, const Params&) {
                 send(res, Result<json>(svc->listSessions()));
               }});
  r.push_back({"GET", "/v1/sessions/{id}", [svc](const Req&, Res& res, const Params& p) {
                 send(res, svc->session(p.at("id")));
               }});
  r.push_back({"DELETE", "/v1/sessions/{id}", [svc](const Req&, Res& res, const Params& p) {
                 send(res, svc->deleteSession(p.at("id")));
               }});
  r.push_back(
      {"PUT", "/v1/sessions/{id}/transforms", [svc](const Req& req, Res& res, const Params& p) {
         if (auto body = jsonBody(req, res)) send(res, svc->putStatics(p.at("id"), *body));
       }});
  r.push_back({"GET", "/v1/sessions/{id}/transforms", [svc](const Req&, Res& res, const Params& p) {
                 send(res, svc->statics(p.at("id")));
               }});
  r.push_back({"PUT", "/v1/sessions/{id}/grid", [svc](const Req& req, Res& res, const Params& p) {
                 if (!req.is_multipart_form_data()) {
                   return sendError(res, 415, "unsupported",
                                    "the grid is multipart/form-data with parts yaml and image");
                 }
                 const std::string yaml = field(req, "yaml");
                 const std::string image = field(req, "image");
                 if (yaml.empty() || image.empty()) {
                   return sendError(res, 400, "invalid_argument",
                                    "the grid needs the parts \"yaml\" (map_server YAML) and "
                                    "\"image\" (PGM or PNG)");
                 }
                 send(res, svc->putGrid(p.at("id"), yaml, image));
               }});
  r.push_back({"GET", "/v1/sessions/{id}/grid", [svc](const Req& req, Res& res, const Params& p) {
                 auto g = svc->grid(p.at("id"));
                 if (!g.ok()) return sendError(res, g.error());
                 const std::string part = param(req, "part");
                 if (part.empty() || part == "yaml") {
                   res.set_content(g->first, "application/yaml");
                 } else if (part == "image") {
                   res.set_content(g->second, "image/x-portable-graymap");
                 } else {
                   sendError(res, 400, "invalid_argument", "part must be yaml or image");
                 }
               }});
  r.push_back(
      {"POST", "/v1/sessions/{id}/frames", [svc](const Req& req, Res& res, const Params& p) {
         if (!req.is_multipart_form_data()) {
           return sendError(res, 415, "unsupported",
                            "a frame is multipart/form-data with the parts meta, color, "
                            "depth (or cloud) and masks");
         }
         FrameParts parts;
         parts.meta = field(req, "meta");
         parts.colour = req.has_file("color") ? field(req, "color") : field(req, "colour");
         parts.depth = field(req, "depth");
         parts.cloud = field(req, "cloud");
         parts.masks = field(req, "masks");
         send(res, svc->postFrame(p.at("id"), parts), 201);
       }});
  r.push_back({"GET", "/v1/sessions/{id}/frames", [svc](const Req& req, Res& res, const Params& p) {
                 auto after =
                     parseCount(req.has_param("after") ? param(req, "after") : "0", "after");
                 auto limit =
                     parseCount(req.has_param("limit") ? param(req, "limit") : "100", "limit");
                 if (!after.ok()) return sendError(res, after.error());
                 if (!limit.ok()) return sendError(res, limit.error());
                 send(res, svc->frames(p.at("id"), *after, *limit));
               }});
  r.push_back(
      {"GET", "/v1/sessions/{id}/frames/{sequence}", [svc](const Req&, Res& res, const Params& p) {
         auto seq = parseCount(p.at("sequence"), "sequence");
         if (!seq.ok()) return sendError(res, seq.error());
         send(res, svc->frame(p.at("id"), *seq));
       }});
  r.push_back({"GET", "/v1/sessions/{id}/trajectory", [svc](const Req&, Res& res, const Params& p) {
                 send(res, svc->trajectory(p.at("id")));
               }});
  r.push_back({"GET", "/v1/sessions/{id}/map", [svc](const Req& req, Res& res, const Params& p) {
                 ExportFilter filter;
                 if (req.has_param("class")) filter.class_name = param(req, "class");
                 auto box = optionalBox(req);
                 if (!box.ok()) return sendError(res, box.error());
                 filter.region = *box;
                 if (req.has_param("min_probability")) {
                   auto m = parseFraction(param(req, "min_probability"), "min_probability");
                   if (!m.ok()) return sendError(res, m.error());
                   filter.min_probability = *m;
                 }
                 const std::string format = req.has_param("format") ? param(req, "format") : "json";
                 auto out = [&]() -> Result<MapExport> {
                   if (format != "voxels") return svc->exportMap(p.at("id"), format, filter);
                   auto page = pageParameters(req);
                   if (!page.ok()) return page.error();
                   return svc->exportVoxels(p.at("id"), filter, page->first, page->second);
                 }();
                 if (!out.ok()) return sendError(res, out.error());
                 res.set_header("X-Semmap-Cells", std::to_string(out->cells));
                 res.set_content(std::move(out->bytes), out->content_type);
               }});
  r.push_back({"PUT", "/v1/sessions/{id}/map", [svc](const Req& req, Res& res, const Params& p) {
                 if (req.get_header_value("Content-Type").rfind("application/octet-stream", 0) !=
                     0) {
                   return sendError(res, 415, "unsupported",
                                    "the map is the bytes of a .ot or .bt file, sent as "
                                    "application/octet-stream");
                 }
                 auto cls = checkClassName(
                     req.has_param("default_class") ? param(req, "default_class") : "unknown",
                     "default_class");
                 if (!cls.ok()) return sendError(res, cls.error());
                 send(res, svc->importMap(p.at("id"), req.body, *cls));
               }});
  r.push_back(
      {"GET", "/v1/sessions/{id}/objects", [svc](const Req& req, Res& res, const Params& p) {
         ObjectFilter filter;
         if (req.has_param("class")) filter.class_name = param(req, "class");
         auto box = optionalBox(req);
         if (!box.ok()) return sendError(res, box.error());
         filter.region = *box;
         auto m = parseFraction(param(req, "min_confidence"), "min_confidence");
         if (!m.ok()) return sendError(res, m.error());
         filter.min_confidence = *m;
         send(res, svc->objects(p.at("id"), filter));
       }});
  r.push_back(
      {"GET", "/v1/sessions/{id}/objects/{object}", [svc](const Req&, Res& res, const Params& p) {
         auto id = parseCount(p.at("object"), "object");
         if (!id.ok()) return sendError(res, id.error());
         send(res, svc->object(p.at("id"), *id));
       }});
  r.push_back(
      {"GET", "/v1/sessions/{id}/nearest", [svc](const Req& req, Res& res, const Params& p) {
         if (param(req, "class").empty()) {
           return sendError(res, 400, "invalid_argument", "the class parameter is required");
         }
         auto from = optionalPoint(req, "from");
         if (!from.ok()) return sendError(res, from.error());
         auto m = parseFraction(param(req, "min_confidence"), "min_confidence");
         if (!m.ok()) return sendError(res, m.error());
         send(res, svc->nearest(p.at("id"), param(req, "class"), *from, *m));
       }});
  r.push_back({"GET", "/v1/sessions/{id}/goal", [svc](const Req& req, Res& res, const Params& p) {
                 std::uint32_t object = 0;
                 if (req.has_param("object")) {
                   auto o = parseCount(param(req, "object"), "object");
                   if (!o.ok()) return sendError(res, o.error());
                   object = *o;
                 }
                 if (object == 0 && param(req, "class").empty()) {
                   return sendError(res, 400, "invalid_argument",
                                    "give the class parameter or an object id");
                 }
                 auto from = optionalPoint(req, "from");
                 if (!from.ok()) return sendError(res, from.error());
                 send(res, svc->goal(p.at("id"), param(req, "class"), object, *from));
               }});
  r.push_back({"GET", "/v1/sessions/{id}/at", [svc](const Req& req, Res& res, const Params& p) {
                 if (!req.has_param("point")) {
                   return sendError(res, 400, "invalid_argument",
                                    "the point parameter (x,y,z in the map frame) is required");
                 }
                 auto point = parsePoint(param(req, "point"), "point");
                 if (!point.ok()) return sendError(res, point.error());
                 send(res, svc->at(p.at("id"), *point));
               }});
  r.push_back({"GET", "/v1/sessions/{id}/events", [svc](const Req& req, Res& res, const Params& p) {
                 auto log = svc->events(p.at("id"));
                 if (!log)
                   return sendError(res, 404, "not_found",
                                    "no session with id \"" + p.at("id") + "\"");
                 // Counted while the stream is open: frames build their larger events only then.
                 struct Listener {
                   explicit Listener(std::shared_ptr<EventLog> l) : log(std::move(l)) {
                     ++log->listeners;
                   }
                   ~Listener() { --log->listeners; }
                   Listener(const Listener&) = delete;
                   Listener& operator=(const Listener&) = delete;
                   std::shared_ptr<EventLog> log;
                 };
                 // Listening before the last id is read: no frame falls between the two.
                 auto listener = std::make_shared<Listener>(log);
                 std::uint64_t after = log->lastId();
                 const std::string last = req.get_header_value("Last-Event-ID");
                 if (!last.empty() && last.size() < 19 &&
                     last.find_first_not_of("0123456789") == std::string::npos) {
                   after = std::stoull(last);
                 }
                 res.set_header("Cache-Control", "no-cache");
                 res.set_chunked_content_provider(
                     "text/event-stream",
                     [listener, after, first = true](std::size_t, httplib::DataSink& sink) mutable {
                       EventLog& events = *listener->log;
                       if (first) {
                         first = false;
                         const std::string hello = ": connected\nretry: 1000\n\n";
                         return sink.write(hello.data(), hello.size());
                       }
                       const auto batch = events.waitAfter(after, std::chrono::seconds(10));
                       if (batch.empty()) {
                         if (events.closed()) {
                           sink.done();
                           return true;
                         }
                         static const std::string ping = ": ping\n\n";
                         return sink.is_writable() && sink.write(ping.data(), ping.size());
                       }
                       std::string text;
                       for (const auto& e : batch) {
                         text += "id: " + std::to_string(e.id) + "\nevent: " + e.type +
                                 "\ndata: " + e.data + "\n\n";
                         after = e.id;  // in order; a resync resets it
                       }
                       return sink.write(text.data(), text.size());
                     });
               }});
  return r;
}

// "/v1/sessions/{id}/frames" -> "/v1/sessions/([^/]+)/frames", with the parameter names.
std::pair<std::string, std::vector<std::string>> toPattern(const std::string& path) {
  std::string pattern;
  std::vector<std::string> names;
  for (std::size_t i = 0; i < path.size(); ++i) {
    if (path[i] == '{') {
      const std::size_t end = path.find('}', i);
      names.push_back(path.substr(i + 1, end - i - 1));
      pattern += "([^/]+)";
      i = end;
    } else if (std::string("\\^$.|?*+()[]").find(path[i]) != std::string::npos) {
      pattern += '\\';
      pattern += path[i];
    } else {
      pattern += path[i];
    }
  }
  return {pattern, names};
}

}  // namespace

bool isViewerFile(const std::string& method, const std::string& path) {
  if (method != "GET" && method != "HEAD") return false;
  return path == "/" || path == "/index.html" || path.rfind("/assets/", 0) == 0;
}

std::vector<std::pair<std::string, std::string>> routeTable() {
  // The table is built from the same list that registerRoutes() serves; the handlers need a
  // service but are never called here.
  std::vector<std::pair<std::string, std::string>> out;
  for (const Route& r : routes(nullptr)) out.emplace_back(r.method, r.path);
  return out;
}

void registerRoutes(httplib::Server& server, Service& service, const HttpOptions& options) {
  server.set_payload_max_length(options.max_body_bytes);
  server.set_tcp_nodelay(true);
  server.set_keep_alive_max_count(100000);
  // An idle keep-alive connection holds a request thread; a robot posting frames is never idle
  // that long.
  server.set_keep_alive_timeout(5);
  const int threads = std::max(4, options.threads);
  server.new_task_queue = [threads] { return new httplib::ThreadPool(threads); };

  // The viewer's files are looked up before the routes: with a web root, / is its index.html.
  if (!options.web_root.empty()) {
    server.set_mount_point("/", options.web_root);
    server.set_file_request_handler([](const httplib::Request&, httplib::Response& res) {
      // The bundle's names do not change between builds; a reload must see a new build.
      res.set_header("Cache-Control", "no-cache");
    });
  }

  const bool log = options.log_requests;
  server.set_logger([log, &service](const httplib::Request& req, const httplib::Response& res) {
    const std::string code = std::to_string(res.status);
    service.metrics().add("semmap_http_requests_total",
                          "method=\"" + req.method + "\",status=\"" + code + "\"");
    if (!log) return;
    std::cout << dumpSafe(json{{"msg", "request"},
                               {"method", req.method},
                               {"path", req.path},
                               {"status", res.status},
                               {"remote", req.remote_addr}})
              << '\n';
  });
  server.set_pre_routing_handler(
      [token = options.token](const httplib::Request& req, httplib::Response& res) {
        if (token.empty() || req.path == "/healthz" || isViewerFile(req.method, req.path)) {
          return httplib::Server::HandlerResponse::Unhandled;
        }
        if (sameSecret(req.get_header_value("Authorization"), "Bearer " + token)) {
          return httplib::Server::HandlerResponse::Unhandled;
        }
        sendError(res, 401, "unauthorized", "missing or wrong bearer token");
        res.set_header("WWW-Authenticate", "Bearer");
        return httplib::Server::HandlerResponse::Handled;
      });
  // Runs for every answer of 400 or more before it is sent (a route's, the token check's or the
  // HTTP layer's), so errors are counted before the client can ask /metrics.
  server.set_error_handler([&service](const httplib::Request& req, httplib::Response& res) {
    if (res.body.empty()) {
      if (res.status == 404) {
        sendError(res, 404, "not_found", "no route " + req.method + " " + req.path);
      } else if (res.status == 413) {
        sendError(res, 413, "too_large", "the body is larger than the server's limit");
      } else {
        sendError(res, res.status, "http_error", "HTTP " + std::to_string(res.status));
      }
    }
    const json body = json::parse(res.body, nullptr, false);
    const std::string error =
        body.is_object() && body.contains("error") && body["error"].is_object()
            ? body["error"].value("code", "http_error")
            : "http_error";
    service.metrics().add("semmap_errors_total", "code=\"" + labelValue(error) + "\"");
  });
  server.set_exception_handler(
      [](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
        std::string what = "unknown exception";
        try {
          std::rethrow_exception(ep);
        } catch (const std::exception& e) {
          what = e.what();
        } catch (...) {
        }
        sendError(res, 500, "internal", what);
      });

  for (Route& r : routes(&service)) {
    auto [pattern, names] = toPattern(r.path);
    const std::string route = r.path;
    auto handler = [h = std::move(r.handler), names = names, route, &service](
                       const httplib::Request& req, httplib::Response& res) {
      const auto start = std::chrono::steady_clock::now();
      Params p;
      for (std::size_t i = 0; i < names.size() && i + 1 < req.matches.size(); ++i) {
        p[names[i]] = req.matches[i + 1].str();
      }
      h(req, res, p);
      service.metrics().observe(
          "semmap_http_request_seconds", "route=\"" + labelValue(route) + "\"",
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    };
    const std::string m = r.method;
    if (m == "GET") {
      server.Get(pattern, handler);
    } else if (m == "POST") {
      server.Post(pattern, handler);
    } else if (m == "PUT") {
      server.Put(pattern, handler);
    } else if (m == "DELETE") {
      server.Delete(pattern, handler);
    }
  }
}

}  // namespace semmap::server
