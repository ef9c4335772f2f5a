#pragma once
// What shapes a session, and the store's own rows for it: one (key, value) row per setting in
// every backend's table session_settings, in the store's names and text forms. The keys were
// the specification's field paths when the rows were made (schema 3 in SQLite, 2 in
// PostgreSQL); they are the store's from then on and do not follow the API.

#include <string>
#include <utility>
#include <vector>

#include "semmap/core/class_registry.h"
#include "semmap/core/result.h"
#include "semmap/mapping/session.h"
#include "semmap/nav/planner.h"

namespace semmap::server {

struct SessionSettings {
  std::string name;
  SessionConfig config;
  NavOptions nav;
  std::vector<std::pair<std::string, Rgb>> colours;  ///< configured class colours, in order
  bool keep_raw_frames = false;
  std::string segmenter_2d;  ///< empty for none
};

/// (key, value) rows, in the order they are kept.
using SettingRows = std::vector<std::pair<std::string, std::string>>;

/// Every setting but the name (which the session row holds) as rows; numbers in their
/// shortest round-trip decimal form, so that they read back bit for bit.
SettingRows settingRows(const SessionSettings& settings);

/// The settings of rows: a missing key keeps the library's default; an unknown key or a value
/// that does not read is kIo (a corrupt store), naming the key. Does not check ranges.
Result<SessionSettings> settingsOfRows(const std::string& name, const SettingRows& rows);

/// Migrations: the rows of a specification as earlier schemas kept it, as its JSON text with
/// every field set. kIo when it is not such a document.
Result<SettingRows> settingRowsOfSpecJson(const std::string& spec_json);

}  // namespace semmap::server
