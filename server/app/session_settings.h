#pragma once
// What shapes a session, fixed when it is created: the mapping library's configuration, the
// navigation options, the class colours and the server's own choices. Made from the wire's
// SessionSpec (missing fields take the library's defaults) and written back as a spec with
// every field set.

#include <string>

#include "semmap/core/class_registry.h"
#include "semmap/mapping/session.h"
#include "semmap/nav/planner.h"
#include "semmap/proto/session.h"

namespace semmap::server {

struct SessionSettings {
  std::string name;
  SessionConfig config;
  NavOptions nav;
  std::vector<std::pair<std::string, Rgb>> colours;  ///< configured class colours
  bool keep_raw_frames = false;
  std::string segmenter_2d;  ///< empty for none
};

/// The settings a spec asks for; fails, naming the field, on values the library refuses.
Result<SessionSettings> settingsOf(const proto::SessionSpec& spec);
/// The spec with every field set: what the API answers and the store keeps.
proto::SessionSpec specOf(const SessionSettings& settings);
/// The session's class registry: the defaults with the configured colours.
ClassRegistry registryOf(const SessionSettings& settings);

}  // namespace semmap::server
