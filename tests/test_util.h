#pragma once
// Helpers shared by the tests: small hand-built clouds and masks.

#include <sys/resource.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "semmap/segmentation/frame.h"

namespace semmap::test {

/// A fresh folder under the system's temporary folder, unique to this process and call: CTest
/// runs tests of one program in parallel processes, which must not share files.
inline std::filesystem::path uniqueTempDir(const std::string& stem) {
  static std::atomic<int> counter{0};
  const auto dir = std::filesystem::temp_directory_path() /
                   (stem + "-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

/// For a death-test child: caps its address space at 512 MiB above its current size and sets a
/// 30 s alarm, so that a runaway allocation fails quickly instead of exhausting the machine.
inline void capChildResources() {
  long pages = 0;
  std::ifstream("/proc/self/statm") >> pages;
  const auto vm = static_cast<rlim_t>(pages) * static_cast<rlim_t>(sysconf(_SC_PAGESIZE));
  const rlimit limit{vm + (rlim_t{512} << 20), vm + (rlim_t{512} << 20)};
  setrlimit(RLIMIT_AS, &limit);
  alarm(30);
}

/// The recorded cabinet sequence: SEMMAP_CABINET_DIR, else SEMMAP_DATA_DIR/tum-fr3-cabinet,
/// else the shared data folder beside the project.
inline std::string cabinetDir() {
  if (const char* env = std::getenv("SEMMAP_CABINET_DIR")) return env;
  if (const char* env = std::getenv("SEMMAP_DATA_DIR")) {
    return std::string(env) + "/tum-fr3-cabinet";
  }
  return std::string(SEMMAP_TEST_DATA_DIR) + "/tum-fr3-cabinet";
}

/// Skips the test, saying why, when the recorded cabinet data is not there.
#define SKIP_WITHOUT_CABINET()                                                          \
  if (!std::filesystem::exists(semmap::test::cabinetDir() + "/rgb.txt")) {              \
    GTEST_SKIP() << "recorded cabinet data not found at " << semmap::test::cabinetDir() \
                 << " (set SEMMAP_CABINET_DIR)";                                        \
  }

/// A width x height cloud whose pixel (u, v) gets depth_m(u, v) (NaN = no depth), with the
/// pinhole fx = fy = 500 centred in the image.
inline OrganizedCloud makeCloud(int width, int height,
                                const std::function<float(int, int)>& depth_m) {
  OrganizedCloud c;
  c.width = width;
  c.height = height;
  c.points_C.resize(static_cast<std::size_t>(width) * height);
  const double f = 500.0, cx = (width - 1) / 2.0, cy = (height - 1) / 2.0;
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      const float z = depth_m(u, v);
      const float nan = std::numeric_limits<float>::quiet_NaN();
      c.points_C[static_cast<std::size_t>(v) * width + u] =
          std::isfinite(z) ? Eigen::Vector3f(static_cast<float>((u - cx) / f) * z,
                                             static_cast<float>((v - cy) / f) * z, z)
                           : Eigen::Vector3f(nan, nan, nan);
    }
  }
  return c;
}

/// A mask of one instance (id 1, class `cls`) covering the pixels where inside(u, v).
inline InstanceMask makeMask(int width, int height, const std::function<bool(int, int)>& inside,
                             const std::string& cls = "box") {
  InstanceMask m;
  m.width = width;
  m.height = height;
  m.ids.assign(static_cast<std::size_t>(width) * height, 0);
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      if (inside(u, v)) m.ids[static_cast<std::size_t>(v) * width + u] = 1;
    }
  }
  m.instances.push_back(InstanceInfo{1, cls, 0.8f});
  return m;
}

}  // namespace semmap::test
