#include "semmap/segmentation/pcd_header.h"

#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "semmap/segmentation/decode.h"
#include "test_util.h"

using namespace semmap;

namespace {

std::string header(const std::string& fields, const std::string& size, const std::string& type,
                   const std::string& count, std::uint64_t width, std::uint64_t height,
                   const std::string& data) {
  return "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS " + fields + "\nSIZE " +
         size + "\nTYPE " + type + "\nCOUNT " + count + "\nWIDTH " + std::to_string(width) +
         "\nHEIGHT " + std::to_string(height) + "\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " +
         std::to_string(width * height) + "\nDATA " + data + "\n";
}

std::string xyz(std::uint64_t width, std::uint64_t height, const std::string& data) {
  return header("x y z", "4 4 4", "F F F", "1 1 1", width, height, data);
}

Result<PcdHeader> check(const std::string& bytes, std::uint64_t max_points = kDefaultMaxPcdPoints) {
  return checkPcdHeader(bytes, bytes.size(), max_points);
}

std::string write(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
  return path.string();
}

// The issue's cloud part: 346 bytes declaring 16000 x 16000 ascii points, with one line of them.
std::string amplifyingAscii() {
  const std::string first = "# .PCD v0.7 - Point Cloud Data file format\n";
  const std::string rest =
      "VERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F U\nCOUNT 1 1 1 1\nWIDTH 16000\n"
      "HEIGHT 16000\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 256000000\nDATA ascii\n"
      "0.1 0.2 1.0 4278190080\n";
  // A comment line pads it to the issue's 346 bytes.
  return first + "#" + std::string(346 - first.size() - rest.size() - 2, ' ') + "\n" + rest;
}

// In a child with 512 MiB more address space and 30 s: exits 0 when reading `path` with
// `max_points` fails with `code` (PCL never allocated the declared points).
[[noreturn]] void readCappedAndExit(const std::string& path, std::uint64_t max_points,
                                    ErrorCode code) {
  test::capChildResources();
  const auto cloud = readOrganizedPcd(path, max_points);
  if (!cloud.ok()) std::fprintf(stderr, "refused: %s\n", cloud.error().message.c_str());
  std::exit(!cloud.ok() && cloud.error().code == code ? 0 : 1);
}

}  // namespace

TEST(PcdHeader, ReadsWhatTheHeaderDeclares) {
  const std::string bytes =
      header("x y z rgb normal", "4 4 4 4 8", "F F F U F", "1 1 1 1 3", 64, 48, "binary") +
      std::string(64 * 48 * 40, '\0');
  auto h = check(bytes);
  ASSERT_TRUE(h.ok()) << h.error().message;
  EXPECT_EQ(h->width, 64u);
  EXPECT_EQ(h->height, 48u);
  EXPECT_EQ(h->points, 64u * 48u);
  EXPECT_EQ(h->point_bytes, 40u);
  EXPECT_EQ(h->values_per_point, 7u);
  EXPECT_EQ(h->data, PcdData::kBinary);
  EXPECT_EQ(h->data_offset, bytes.size() - 64 * 48 * 40);
  EXPECT_EQ(pcdDeclaredBytes(*h), 64u * 48u * 40u);
}

TEST(PcdHeader, DeclaredSizesBeyondTheLimitAreTooLarge) {
  const std::string part = amplifyingAscii();
  ASSERT_EQ(part.size(), 346u);
  auto r = check(part);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kTooLarge);
  EXPECT_NE(r.error().message.find("16000 x 16000"), std::string::npos) << r.error().message;
  // The limit is the caller's: 4096 x 4096 passes it, 4097 x 4096 does not.
  EXPECT_EQ(check(xyz(4097, 4096, "binary"), 4096u * 4096u).error().code, ErrorCode::kTooLarge);
  EXPECT_EQ(check(xyz(4, 4, "binary"), 15).error().code, ErrorCode::kTooLarge);
  EXPECT_EQ(check(xyz(100000, 100000, "binary")).error().code, ErrorCode::kTooLarge);
  EXPECT_EQ(check(xyz(4, 4, "binary") + std::string(4 * 4 * 12, '\0'), 16).ok(), true);
}

