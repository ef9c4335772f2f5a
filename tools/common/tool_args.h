#pragma once
// What the command-line tools share: failing with the tool's name, reading option values, and
// the dispatch from the first argument to a command.
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <map>
#include <string>
#include <vector>

namespace semmap::tools {

/// A command: its arguments, the command's name first; answers the exit code.
using Command = int (*)(const std::vector<std::string>& args);

/// Prints "TOOL: MESSAGE" on stderr and answers exit code 2.
inline int fail(const char* tool, const std::string& message) {
  std::cerr << tool << ": " << message << "\n";
  return 2;
}

/// A whole finite number, not absurd (|x| <= 1e12), so that counts cast to integers stay defined.
inline bool parseDouble(const std::string& s, double& out) {
  char* end = nullptr;
  out = std::strtod(s.c_str(), &end);
  return end != s.c_str() && *end == '\0' && std::isfinite(out) && std::fabs(out) <= 1e12;
}

/// The value after option args[i], advancing i past it.
inline bool nextValue(const std::vector<std::string>& args, std::size_t& i, std::string& out) {
  if (i + 1 >= args.size()) return false;
  out = args[++i];
  return true;
}

/// The number after option args[i], advancing i past it.
inline bool nextNumber(const std::vector<std::string>& args, std::size_t& i, double& out) {
  std::string v;
  return nextValue(args, i, v) && parseDouble(v, out);
}

/// A tool's main: the usage for no arguments (exit 2) or --help (exit 0), else the command
/// named by the first argument.
inline int dispatch(int argc, char** argv, const char* tool, const char* usage,
                    const std::map<std::string, Command>& commands) {
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    std::cout << usage;
    return args.empty() ? 2 : 0;
  }
  auto command = commands.find(args[0]);
  if (command == commands.end()) {
    return fail(tool, "unknown command \"" + args[0] + "\"\n" + usage);
  }
  return command->second(args);
}

}  // namespace semmap::tools
