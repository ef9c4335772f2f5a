#include "server.h"

// Eigen first: httplib.h pulls in <resolv.h>, whose `_res` macro breaks Eigen's headers.
#include "app/service.h"
#include "forward.h"
#include "request.h"

#include <chrono>
#include <iostream>
#include <memory>

namespace semmap::server {

namespace {

using proto::json;

// Compares in time independent of where the strings differ, so that the token cannot be guessed
// byte by byte from response times.
bool sameSecret(const std::string& a, const std::string& b) {
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  for (std::size_t i = 0; i < b.size(); ++i) {
    diff |= static_cast<unsigned char>((i < a.size() ? a[i] : 0) ^ b[i]);
  }
  return diff == 0;
}

// Header lines a request may have.
constexpr std::size_t kMaxHeaderLines = 100;

// What RFC 9112 makes a request unreadable, and heads beyond the server's limit: a message with
// two different lengths could be read two ways (request smuggling behind a proxy).
Status checkHead(const httplib::Request& req) {
  if (req.headers.size() > kMaxHeaderLines) {
    return makeError(ErrorCode::kInvalidArgument,
                     "the request has " + std::to_string(req.headers.size()) +
                         " header lines, more than the server's limit of " +
                         std::to_string(kMaxHeaderLines));
  }
  // The path is decided on as it will be served: one with "." or ".." segments (also written
  // %2e%2e, which the HTTP layer has decoded by now) names another file than it seems to.
  for (std::size_t start = 0; start <= req.path.size();) {
    const std::size_t end = std::min(req.path.find('/', start), req.path.size());
    const std::string_view segment(req.path.data() + start, end - start);
    if (segment == "." || segment == "..") {
      return makeError(ErrorCode::kInvalidArgument, "the path has a \".\" or \"..\" segment");
    }
    start = end + 1;
  }
  // A body is read whole into memory, so its length must be known before a byte of it is: a
  // chunked body or a compressed one (which may inflate a thousandfold) is refused unread.
  if (req.has_header("Transfer-Encoding")) {
    return makeError(ErrorCode::kUnsupported,
                     "send the body with a Content-Length, not a Transfer-Encoding");
  }
  if (req.has_header("Content-Encoding") &&
      req.get_header_value("Content-Encoding") != "identity") {
    return makeError(ErrorCode::kUnsupported, "the server takes bodies uncompressed only");
  }
  const auto lengths = req.headers.equal_range("Content-Length");
  for (auto it = lengths.first; it != lengths.second; ++it) {
    if (it->second != lengths.first->second) {
      return makeError(ErrorCode::kInvalidArgument,
                       "the request has two different Content-Length headers");
    }
  }
  return {};
}

std::vector<Route> routes(Service* svc, std::shared_ptr<StreamBudget> budget) {
  std::vector<Route> all;
  for (auto* resource :
       {serviceRoutes, sessionRoutes, frameRoutes, mapRoutes, queryRoutes, regionRoutes}) {
    for (Route& r : resource(svc)) all.push_back(std::move(r));
  }
  for (Route& r : eventRoutes(svc, std::move(budget))) all.push_back(std::move(r));
  return all;
}

// The error code of an answer the HTTP layer made itself (no route, a body over the limit, a
// request it could not parse).
Error transportError(const httplib::Request& req, int status) {
  switch (status) {
    case 404:
      return makeError(ErrorCode::kNotFound, "no route " + req.method + " " + req.path);
    case 413:
      return makeError(ErrorCode::kTooLarge, "the body is larger than the server's limit");
    case 414:
      return makeError(ErrorCode::kInvalidArgument,
                       "the request line (method, path, query and version) is longer than " +
                           std::to_string(CPPHTTPLIB_REQUEST_URI_MAX_LENGTH) + " bytes");
    default:
      return makeError(ErrorCode::kInvalidArgument, "HTTP " + std::to_string(status));
  }
}

// The client's address: the last hop of X-Forwarded-For when the request came from loopback,
// where the front (packaging/haproxy/semmap-front.cfg) forwards every client from; else the
// peer's. The front adds the header's last line, so a client cannot forge that.
std::string clientAddress(const httplib::Request& req) {
  const bool loopback = req.remote_addr == "127.0.0.1" || req.remote_addr == "::1";
  if (!loopback || !req.has_header("X-Forwarded-For")) return req.remote_addr;
  // The front adds its own header line after any the client sent: the last line, last hop.
  const std::size_t lines = req.get_header_value_count("X-Forwarded-For");
  const std::string hops = req.get_header_value("X-Forwarded-For", lines - 1);
  const std::size_t comma = hops.rfind(',');
  std::string last = hops.substr(comma == std::string::npos ? 0 : comma + 1);
  last.erase(0, last.find_first_not_of(' '));
  last.erase(last.find_last_not_of(' ') + 1);
  return last.empty() ? req.remote_addr : last;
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

// A replica serves a request about a session it holds or takes over now; any other it forwards
// to the session's owner and answers with the owner's answer (false: answered so).
bool placedHere(Service& service, const Forwarding& how, const httplib::Request& req,
                httplib::Response& res, const Params& p) {
  const auto id = p.find("id");
  if (!service.clustered() || id == p.end()) return true;
  auto where = service.place(id->second, req.has_header(kForwardedBy));
  if (!where.ok()) {
    sendError(res, where.error());
    return false;
  }
  if (where->local) return true;
  forward(req, res, where->url, how);
  return false;
}

}  // namespace

bool isViewerFile(const std::string& method, const std::string& path) {
  if (method != "GET" && method != "HEAD") return false;
  // No dot segment and no hidden file: the check holds for the path as it is served.
  if (path.find("/.") != std::string::npos) return false;
  return path == "/" || path == "/index.html" || path.rfind("/assets/", 0) == 0;
}

std::vector<std::pair<std::string, std::string>> routeTable() {
  // The table is built from the same list that registerRoutes() serves; the handlers need a
  // service but are never called here.
  std::vector<std::pair<std::string, std::string>> out;
  for (const Route& r : routes(nullptr, nullptr)) out.emplace_back(r.method, r.path);
  return out;
}

void registerRoutes(httplib::Server& server, Service& service, const HttpOptions& options) {
  server.set_payload_max_length(options.max_body_bytes);
  server.set_tcp_nodelay(true);
  server.set_keep_alive_max_count(100000);
  // An idle keep-alive connection holds a request thread; a robot posting frames is never idle
  // that long.
  server.set_keep_alive_timeout(5);
  // The request threads, and one more for each event stream the budget allows.
  auto budget = std::make_shared<StreamBudget>();
  budget->max = options.max_event_streams;
  const int threads = std::max(4, options.threads) + options.max_event_streams;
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
    std::cout << proto::dumpSafe(json{{"msg", "request"},
                                      {"method", req.method},
                                      {"path", req.path},
                                      {"status", res.status},
                                      {"remote", clientAddress(req)}})
              << '\n';
  });
  server.set_pre_routing_handler(
      [token = options.token](const httplib::Request& req, httplib::Response& res) {
        if (Status st = checkHead(req); !st.ok()) {
          sendError(res, st.error());
          res.set_header("Connection", "close");
          return httplib::Server::HandlerResponse::Handled;
        }
        if (token.empty() || req.path == "/healthz" || isViewerFile(req.method, req.path)) {
          return httplib::Server::HandlerResponse::Unhandled;
        }
        if (sameSecret(req.get_header_value("Authorization"), "Bearer " + token)) {
          return httplib::Server::HandlerResponse::Unhandled;
        }
        sendError(res, makeError(ErrorCode::kUnauthorized, "missing or wrong bearer token"));
        res.set_header("WWW-Authenticate", "Bearer");
        return httplib::Server::HandlerResponse::Handled;
      });
  // Runs for every answer of 400 or more before it is sent (a route's, the token check's or the
  // HTTP layer's), so errors are counted before the client can ask /metrics.
  server.set_error_handler([&service](const httplib::Request& req, httplib::Response& res) {
    if (res.body.empty()) {
      const int status = res.status;
      sendError(res, transportError(req, status));
      // A status of the HTTP layer's own (414, 431, ...) stays as it was.
      if (status != 404 && status != 413) res.status = status;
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
        sendError(res, makeError(ErrorCode::kInternal, what));
      });

  Forwarding how{service.cluster().replica_id, budget, [&service] { return service.stopping(); }};
  for (Route& r : routes(&service, budget)) {
    auto [pattern, names] = toPattern(r.path);
    const std::string route = r.path;
    auto handler = [h = std::move(r.handler), names = names, route, &service, how](
                       const httplib::Request& req, httplib::Response& res) {
      const auto start = std::chrono::steady_clock::now();
      Params p;
      for (std::size_t i = 0; i < names.size() && i + 1 < req.matches.size(); ++i) {
        p[names[i]] = req.matches[i + 1].str();
      }
      if (!placedHere(service, how, req, res, p)) return;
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
