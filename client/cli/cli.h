#pragma once
// The parts of the `semmap` CLI that its commands share: parsed arguments, exit codes, the
// connection to the server and the output in tables or JSON.

#include <map>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "semmap/client/client.h"

namespace semmap::cli {

/// Exit codes scripts can rely on (README, "The CLI").
enum Exit : int {
  kOk = 0,
  kFailed = 1,       ///< the server refused the request or failed (other than 404)
  kUsage = 2,        ///< bad command line
  kUnreachable = 3,  ///< no answer from the server
  kNotFound = 4,     ///< no such session, object, or no object of the class
  kBadInput = 5,     ///< a local file or folder is missing or unreadable
  kInterrupted = 130,
};

/// The command line after the command's name: positional arguments and --flags.
struct Args {
  std::vector<std::string> positional;
  std::map<std::string, std::string> flags;  ///< a flag without a value maps to ""

  bool has(const std::string& flag) const { return flags.count(flag) != 0; }
  std::string get(const std::string& flag, const std::string& fallback = "") const {
    const auto it = flags.find(flag);
    return it == flags.end() ? fallback : it->second;
  }
};

/// A command's flags: name (without "--") -> whether it takes a value.
using FlagSpec = std::map<std::string, bool>;

/// What every command gets: the global options and its own arguments.
struct Context {
  client::Options options;
  bool json = false;
  std::string session;            ///< --session or SEMMAP_SESSION: an id or a name
  bool session_from_env = false;  ///< replay takes a session only from the command line
  Args args;
};

/// Prints "semmap: message" to stderr and returns the exit code.
int fail(int code, const std::string& message);
/// The exit code and message for a failed call.
int fail(const client::ApiError& e, const std::string& doing);

/// Connects to the server of the context; on failure prints why and returns nullopt.
std::optional<client::Client> connect(const Context& ctx, int& exit_code);
/// The id of the context's session (given as an id or a name), or exit code in `exit_code`.
std::optional<std::string> resolveSession(client::Client& c, const Context& ctx, int& exit_code);

/// A connection and the context's session, resolved in one step.
struct Target {
  std::optional<client::Client> client;
  std::string id;
  int exit_code = kOk;  ///< when client is empty
};
Target target(const Context& ctx);

/// The API's JSON answer, indented.
void printJson(const nlohmann::json& j);

/// Left-aligned columns separated by two spaces, with a header row.
void printTable(std::ostream& out, const std::vector<std::string>& header,
                const std::vector<std::vector<std::string>>& rows);
std::string fixed(double v, int decimals);
std::string vec3(const Eigen::Vector3f& v, int decimals = 3);

/// "x,y,z" as a point; nullopt when malformed.
std::optional<Eigen::Vector3f> parsePoint(const std::string& text);
/// A non-negative number; nullopt when malformed.
std::optional<double> parseNumber(const std::string& text);

// The commands; each returns its exit code.
int sessionCommand(Context& ctx);
int replayCommand(Context& ctx);
int localizeCommand(Context& ctx);  // replay.cpp: it reads a recording as replay does
int objectsCommand(Context& ctx);
int nearestCommand(Context& ctx);
int goalCommand(Context& ctx);     // language.cpp
int askCommand(Context& ctx);      // language.cpp
int regionsCommand(Context& ctx);  // language.cpp
int exportCommand(Context& ctx);
int importCommand(Context& ctx);
int gridCommand(Context& ctx);
int healthCommand(Context& ctx);

}  // namespace semmap::cli
