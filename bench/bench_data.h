#pragma once
// Where the benchmarks find the recorded cabinet frames.

#include <cstdlib>
#include <filesystem>
#include <string>

namespace semmap::bench {

/// SEMMAP_CABINET_DIR, else ../shared/data/tum-fr3-cabinet seen from the project, its build
/// folder or build/bin; empty when none exists.
inline std::string cabinetDir() {
  if (const char* env = std::getenv("SEMMAP_CABINET_DIR")) return env;
  for (const char* p : {"../shared/data/tum-fr3-cabinet", "../../shared/data/tum-fr3-cabinet",
                        "../../../shared/data/tum-fr3-cabinet"}) {
    if (std::filesystem::exists(p)) return p;
  }
  return "";
}

}  // namespace semmap::bench
