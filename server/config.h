#pragma once
// semmapd's configuration: embedded defaults, then a JSON file (--config), then flags.

#include <optional>
#include <string>
#include <vector>

#include "app/service.h"
#include "http/server.h"
#include "semmap/core/result.h"

namespace semmap::server {

struct ServerConfig {
  std::string host = "127.0.0.1";
  int port = 8080;
  HttpOptions http;
  ServiceOptions service;
  /// --web-root as given: unset means the default beside the executable (defaultWebRoot), "none"
  /// no viewer.
  std::optional<std::string> web_root;
};

/// The viewer's files of a build or an installation: ../share/semmap/web beside the directory of
/// the executable (build/bin/semmapd -> build/share/semmap/web, PREFIX/bin/semmapd ->
/// PREFIX/share/semmap/web), when it holds index.html; empty otherwise.
std::string defaultWebRoot();

/// The usage text, with every option and its default.
std::string usage();

/// Reads the configuration from argv (and the JSON file --config names). Fails on unknown
/// options or keys and on values out of range. `help` is set for --help.
Result<ServerConfig> parseConfig(const std::vector<std::string>& args, bool& help);

}  // namespace semmap::server