TEST(PcdHeader, DeclaredPointsMustFitTheBytesThatFollow) {
  const std::uint64_t lots = std::uint64_t{1} << 30;
  // Ascii: two characters a value at least. The issue's part, with a limit it passes.
  auto ascii = check(amplifyingAscii(), lots);
  ASSERT_FALSE(ascii.ok());
  EXPECT_EQ(ascii.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(ascii.error().message.find("256000000 points"), std::string::npos);
  EXPECT_TRUE(check(xyz(2, 2, "ascii") + "0 0 1\n1 0 1\n0 1 1\n1 1 1\n").ok());
  EXPECT_TRUE(check(xyz(2, 2, "ascii") + "0 0 1 1 0 1 0 1 1 1 1 1").ok());  // no final newline
  EXPECT_FALSE(check(xyz(2, 2, "ascii") + "0 0 1 1 0 1 0 1 1 1 1").ok());
  // Binary: the points' bytes exactly (more may follow).
  EXPECT_TRUE(check(xyz(4, 3, "binary") + std::string(144, '\0')).ok());
  EXPECT_FALSE(check(xyz(4, 3, "binary") + std::string(143, '\0')).ok());
  EXPECT_FALSE(check(xyz(4096, 4096, "binary") + std::string(1000, '\0')).ok());
  // Binary compressed: the declared sizes.
  auto compressed = [](std::uint32_t c, std::uint32_t u, std::size_t body) {
    std::string s = xyz(4, 3, "binary_compressed");
    s.append(reinterpret_cast<const char*>(&c), 4);
    s.append(reinterpret_cast<const char*>(&u), 4);
    return s + std::string(body, '\0');
  };
  EXPECT_TRUE(check(compressed(20, 144, 20)).ok());
  EXPECT_FALSE(check(compressed(20, 145, 20)).ok());  // not the points' bytes
  EXPECT_FALSE(check(compressed(20, 144, 19)).ok());  // more compressed bytes than follow
  EXPECT_FALSE(check(compressed(1, 144, 1)).ok());    // beyond LZF's expansion
  EXPECT_FALSE(check(xyz(4, 3, "binary_compressed") + "abc").ok());
}

TEST(PcdHeader, MalformedHeadersAreRefused) {
  const struct {
    const char* what;
    std::string bytes;
  } cases[] = {
      {"no DATA line", "FIELDS x\nSIZE 4\nTYPE F\nWIDTH 1\nHEIGHT 1\n"},
      {"no FIELDS", "SIZE 4\nTYPE F\nWIDTH 1\nHEIGHT 1\nDATA ascii\n0\n"},
      {"SIZE short", header("x y z", "4 4", "F F F", "1 1 1", 2, 2, "binary")},
      {"TYPE long", header("x y z", "4 4 4", "F F F F", "1 1 1", 2, 2, "binary")},
      {"COUNT short", header("x y z", "4 4 4", "F F F", "1 1", 2, 2, "binary")},
      {"SIZE 3", header("x y z", "4 4 3", "F F F", "1 1 1", 2, 2, "binary")},
      {"COUNT 0", header("x y z", "4 4 4", "F F F", "1 0 1", 2, 2, "binary")},
      {"huge COUNT", header("x y z", "4 4 4", "F F F", "1 1 99999999", 2, 2, "binary")},
      {"WIDTH not a number", "FIELDS x\nSIZE 4\nTYPE F\nWIDTH -3\nHEIGHT 1\nDATA ascii\n"},
      {"WIDTH of 13 digits",
       "FIELDS x\nSIZE 4\nTYPE F\nWIDTH 1000000000000\nHEIGHT 1\n"
       "DATA ascii\n"},
      {"POINTS differ",
       "FIELDS x\nSIZE 4\nTYPE F\nWIDTH 2\nHEIGHT 2\nPOINTS 5\nDATA ascii\n1 2 3 4 5\n"},
      {"DATA unknown", xyz(2, 2, "lzma")},
      {"empty", ""},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.what);
    auto r = check(c.bytes + std::string(4096, '\0'));
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
    EXPECT_EQ(r.error().message.rfind("PCD header: ", 0), 0u) << r.error().message;
  }
}

TEST(PcdHeaderDeathTest, AnAmplifyingCloudIsRefusedBeforePclAllocatesIt) {
  GTEST_FLAG_SET(death_test_style, "fast");
  const auto dir = test::uniqueTempDir("semmap_pcd_header_test");
  const std::string path = write(dir / "amplifying.pcd", amplifyingAscii());
  // With the frame's limit: too large. With a limit it passes: too short for its points. Either
  // way within 512 MiB, where PCL would have allocated 256 M points of 16 bytes (4 GB).
  EXPECT_EXIT(readCappedAndExit(path, kDefaultMaxPcdPoints, ErrorCode::kTooLarge),
              ::testing::ExitedWithCode(0), "refused");
  EXPECT_EXIT(readCappedAndExit(path, std::uint64_t{1} << 30, ErrorCode::kInvalidArgument),
              ::testing::ExitedWithCode(0), "refused");
  std::filesystem::remove_all(dir);
}

TEST(PcdHeader, CloudsPclWritesAreReadInEveryEncoding) {
  const auto dir = test::uniqueTempDir("semmap_pcd_header_test");
  pcl::PointCloud<pcl::PointXYZRGB> cloud(32, 24);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    auto& p = cloud[i];
    p.x = 0.01f * static_cast<float>(i % 32);
    p.y = -0.01f * static_cast<float>(i / 32);
    p.z = 1.0f + 0.001f * static_cast<float>(i);
    p.r = static_cast<std::uint8_t>(i);
    p.g = 7;
    p.b = 200;
  }
  pcl::PCDWriter writer;
  for (const char* encoding : {"ascii", "binary", "binary_compressed"}) {
    SCOPED_TRACE(encoding);
    const std::string path = (dir / (std::string(encoding) + ".pcd")).string();
    const std::string e(encoding);
    const int rc = e == "ascii"    ? writer.writeASCII(path, cloud)
                   : e == "binary" ? writer.writeBinary(path, cloud)
                                   : writer.writeBinaryCompressed(path, cloud);
    ASSERT_EQ(rc, 0);
    std::ifstream in(path, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    auto h = check(bytes);
    ASSERT_TRUE(h.ok()) << h.error().message;
    EXPECT_EQ(h->points, cloud.size());
    auto read = readOrganizedPcd(path, cloud.size());
    ASSERT_TRUE(read.ok()) << read.error().message;
    ASSERT_EQ(read->size(), cloud.size());
    EXPECT_NEAR(read->points_C[100].z(), cloud[100].z, 1e-5);
    EXPECT_EQ(read->colours[100].r, 100);
    EXPECT_EQ(readOrganizedPcd(path, cloud.size() - 1).error().code, ErrorCode::kTooLarge);
  }
  std::filesystem::remove_all(dir);
}
