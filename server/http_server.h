#pragma once
// The HTTP routes of semmap-server, registered on a cpp-httplib server by registerRoutes().

#include <cstddef>
#include <string>

namespace httplib {
class Server;
}  // namespace httplib

namespace semmap::server {

/// Settings of the HTTP layer.
struct HttpOptions {
  std::string token;                       ///< bearer token; empty = no authentication
  std::size_t max_body_bytes = 64u << 20;  ///< larger bodies get 413
  bool log_requests = true;                ///< one JSON line per request on stdout
};

/// Registers every route of the API (see proto/openapi.yaml) and the error handlers.
void registerRoutes(httplib::Server& server, const HttpOptions& options);

}  // namespace semmap::server
