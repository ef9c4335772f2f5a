#pragma once
// The HTTP routes of semmapd (proto/openapi.yaml), registered on a cpp-httplib server.

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

namespace httplib {
class Server;
}  // namespace httplib

namespace semmap::server {

class Service;

/// Settings of the HTTP layer.
struct HttpOptions {
  std::string token;                       ///< bearer token; empty = no authentication
  std::size_t max_body_bytes = 64u << 20;  ///< larger bodies get 413
  bool log_requests = true;                ///< one JSON line per request on stdout
  int threads = 16;                        ///< request threads, besides those of the event streams
  /// Event streams open at once; each holds a thread of its own, added to `threads`, so that
  /// streams never take the threads that answer requests. One more gets 503.
  int max_event_streams = 32;
  /// Directory of the built web viewer (index.html, assets/), served at /; empty: none, and /
  /// is a page of links.
  std::string web_root;
};

/// Whether a request is for the viewer's own files (the page and its scripts), which hold no
/// data and need no token: the page asks for the token itself.
bool isViewerFile(const std::string& method, const std::string& path);

/// Every route: (method, path template as in proto/openapi.yaml).
std::vector<std::pair<std::string, std::string>> routeTable();

/// Registers every route, the authentication check, the error handlers, TCP_NODELAY and
/// keep-alive settings. `service` must outlive the server.
void registerRoutes(httplib::Server& server, Service& service, const HttpOptions& options);

}  // namespace semmap::server
