#pragma once
// A session's settings (SessionSettings, store/settings_rows.h: the mapping library's
// configuration, the navigation options, the class colours and the server's own choices) and
// the wire's SessionSpec: settings are made from a spec (missing fields take the library's
// defaults) and written back as a spec with every field set.

#include <string>

#include "semmap/core/class_registry.h"
#include "semmap/proto/session.h"
#include "store/settings_rows.h"

namespace semmap::server {

/// The settings a spec asks for; fails, naming the field, on values the library refuses.
Result<SessionSettings> settingsOf(const proto::SessionSpec& spec);
/// The spec with every field set: what the API answers.
proto::SessionSpec specOf(const SessionSettings& settings);
/// The session's class registry: the defaults with the configured colours.
ClassRegistry registryOf(const SessionSettings& settings);

}  // namespace semmap::server
