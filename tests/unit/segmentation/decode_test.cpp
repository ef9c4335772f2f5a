#include "semmap/segmentation/decode.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

using namespace semmap;

namespace {

// encodeCocoRle for masks known to be well formed.
std::string encodeRle(const std::vector<std::uint8_t>& mask, int width, int height) {
  auto r = encodeCocoRle(mask, width, height);
  EXPECT_TRUE(r.ok());
  return r.ok() ? *r : std::string();
}

}  // namespace

namespace {

constexpr float kNan = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

// Encodes `m` with OpenCV (".png", ".jpg", ".tiff") into the byte string the decoders take.
std::string encode(const char* ext, const cv::Mat& m) {
  std::vector<uchar> buf;
  EXPECT_TRUE(cv::imencode(ext, m, buf)) << "cv::imencode(" << ext << ") failed";
  return std::string(buf.begin(), buf.end());
}

std::string floatBytes(const std::vector<float>& values) {
  std::string s(values.size() * sizeof(float), '\0');
  std::memcpy(s.data(), values.data(), s.size());
  return s;
}

PinholeIntrinsics intrinsics4x3() {
  PinholeIntrinsics k;
  k.width = 4;
  k.height = 3;
  k.fx = 100.0;
  k.fy = 50.0;
  k.cx = 1.5;
  k.cy = 1.0;
  return k;
}

DepthImage depth4x3(float z) { return DepthImage{4, 3, std::vector<float>(12, z)}; }

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// decodeColourImage

TEST(DecodeColourImage, DecodesPngInRgbOrderRowMajor) {
  // OpenCV matrices are BGR; the decoder must hand back RGB.
  cv::Mat bgr(2, 3, CV_8UC3);
  for (int v = 0; v < 2; ++v) {
    for (int u = 0; u < 3; ++u) {
      bgr.at<cv::Vec3b>(v, u) = cv::Vec3b(static_cast<uchar>(10 + u), static_cast<uchar>(100 + v),
                                          static_cast<uchar>(200 + 10 * v + u));
    }
  }
  const auto img = decodeColourImage(encode(".png", bgr));
  ASSERT_TRUE(img.ok()) << img.error().message;
  EXPECT_EQ(img->width, 3);
  EXPECT_EQ(img->height, 2);
  ASSERT_EQ(img->pixels.size(), 6u);
  for (int v = 0; v < 2; ++v) {
    for (int u = 0; u < 3; ++u) {
      const Rgb p = img->pixels[static_cast<std::size_t>(v) * 3 + u];
      EXPECT_EQ(p.r, 200 + 10 * v + u) << "u=" << u << " v=" << v;
      EXPECT_EQ(p.g, 100 + v) << "u=" << u << " v=" << v;
      EXPECT_EQ(p.b, 10 + u) << "u=" << u << " v=" << v;
    }
  }
}

TEST(DecodeColourImage, DecodesJpegApproximately) {
  // A uniform image survives JPEG nearly unchanged; red must stay in r, not b.
  cv::Mat bgr(16, 24, CV_8UC3, cv::Scalar(40, 90, 220));  // B, G, R
  const auto img = decodeColourImage(encode(".jpg", bgr));
  ASSERT_TRUE(img.ok()) << img.error().message;
  EXPECT_EQ(img->width, 24);
  EXPECT_EQ(img->height, 16);
  ASSERT_EQ(img->pixels.size(), 16u * 24u);
  for (const Rgb& p : img->pixels) {
    EXPECT_NEAR(p.r, 220, 4);
    EXPECT_NEAR(p.g, 90, 4);
    EXPECT_NEAR(p.b, 40, 4);
  }
}

TEST(DecodeColourImage, ExpandsGreyPngToRgb) {
  cv::Mat grey(3, 2, CV_8UC1);
  for (int i = 0; i < 6; ++i) grey.at<uchar>(i / 2, i % 2) = static_cast<uchar>(30 * i + 7);
  const auto img = decodeColourImage(encode(".png", grey));
  ASSERT_TRUE(img.ok()) << img.error().message;
  EXPECT_EQ(img->width, 2);
  EXPECT_EQ(img->height, 3);
  ASSERT_EQ(img->pixels.size(), 6u);
  for (int i = 0; i < 6; ++i) {
    const Rgb expected{static_cast<std::uint8_t>(30 * i + 7), static_cast<std::uint8_t>(30 * i + 7),
                       static_cast<std::uint8_t>(30 * i + 7)};
    EXPECT_EQ(img->pixels[i], expected) << "pixel " << i;
  }
}

TEST(DecodeColourImage, DropsAlphaChannel) {
  cv::Mat bgra(1, 2, CV_8UC4, cv::Scalar(1, 2, 3, 0));
  const auto img = decodeColourImage(encode(".png", bgra));
  ASSERT_TRUE(img.ok()) << img.error().message;
  ASSERT_EQ(img->pixels.size(), 2u);
  EXPECT_EQ(img->pixels[0], (Rgb{3, 2, 1}));
  EXPECT_EQ(img->pixels[1], (Rgb{3, 2, 1}));
}

TEST(DecodeColourImage, Converts16BitPngTo8BitByHighByte) {
  // The decoder reads with IMREAD_COLOR, so OpenCV reduces 16-bit colour to 8 bits (value >> 8)
  // instead of the image being rejected.
  cv::Mat bgr16(2, 2, CV_16UC3, cv::Scalar(1000, 30000, 65535));  // B, G, R
  const auto img = decodeColourImage(encode(".png", bgr16));
  ASSERT_TRUE(img.ok()) << img.error().message;
  ASSERT_EQ(img->pixels.size(), 4u);
  for (const Rgb& p : img->pixels) {
    EXPECT_EQ(p.r, 65535 >> 8);
    EXPECT_EQ(p.g, 30000 >> 8);
    EXPECT_EQ(p.b, 1000 >> 8);
  }
}

TEST(DecodeColourImage, RejectsEmptyBytes) {
  const auto img = decodeColourImage("");
  ASSERT_FALSE(img.ok());
  EXPECT_EQ(img.error().code, ErrorCode::kInvalidArgument);
  EXPECT_TRUE(contains(img.error().message, "empty")) << img.error().message;
}

TEST(DecodeColourImage, RejectsGarbageBytes) {
  const auto img = decodeColourImage(std::string("this is not an image \x01\x02\xff", 24));
  ASSERT_FALSE(img.ok());
  EXPECT_EQ(img.error().code, ErrorCode::kInvalidArgument);
}

TEST(DecodeColourImage, RejectsTruncatedPng) {
  cv::Mat bgr(32, 32, CV_8UC3, cv::Scalar(1, 2, 3));
  const std::string png = encode(".png", bgr);
  const auto img = decodeColourImage(std::string_view(png).substr(0, png.size() / 2));
  EXPECT_FALSE(img.ok());
}

TEST(DecodeColourImage, RejectsImagesWiderThan16384) {
  cv::Mat wide(1, 16385, CV_8UC3, cv::Scalar(0, 0, 0));
  const auto img = decodeColourImage(encode(".png", wide));
  ASSERT_FALSE(img.ok());
  EXPECT_EQ(img.error().code, ErrorCode::kOutOfRange);
}

// ---------------------------------------------------------------------------------------------
// decodeDepthImage

TEST(DecodeDepthImage, Decodes16BitPngWithScale) {
  cv::Mat d(2, 3, CV_16UC1);
  d.at<std::uint16_t>(0, 0) = 5000;
  d.at<std::uint16_t>(0, 1) = 0;
  d.at<std::uint16_t>(0, 2) = 2500;
  d.at<std::uint16_t>(1, 0) = 65535;
  d.at<std::uint16_t>(1, 1) = 1;
  d.at<std::uint16_t>(1, 2) = 12345;
  const auto depth = decodeDepthImage(encode(".png", d), 5000.0);
  ASSERT_TRUE(depth.ok()) << depth.error().message;
  EXPECT_EQ(depth->width, 3);
  EXPECT_EQ(depth->height, 2);
  ASSERT_EQ(depth->depth_m.size(), 6u);
  EXPECT_FLOAT_EQ(depth->depth_m[0], 1.0f);
  EXPECT_TRUE(std::isnan(depth->depth_m[1])) << "0 means no reading";
  EXPECT_FLOAT_EQ(depth->depth_m[2], 0.5f);
  EXPECT_FLOAT_EQ(depth->depth_m[3], 65535.0f / 5000.0f);
  EXPECT_FLOAT_EQ(depth->depth_m[4], 1.0f / 5000.0f);
  EXPECT_FLOAT_EQ(depth->depth_m[5], 12345.0f / 5000.0f);
}

TEST(DecodeDepthImage, ScaleOf1000MeansMillimetres) {
  cv::Mat d(1, 1, CV_16UC1, cv::Scalar(1500));
  const auto depth = decodeDepthImage(encode(".png", d), 1000.0);
  ASSERT_TRUE(depth.ok()) << depth.error().message;
  ASSERT_EQ(depth->depth_m.size(), 1u);
  EXPECT_FLOAT_EQ(depth->depth_m[0], 1.5f);
}

TEST(DecodeDepthImage, DecodesFloatTiffInMetres) {
  cv::Mat d(2, 3, CV_32FC1);
  d.at<float>(0, 0) = 1.25f;
  d.at<float>(0, 1) = 0.0f;
  d.at<float>(0, 2) = 3.5f;
  d.at<float>(1, 0) = kNan;
  d.at<float>(1, 1) = -2.0f;
  d.at<float>(1, 2) = kInf;
  const auto depth = decodeDepthImage(encode(".tiff", d), 5000.0);  // scale unused for float
  ASSERT_TRUE(depth.ok()) << depth.error().message;
  EXPECT_EQ(depth->width, 3);
  EXPECT_EQ(depth->height, 2);
  ASSERT_EQ(depth->depth_m.size(), 6u);
  EXPECT_FLOAT_EQ(depth->depth_m[0], 1.25f);
  EXPECT_TRUE(std::isnan(depth->depth_m[1])) << "0 means no reading";
  EXPECT_FLOAT_EQ(depth->depth_m[2], 3.5f);
  EXPECT_TRUE(std::isnan(depth->depth_m[3]));
  EXPECT_TRUE(std::isnan(depth->depth_m[4])) << "negative depth is no reading";
  EXPECT_TRUE(std::isnan(depth->depth_m[5])) << "infinite depth is no reading";
}

TEST(DecodeDepthImage, RejectsBadDepthScale) {
  cv::Mat d(2, 2, CV_16UC1, cv::Scalar(5000));
  const std::string png = encode(".png", d);
  ASSERT_TRUE(decodeDepthImage(png, 5000.0).ok());
  for (double scale :
       {0.0, -0.0, -5000.0, std::numeric_limits<double>::quiet_NaN(),
        std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()}) {
    const auto depth = decodeDepthImage(png, scale);
    ASSERT_FALSE(depth.ok()) << "scale " << scale;
    EXPECT_EQ(depth.error().code, ErrorCode::kInvalidArgument) << "scale " << scale;
    EXPECT_TRUE(contains(depth.error().message, "scale")) << depth.error().message;
  }
}

TEST(DecodeDepthImage, RejectsThreeChannelImage) {
  cv::Mat d(2, 2, CV_16UC3, cv::Scalar(5000, 5000, 5000));
  const auto depth = decodeDepthImage(encode(".png", d), 5000.0);
  ASSERT_FALSE(depth.ok());
  EXPECT_EQ(depth.error().code, ErrorCode::kInvalidArgument);
  EXPECT_TRUE(contains(depth.error().message, "one channel")) << depth.error().message;
}

TEST(DecodeDepthImage, Rejects8BitImage) {
  cv::Mat d(2, 2, CV_8UC1, cv::Scalar(50));
  const auto depth = decodeDepthImage(encode(".png", d), 5000.0);
  ASSERT_FALSE(depth.ok());
  EXPECT_EQ(depth.error().code, ErrorCode::kInvalidArgument);
  EXPECT_TRUE(contains(depth.error().message, "16-bit")) << depth.error().message;
}

TEST(DecodeDepthImage, RejectsEmptyAndGarbageBytes) {
  const auto empty = decodeDepthImage("", 5000.0);
  ASSERT_FALSE(empty.ok());
  EXPECT_EQ(empty.error().code, ErrorCode::kInvalidArgument);
  const auto garbage = decodeDepthImage("\x89PNG but not really", 5000.0);
  ASSERT_FALSE(garbage.ok());
  EXPECT_EQ(garbage.error().code, ErrorCode::kInvalidArgument);
}

// ---------------------------------------------------------------------------------------------
// depthFromFloat32

TEST(DepthFromFloat32, WrapsLittleEndianFloats) {
  const auto depth = depthFromFloat32(floatBytes({1.5f, 2.0f, 0.25f, 4.0f, 7.0f, 0.5f}), 3, 2);
  ASSERT_TRUE(depth.ok()) << depth.error().message;
  EXPECT_EQ(depth->width, 3);
  EXPECT_EQ(depth->height, 2);
  EXPECT_EQ(depth->depth_m, (std::vector<float>{1.5f, 2.0f, 0.25f, 4.0f, 7.0f, 0.5f}));
}

TEST(DepthFromFloat32, InvalidValuesBecomeNan) {
  const auto depth = depthFromFloat32(floatBytes({-1.0f, kNan, 0.0f, kInf, -kInf, 2.0f}), 2, 3);
  ASSERT_TRUE(depth.ok()) << depth.error().message;
  ASSERT_EQ(depth->depth_m.size(), 6u);
  for (int i = 0; i < 5; ++i) EXPECT_TRUE(std::isnan(depth->depth_m[i])) << "value " << i;
  EXPECT_FLOAT_EQ(depth->depth_m[5], 2.0f);
}

TEST(DepthFromFloat32, RejectsWrongByteCount) {
  const std::string bytes = floatBytes({1.0f, 1.0f, 1.0f, 1.0f});
  EXPECT_TRUE(depthFromFloat32(bytes, 2, 2).ok());
  for (std::size_t n : {std::size_t{0}, std::size_t{15}, std::size_t{17}, std::size_t{12}}) {
    const std::string wrong = n <= bytes.size() ? bytes.substr(0, n) : bytes + std::string(1, '\0');
    const auto depth = depthFromFloat32(wrong, 2, 2);
    ASSERT_FALSE(depth.ok()) << n << " bytes";
    EXPECT_EQ(depth.error().code, ErrorCode::kInvalidArgument);
    EXPECT_TRUE(contains(depth.error().message, "16")) << depth.error().message;
  }
}

TEST(DepthFromFloat32, RejectsNonPositiveOrHugeSize) {
  const std::string bytes = floatBytes({1.0f, 1.0f, 1.0f, 1.0f});
  for (const auto& [w, h] : std::vector<std::pair<int, int>>{
           {0, 4}, {4, 0}, {0, 0}, {-2, -2}, {-1, 4}, {4, -1}, {16385, 1}, {1, 16385}}) {
    const auto depth = depthFromFloat32(bytes, w, h);
    ASSERT_FALSE(depth.ok()) << w << "x" << h;
    EXPECT_EQ(depth.error().code, ErrorCode::kInvalidArgument) << w << "x" << h;
  }
}

// ---------------------------------------------------------------------------------------------
// makeOrganizedCloud

TEST(MakeOrganizedCloud, BackProjectsThroughIntrinsics) {
  const PinholeIntrinsics k = intrinsics4x3();
  DepthImage depth = depth4x3(1.0f);
  depth.depth_m[2 * 4 + 3] = 2.0f;  // (u=3, v=2)
  depth.depth_m[0] = 0.5f;          // (u=0, v=0)
  depth.depth_m[1 * 4 + 2] = kNan;  // (u=2, v=1)
  const auto cloud = makeOrganizedCloud(depth, nullptr, k);
  ASSERT_TRUE(cloud.ok()) << cloud.error().message;
  EXPECT_EQ(cloud->width, 4);
  EXPECT_EQ(cloud->height, 3);
  ASSERT_EQ(cloud->size(), 12u);
  EXPECT_TRUE(cloud->colours.empty());

  const Eigen::Vector3f p = cloud->points_C[2 * 4 + 3];
  EXPECT_NEAR(p.x(), (3 - 1.5) / 100.0 * 2.0, 1e-6);
  EXPECT_NEAR(p.y(), (2 - 1.0) / 50.0 * 2.0, 1e-6);
  EXPECT_FLOAT_EQ(p.z(), 2.0f);

  const Eigen::Vector3f q = cloud->points_C[0];
  EXPECT_NEAR(q.x(), (0 - 1.5) / 100.0 * 0.5, 1e-6);
  EXPECT_NEAR(q.y(), (0 - 1.0) / 50.0 * 0.5, 1e-6);
  EXPECT_FLOAT_EQ(q.z(), 0.5f);

  EXPECT_FALSE(cloud->validAt(1 * 4 + 2));
  EXPECT_TRUE(std::isnan(cloud->points_C[1 * 4 + 2].x()));
  EXPECT_TRUE(std::isnan(cloud->points_C[1 * 4 + 2].y()));

  // Every valid point agrees with PinholeIntrinsics::backProject.
  for (int v = 0; v < 3; ++v) {
    for (int u = 0; u < 4; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * 4 + u;
      if (!cloud->validAt(i)) continue;
      const Eigen::Vector3f expected = k.backProject(u, v, depth.depth_m[i]);
      EXPECT_NEAR((cloud->points_C[i] - expected).norm(), 0.0f, 1e-6f) << "u=" << u << " v=" << v;
    }
  }
}

TEST(MakeOrganizedCloud, CopiesColours) {
  const PinholeIntrinsics k = intrinsics4x3();
  ColourImage colour;
  colour.width = 4;
  colour.height = 3;
  for (int i = 0; i < 12; ++i) {
    colour.pixels.push_back(
        Rgb{static_cast<std::uint8_t>(i), static_cast<std::uint8_t>(2 * i), std::uint8_t{7}});
  }
  const auto cloud = makeOrganizedCloud(depth4x3(1.0f), &colour, k);
  ASSERT_TRUE(cloud.ok()) << cloud.error().message;
  ASSERT_EQ(cloud->colours.size(), 12u);
  for (int i = 0; i < 12; ++i) EXPECT_EQ(cloud->colours[i], colour.pixels[i]) << "pixel " << i;
}

TEST(MakeOrganizedCloud, RejectsDepthSizeDifferentFromIntrinsics) {
  PinholeIntrinsics k = intrinsics4x3();
  k.width = 5;
  const auto wide = makeOrganizedCloud(depth4x3(1.0f), nullptr, k);
  ASSERT_FALSE(wide.ok());
  EXPECT_EQ(wide.error().code, ErrorCode::kInvalidArgument);
  EXPECT_TRUE(contains(wide.error().message, "4x3")) << wide.error().message;
  EXPECT_TRUE(contains(wide.error().message, "5x3")) << wide.error().message;

  k = intrinsics4x3();
  k.height = 4;
  EXPECT_FALSE(makeOrganizedCloud(depth4x3(1.0f), nullptr, k).ok());
}

TEST(MakeOrganizedCloud, RejectsColourSizeDifferentFromDepth) {
  const PinholeIntrinsics k = intrinsics4x3();
  ColourImage colour{3, 3, std::vector<Rgb>(9)};
  const auto cloud = makeOrganizedCloud(depth4x3(1.0f), &colour, k);
  ASSERT_FALSE(cloud.ok());
  EXPECT_EQ(cloud.error().code, ErrorCode::kInvalidArgument);
  EXPECT_TRUE(contains(cloud.error().message, "colour")) << cloud.error().message;

  ColourImage tall{4, 4, std::vector<Rgb>(16)};
  EXPECT_FALSE(makeOrganizedCloud(depth4x3(1.0f), &tall, k).ok());
}

TEST(MakeOrganizedCloud, RejectsInvalidIntrinsics) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<PinholeIntrinsics> bad(8, intrinsics4x3());
  bad[0].fx = 0.0;
  bad[1].fx = -100.0;
  bad[2].fy = 0.0;
  bad[3].fy = inf;
  bad[4].fx = nan;
  bad[5].cx = nan;
  bad[6].cy = inf;
  bad[7].width = 0;  // and the depth is 4x3, but the intrinsics fail first
  for (std::size_t i = 0; i < bad.size(); ++i) {
    const auto cloud = makeOrganizedCloud(depth4x3(1.0f), nullptr, bad[i]);
    ASSERT_FALSE(cloud.ok()) << "case " << i;
    EXPECT_EQ(cloud.error().code, ErrorCode::kInvalidArgument) << "case " << i;
    EXPECT_TRUE(contains(cloud.error().message, "intrinsics")) << cloud.error().message;
  }
}

// A DepthImage whose width and height disagree with the length of depth_m is malformed input;
// the header promises an Error for it, never a crash. Run in a child process so that a crash
// fails only this test.
namespace {

// Death-test child: back-projects a 64x64 depth image that holds only 3 values.
[[noreturn]] void backProjectShortDepthAndExit() {
  DepthImage depth{64, 64, std::vector<float>(3, 1.0f)};
  PinholeIntrinsics k;
  k.width = 64;
  k.height = 64;
  k.fx = k.fy = 500.0;
  k.cx = k.cy = 32.0;
  const bool accepted = makeOrganizedCloud(depth, nullptr, k).ok();
  std::cerr << (accepted ? "accepted" : "rejected") << std::endl;
  std::exit(accepted ? 1 : 0);
}

}  // namespace

TEST(MakeOrganizedCloud, RejectsDepthBufferShorterThanItsSize) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(backProjectShortDepthAndExit(), ::testing::ExitedWithCode(0), "rejected");
}

TEST(MakeOrganizedCloud, RejectsColourBufferShorterThanItsSize) {
  const PinholeIntrinsics k = intrinsics4x3();
  ColourImage colour{4, 3, std::vector<Rgb>(5)};
  const auto cloud = makeOrganizedCloud(depth4x3(1.0f), &colour, k);
  EXPECT_FALSE(cloud.ok()) << "accepted 5 colour pixels for a 4x3 image";
}

// ---------------------------------------------------------------------------------------------
// readOrganizedPcd

namespace {

class ReadOrganizedPcd : public ::testing::Test {
 protected:
  void SetUp() override {
    std::random_device rd;
    dir_ = std::filesystem::temp_directory_path() /
           ("semmap_decode_test_" + std::to_string(rd()) + "_" + std::to_string(rd()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  std::string write(const std::string& name, const std::string& text) const {
    const std::filesystem::path p = dir_ / name;
    std::ofstream(p, std::ios::binary) << text;
    return p.string();
  }
  std::filesystem::path dir_;
};

std::string pcdHeader(const std::string& fields, const std::string& size, const std::string& type,
                      const std::string& count, int width, int height) {
  return "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS " + fields + "\nSIZE " +
         size + "\nTYPE " + type + "\nCOUNT " + count + "\nWIDTH " + std::to_string(width) +
         "\nHEIGHT " + std::to_string(height) + "\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " +
         std::to_string(width * height) + "\nDATA ascii\n";
}

// Ends a death-test child: exit code 0 and "rejected" when the input was refused.
[[noreturn]] void exitWithVerdict(bool accepted) {
  std::cerr << (accepted ? "accepted" : "rejected") << std::endl;
  std::exit(accepted ? 1 : 0);
}

}  // namespace

TEST_F(ReadOrganizedPcd, ReadsOrganizedXyzrgbAscii) {
  // 4 x 3 points; point i is (0.1 i, -0.05 i, 1 + 0.25 i) with colour (i, 10 i, 255 - i), except
  // point 5, which is NaN. rgb is packed 0x00RRGGBB.
  std::string text = pcdHeader("x y z rgb", "4 4 4 4", "F F F U", "1 1 1 1", 4, 3);
  for (int i = 0; i < 12; ++i) {
    const std::uint32_t rgb = (static_cast<std::uint32_t>(i) << 16) |
                              (static_cast<std::uint32_t>(10 * i) << 8) |
                              static_cast<std::uint32_t>(255 - i);
    if (i == 5) {
      text += "nan nan nan " + std::to_string(rgb) + "\n";
    } else {
      text += std::to_string(0.1 * i) + " " + std::to_string(-0.05 * i) + " " +
              std::to_string(1.0 + 0.25 * i) + " " + std::to_string(rgb) + "\n";
    }
  }
  const auto cloud = readOrganizedPcd(write("organized.pcd", text));
  ASSERT_TRUE(cloud.ok()) << cloud.error().message;
  EXPECT_EQ(cloud->width, 4);
  EXPECT_EQ(cloud->height, 3);
  ASSERT_EQ(cloud->size(), 12u);
  ASSERT_EQ(cloud->colours.size(), 12u);
  for (int i = 0; i < 12; ++i) {
    if (i == 5) {
      EXPECT_FALSE(cloud->validAt(i));
      EXPECT_TRUE(std::isnan(cloud->points_C[i].x()));
      EXPECT_TRUE(std::isnan(cloud->points_C[i].y()));
      continue;
    }
    EXPECT_TRUE(cloud->validAt(i)) << "point " << i;
    EXPECT_NEAR(cloud->points_C[i].x(), 0.1 * i, 1e-5) << "point " << i;
    EXPECT_NEAR(cloud->points_C[i].y(), -0.05 * i, 1e-5) << "point " << i;
    EXPECT_NEAR(cloud->points_C[i].z(), 1.0 + 0.25 * i, 1e-5) << "point " << i;
    EXPECT_EQ(cloud->colours[i],
              (Rgb{static_cast<std::uint8_t>(i), static_cast<std::uint8_t>(10 * i),
                   static_cast<std::uint8_t>(255 - i)}))
        << "point " << i;
  }
}

TEST_F(ReadOrganizedPcd, ReadsXyzWithoutColours) {
  std::string text = pcdHeader("x y z", "4 4 4", "F F F", "1 1 1", 2, 2);
  text += "0 0 1\n1 0 1\n0 1 1\nnan nan nan\n";
  const auto cloud = readOrganizedPcd(write("xyz.pcd", text));
  ASSERT_TRUE(cloud.ok()) << cloud.error().message;
  EXPECT_EQ(cloud->width, 2);
  EXPECT_EQ(cloud->height, 2);
  ASSERT_EQ(cloud->size(), 4u);
  EXPECT_TRUE(cloud->colours.empty());
  EXPECT_FLOAT_EQ(cloud->points_C[1].x(), 1.0f);
  EXPECT_FLOAT_EQ(cloud->points_C[2].y(), 1.0f);
  EXPECT_FALSE(cloud->validAt(3));
}

TEST_F(ReadOrganizedPcd, RejectsUnorganizedCloud) {
  std::string text = pcdHeader("x y z", "4 4 4", "F F F", "1 1 1", 4, 1);
  text += "0 0 1\n1 0 1\n0 1 1\n1 1 1\n";
  const auto cloud = readOrganizedPcd(write("unorganized.pcd", text));
  ASSERT_FALSE(cloud.ok());
  EXPECT_EQ(cloud.error().code, ErrorCode::kInvalidArgument);
  EXPECT_TRUE(contains(cloud.error().message, "organized")) << cloud.error().message;
}

TEST_F(ReadOrganizedPcd, RejectsMissingFile) {
  const auto cloud = readOrganizedPcd((dir_ / "does_not_exist.pcd").string());
  ASSERT_FALSE(cloud.ok());
  EXPECT_EQ(cloud.error().code, ErrorCode::kNotFound);
}

TEST_F(ReadOrganizedPcd, RejectsTruncatedBinaryBody) {
  std::string text = pcdHeader("x y z", "4 4 4", "F F F", "1 1 1", 2, 2);
  text.replace(text.find("DATA ascii"), 10, "DATA binary");
  text += std::string("\x01\x02\x03", 3);
  const auto cloud = readOrganizedPcd(write("truncated.pcd", text));
  EXPECT_FALSE(cloud.ok());
}

TEST_F(ReadOrganizedPcd, RejectsCloudWithoutXAndY) {
  // Only "z" is present: the reader must not invent x = y = 0.
  std::string text = pcdHeader("z", "4", "F", "1", 2, 2);
  text += "1\n2\n3\n4\n";
  const auto cloud = readOrganizedPcd(write("z_only.pcd", text));
  EXPECT_FALSE(cloud.ok()) << "a PCD without x and y was read as a cloud of (0, 0, z) points";
}

// The garbage and empty-file cases run in a child process: a crash inside the reader must fail
// this test, not end the whole test program. The "fast" (fork) style lets the child read the
// parent's file, which the parent's TearDown then removes even when the child crashed.
TEST_F(ReadOrganizedPcd, RejectsGarbageFileWithoutCrashing) {
  GTEST_FLAG_SET(death_test_style, "fast");
  const std::string path =
      write("garbage.pcd", std::string("not a point cloud\n\x01\x02\xff\n", 22));
  EXPECT_EXIT(exitWithVerdict(readOrganizedPcd(path).ok()), ::testing::ExitedWithCode(0),
              "rejected");
}

TEST_F(ReadOrganizedPcd, RejectsEmptyFileWithoutCrashing) {
  GTEST_FLAG_SET(death_test_style, "fast");
  const std::string path = write("empty.pcd", "");
  EXPECT_EXIT(exitWithVerdict(readOrganizedPcd(path).ok()), ::testing::ExitedWithCode(0),
              "rejected");
}

// ---------------------------------------------------------------------------------------------
// parseInstanceList

TEST(ParseInstanceList, ParsesArrayAndNormalizesClasses) {
  const auto list = parseInstanceList(
      R"([{"id": 1, "class": "cup", "score": 0.9},
          {"id": 7, "class": " Dining_Table ", "score": 0},
          {"id": 65535, "class_name": "TV"}])");
  ASSERT_TRUE(list.ok()) << list.error().message;
  ASSERT_EQ(list->size(), 3u);
  EXPECT_EQ((*list)[0].id, 1u);
  EXPECT_EQ((*list)[0].class_name, "cup");
  EXPECT_FLOAT_EQ((*list)[0].score, 0.9f);
  EXPECT_EQ((*list)[1].id, 7u);
  EXPECT_EQ((*list)[1].class_name, "dining table");
  EXPECT_FLOAT_EQ((*list)[1].score, 0.0f);
  EXPECT_EQ((*list)[2].id, 65535u);
  EXPECT_EQ((*list)[2].class_name, "tv");
  EXPECT_FLOAT_EQ((*list)[2].score, 1.0f) << "score defaults to 1";
}

TEST(ParseInstanceList, AcceptsObjectWithInstances) {
  const auto list =
      parseInstanceList(R"({"frame": 3, "instances": [{"id": 2, "class": "bottle", "score": 1}]})");
  ASSERT_TRUE(list.ok()) << list.error().message;
  ASSERT_EQ(list->size(), 1u);
  EXPECT_EQ((*list)[0].id, 2u);
  EXPECT_EQ((*list)[0].class_name, "bottle");
  EXPECT_FLOAT_EQ((*list)[0].score, 1.0f);
}

TEST(ParseInstanceList, AcceptsEmptyArray) {
  const auto list = parseInstanceList("[]");
  ASSERT_TRUE(list.ok()) << list.error().message;
  EXPECT_TRUE(list->empty());
}

TEST(ParseInstanceList, RejectsObjectWithoutInstances) {
  const auto list = parseInstanceList(R"({"detections": []})");
  ASSERT_FALSE(list.ok());
  EXPECT_EQ(list.error().code, ErrorCode::kInvalidArgument);
}

TEST(ParseInstanceList, RejectsDuplicateIds) {
  const auto list =
      parseInstanceList(R"([{"id": 4, "class": "cup"}, {"id": 4, "class": "bottle"}])");
  ASSERT_FALSE(list.ok());
  EXPECT_EQ(list.error().code, ErrorCode::kInvalidArgument);
  EXPECT_TRUE(contains(list.error().message, "4")) << list.error().message;
  EXPECT_TRUE(contains(list.error().message, "twice")) << list.error().message;
}

TEST(ParseInstanceList, RejectsIdsOutOfRange) {
  for (const char* json : {R"([{"id": 0, "class": "cup"}])", R"([{"id": 70000, "class": "cup"}])",
                           R"([{"id": -1, "class": "cup"}])", R"([{"id": 65536, "class": "cup"}])",
                           R"([{"id": 18446744073709551615, "class": "cup"}])"}) {
    const auto list = parseInstanceList(json);
    ASSERT_FALSE(list.ok()) << json;
    EXPECT_EQ(list.error().code, ErrorCode::kOutOfRange) << json;
    EXPECT_TRUE(contains(list.error().message, "instances[0].id")) << list.error().message;
  }
}

TEST(ParseInstanceList, RejectsNonIntegerOrMissingId) {
  for (const char* json : {R"([{"id": "1", "class": "cup"}])", R"([{"id": 1.5, "class": "cup"}])",
                           R"([{"class": "cup"}])", R"([{"id": null, "class": "cup"}])"}) {
    const auto list = parseInstanceList(json);
    ASSERT_FALSE(list.ok()) << json;
    EXPECT_EQ(list.error().code, ErrorCode::kInvalidArgument) << json;
  }
}

TEST(ParseInstanceList, RejectsMissingOrEmptyClass) {
  for (const char* json :
       {R"([{"id": 1}])", R"([{"id": 1, "class": ""}])", R"([{"id": 1, "class": "  _ "}])",
        R"([{"id": 1, "class": 3}])", R"([{"id": 1, "class": null}])"}) {
    const auto list = parseInstanceList(json);
    ASSERT_FALSE(list.ok()) << json;
    EXPECT_EQ(list.error().code, ErrorCode::kInvalidArgument) << json;
    EXPECT_TRUE(contains(list.error().message, "class")) << list.error().message;
  }
}

TEST(ParseInstanceList, ReportsTheIndexOfTheBadInstance) {
  const auto list = parseInstanceList(R"([{"id": 1, "class": "cup"}, {"id": 2}])");
  ASSERT_FALSE(list.ok());
  EXPECT_TRUE(contains(list.error().message, "instances[1]")) << list.error().message;
}

TEST(ParseInstanceList, RejectsScoreOutOfRange) {
  for (const char* json : {R"([{"id": 1, "class": "cup", "score": 1.5}])",
                           R"([{"id": 1, "class": "cup", "score": -0.01}])"}) {
    const auto list = parseInstanceList(json);
    ASSERT_FALSE(list.ok()) << json;
    EXPECT_EQ(list.error().code, ErrorCode::kOutOfRange) << json;
    EXPECT_TRUE(contains(list.error().message, "score")) << list.error().message;
  }
}

TEST(ParseInstanceList, RejectsScoreThatIsNotANumber) {
  for (const char* json : {R"([{"id": 1, "class": "cup", "score": "0.9"}])",
                           R"([{"id": 1, "class": "cup", "score": null}])",
                           R"([{"id": 1, "class": "cup", "score": true}])"}) {
    const auto list = parseInstanceList(json);
    ASSERT_FALSE(list.ok()) << json;
    EXPECT_EQ(list.error().code, ErrorCode::kInvalidArgument) << json;
  }
}

TEST(ParseInstanceList, RejectsInvalidJson) {
  for (const char* json : {"", "not json", "[{\"id\": 1, \"class\": \"cup\"", "[1,]"}) {
    const auto list = parseInstanceList(json);
    ASSERT_FALSE(list.ok()) << json;
    EXPECT_EQ(list.error().code, ErrorCode::kInvalidArgument) << json;
    EXPECT_TRUE(contains(list.error().message, "JSON")) << list.error().message;
  }
}

TEST(ParseInstanceList, RejectsNonArrays) {
  for (const char* json :
       {"42", "\"cup\"", "null", R"({"instances": {"id": 1}})", "[1]", R"([["id", 1]])"}) {
    const auto list = parseInstanceList(json);
    ASSERT_FALSE(list.ok()) << json;
    EXPECT_EQ(list.error().code, ErrorCode::kInvalidArgument) << json;
  }
}

// ---------------------------------------------------------------------------------------------
// decodeInstanceMask

namespace {

std::vector<InstanceInfo> instances(std::initializer_list<std::uint32_t> ids) {
  std::vector<InstanceInfo> out;
  for (std::uint32_t id : ids) out.push_back(InstanceInfo{id, "cup", 0.5f});
  return out;
}

}  // namespace

TEST(DecodeInstanceMask, Decodes8BitPng) {
  cv::Mat m(3, 4, CV_8UC1, cv::Scalar(0));
  m.at<uchar>(0, 1) = 1;
  m.at<uchar>(2, 3) = 2;
  m.at<uchar>(1, 0) = 255;
  const auto mask = decodeInstanceMask(encode(".png", m), instances({1, 2, 255, 9}), 4, 3);
  ASSERT_TRUE(mask.ok()) << mask.error().message;
  EXPECT_EQ(mask->width, 4);
  EXPECT_EQ(mask->height, 3);
  std::vector<std::uint32_t> expected(12, 0);
  expected[0 * 4 + 1] = 1;
  expected[2 * 4 + 3] = 2;
  expected[1 * 4 + 0] = 255;
  EXPECT_EQ(mask->ids, expected);
  ASSERT_EQ(mask->instances.size(), 4u) << "listed instances without pixels are kept";
  EXPECT_EQ(mask->instances[3].id, 9u);
}

TEST(DecodeInstanceMask, Decodes16BitPng) {
  cv::Mat m(2, 3, CV_16UC1, cv::Scalar(0));
  m.at<std::uint16_t>(0, 0) = 300;
  m.at<std::uint16_t>(1, 2) = 65535;
  m.at<std::uint16_t>(1, 1) = 1;
  const auto mask = decodeInstanceMask(encode(".png", m), instances({1, 300, 65535}), 3, 2);
  ASSERT_TRUE(mask.ok()) << mask.error().message;
  EXPECT_EQ(mask->ids, (std::vector<std::uint32_t>{300, 0, 0, 0, 1, 65535}));
  EXPECT_EQ(mask->instances.size(), 3u);
}

TEST(DecodeInstanceMask, RejectsSizeMismatch) {
  cv::Mat m(3, 4, CV_8UC1, cv::Scalar(0));
  const std::string png = encode(".png", m);
  ASSERT_TRUE(decodeInstanceMask(png, {}, 4, 3).ok());
  for (const auto& [w, h] : std::vector<std::pair<int, int>>{{3, 4}, {4, 4}, {5, 3}, {0, 0}}) {
    const auto mask = decodeInstanceMask(png, {}, w, h);
    ASSERT_FALSE(mask.ok()) << w << "x" << h;
    EXPECT_EQ(mask.error().code, ErrorCode::kInvalidArgument);
    EXPECT_TRUE(contains(mask.error().message, "4x3")) << mask.error().message;
  }
}

TEST(DecodeInstanceMask, RejectsUnlistedIdAndNamesIt) {
  cv::Mat m(3, 4, CV_8UC1, cv::Scalar(0));
  m.at<uchar>(0, 0) = 1;
  m.at<uchar>(2, 1) = 77;
  const auto mask = decodeInstanceMask(encode(".png", m), instances({1}), 4, 3);
  ASSERT_FALSE(mask.ok());
  EXPECT_EQ(mask.error().code, ErrorCode::kOutOfRange);
  EXPECT_TRUE(contains(mask.error().message, "77")) << mask.error().message;
  EXPECT_TRUE(contains(mask.error().message, "(1, 2)")) << mask.error().message;
}

TEST(DecodeInstanceMask, RejectsIdAbove255ListedFor8BitMask) {
  cv::Mat m(3, 4, CV_8UC1, cv::Scalar(0));
  const auto mask = decodeInstanceMask(encode(".png", m), instances({1, 300}), 4, 3);
  ASSERT_FALSE(mask.ok());
  EXPECT_EQ(mask.error().code, ErrorCode::kOutOfRange);
  EXPECT_TRUE(contains(mask.error().message, "300")) << mask.error().message;
}

TEST(DecodeInstanceMask, RejectsListedIdsOutsideRange) {
  cv::Mat m(2, 2, CV_16UC1, cv::Scalar(0));
  const std::string png = encode(".png", m);
  for (std::uint32_t id : {0u, 65536u, 70000u}) {
    const auto mask = decodeInstanceMask(png, instances({id}), 2, 2);
    ASSERT_FALSE(mask.ok()) << "id " << id;
    EXPECT_EQ(mask.error().code, ErrorCode::kOutOfRange) << "id " << id;
  }
}

TEST(DecodeInstanceMask, RejectsMultiChannelAndFloatImages) {
  cv::Mat colour(3, 4, CV_8UC3, cv::Scalar(1, 1, 1));
  const auto c = decodeInstanceMask(encode(".png", colour), instances({1}), 4, 3);
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.error().code, ErrorCode::kInvalidArgument);
  EXPECT_TRUE(contains(c.error().message, "one-channel")) << c.error().message;

  cv::Mat f(3, 4, CV_32FC1, cv::Scalar(1.0f));
  const auto t = decodeInstanceMask(encode(".tiff", f), instances({1}), 4, 3);
  ASSERT_FALSE(t.ok());
  EXPECT_EQ(t.error().code, ErrorCode::kInvalidArgument);
}

TEST(DecodeInstanceMask, RejectsEmptyAndGarbageBytes) {
  EXPECT_FALSE(decodeInstanceMask("", instances({1}), 4, 3).ok());
  EXPECT_FALSE(decodeInstanceMask("garbage", instances({1}), 4, 3).ok());
}

// ---------------------------------------------------------------------------------------------
// decodeCocoRle / encodeCocoRle

namespace {

// 5 x 3 (w x h) mask with column-major runs 3, 2, 5, 1, 4:
//   row 0: 0 1 0 0 0
//   row 1: 0 1 0 1 0
//   row 2: 0 0 0 0 0
// COCO compressed: "3", "2", "5" (the third count is stored as is), then 1 - 2 = -1 -> 'O' and
// 4 - 5 = -1 -> 'O'.
const std::vector<std::uint8_t> kMask5x3 = {0, 1, 0, 0, 0,  //
                                            0, 1, 0, 1, 0,  //
                                            0, 0, 0, 0, 0};

std::string rleJson(const std::string& size, const std::string& counts) {
  return R"({"size": )" + size + R"(, "counts": )" + counts + "}";
}

}  // namespace

TEST(CocoRle, RoundTripsRandomMask) {
  std::mt19937 rng(12345);
  std::bernoulli_distribution inside(0.4);
  const int w = 37, h = 23;
  std::vector<std::uint8_t> mask(static_cast<std::size_t>(w) * h);
  for (auto& m : mask) m = inside(rng) ? 1 : 0;
  const std::string rle = encodeRle(mask, w, h);
  const auto decoded = decodeCocoRle(rle, w, h);
  ASSERT_TRUE(decoded.ok()) << decoded.error().message << "\n" << rle;
  EXPECT_EQ(*decoded, mask);
}

TEST(CocoRle, RoundTripsLongRunsAndEdgeMasks) {
  // Long runs need several 5-bit groups; masks that start with 1 need a leading zero count.
  const int w = 200, h = 150;
  std::vector<std::uint8_t> blob(static_cast<std::size_t>(w) * h, 0);
  for (int v = 20; v < 130; ++v) {
    for (int u = 10; u < 190; ++u) blob[static_cast<std::size_t>(v) * w + u] = 1;
  }
  const std::vector<std::uint8_t> full(static_cast<std::size_t>(w) * h, 1);
  const std::vector<std::uint8_t> none(static_cast<std::size_t>(w) * h, 0);
  std::vector<std::uint8_t> corner = none;
  corner[0] = 1;
  for (const std::vector<std::uint8_t>* m :
       std::vector<const std::vector<std::uint8_t>*>{&blob, &full, &none, &corner}) {
    const auto decoded = decodeCocoRle(encodeRle(*m, w, h), w, h);
    ASSERT_TRUE(decoded.ok()) << decoded.error().message;
    EXPECT_EQ(*decoded, *m);
  }
}

TEST(CocoRle, EncodesNonZeroAsOne) {
  const std::vector<std::uint8_t> mask = {0, 7, 255, 1};
  const auto decoded = decodeCocoRle(encodeRle(mask, 2, 2), 2, 2);
  ASSERT_TRUE(decoded.ok()) << decoded.error().message;
  EXPECT_EQ(*decoded, (std::vector<std::uint8_t>{0, 1, 1, 1}));
}

TEST(CocoRle, MatchesPycocotoolsStrings) {
  // [[0, 1], [1, 1]]: column-major 0, 1, 1, 1 -> counts [1, 3] -> "13".
  EXPECT_EQ(encodeRle({0, 1, 1, 1}, 2, 2), R"({"counts":"13","size":[2,2]})");
  const auto tiny = decodeCocoRle(R"({"size": [2, 2], "counts": "13"})", 2, 2);
  ASSERT_TRUE(tiny.ok()) << tiny.error().message;
  EXPECT_EQ(*tiny, (std::vector<std::uint8_t>{0, 1, 1, 1}));

  // The delta coding of the fourth and later counts.
  EXPECT_EQ(encodeRle(kMask5x3, 5, 3), R"({"counts":"325OO","size":[3,5]})");
  const auto small = decodeCocoRle(rleJson("[3, 5]", R"("325OO")"), 5, 3);
  ASSERT_TRUE(small.ok()) << small.error().message;
  EXPECT_EQ(*small, kMask5x3);

  // 100 background pixels: 100 = 3 * 32 + 4 -> groups 4 (with the "more" bit, 'T') and 3 ('3').
  const std::vector<std::uint8_t> empty(100, 0);
  EXPECT_EQ(encodeRle(empty, 10, 10), R"({"counts":"T3","size":[10,10]})");
  const auto hundred = decodeCocoRle(rleJson("[10, 10]", R"("T3")"), 10, 10);
  ASSERT_TRUE(hundred.ok()) << hundred.error().message;
  EXPECT_EQ(*hundred, empty);
}

TEST(CocoRle, DecodesUncompressedCounts) {
  const auto mask = decodeCocoRle(rleJson("[3, 5]", "[3, 2, 5, 1, 4]"), 5, 3);
  ASSERT_TRUE(mask.ok()) << mask.error().message;
  EXPECT_EQ(*mask, kMask5x3);

  const auto zero_first = decodeCocoRle(rleJson("[2, 2]", "[0, 4]"), 2, 2);
  ASSERT_TRUE(zero_first.ok()) << zero_first.error().message;
  EXPECT_EQ(*zero_first, (std::vector<std::uint8_t>{1, 1, 1, 1}));
}

TEST(CocoRle, RejectsCountsWithWrongTotal) {
  for (const char* counts : {"[3, 2, 5, 1]", "[3, 2, 5, 1, 5]", "[]", R"("325O")", R"("325OP")",
                             R"("")", "[16]", "[9223372036854775807, 9223372036854775807]"}) {
    const auto mask = decodeCocoRle(rleJson("[3, 5]", counts), 5, 3);
    ASSERT_FALSE(mask.ok()) << counts;
    EXPECT_EQ(mask.error().code, ErrorCode::kInvalidArgument) << counts;
  }
  const auto short_total = decodeCocoRle(rleJson("[3, 5]", "[3, 2]"), 5, 3);
  ASSERT_FALSE(short_total.ok());
  EXPECT_TRUE(contains(short_total.error().message, "5")) << short_total.error().message;
  EXPECT_TRUE(contains(short_total.error().message, "15")) << short_total.error().message;
}

TEST(CocoRle, RejectsSizeMismatch) {
  // size is [height, width]; a transposed size must not be accepted.
  const std::string rle = rleJson("[3, 5]", "[15]");
  ASSERT_TRUE(decodeCocoRle(rle, 5, 3).ok());
  for (const auto& [w, h] : std::vector<std::pair<int, int>>{{3, 5}, {5, 4}, {4, 3}, {0, 0}}) {
    const auto mask = decodeCocoRle(rle, w, h);
    ASSERT_FALSE(mask.ok()) << w << "x" << h;
    EXPECT_EQ(mask.error().code, ErrorCode::kInvalidArgument);
    EXPECT_TRUE(contains(mask.error().message, "size")) << mask.error().message;
  }
}

TEST(CocoRle, RejectsBadCharacters) {
  // Valid characters are '0' (48) to 'o' (111).
  for (const char* counts : {R"("3 2")", R"("32/")", R"("32p")", R"("3~")", R"("3\u00e9")"}) {
    const auto mask = decodeCocoRle(rleJson("[3, 5]", counts), 5, 3);
    ASSERT_FALSE(mask.ok()) << counts;
    EXPECT_EQ(mask.error().code, ErrorCode::kInvalidArgument) << counts;
  }
  const auto mask = decodeCocoRle(rleJson("[3, 5]", R"("3!")"), 5, 3);
  ASSERT_FALSE(mask.ok());
  EXPECT_TRUE(contains(mask.error().message, "invalid character")) << mask.error().message;
}

TEST(CocoRle, RejectsStringEndingInsideANumber) {
  // 'T' has the continuation bit set, so another group must follow.
  const auto mask = decodeCocoRle(rleJson("[10, 10]", R"("T")"), 10, 10);
  ASSERT_FALSE(mask.ok());
  EXPECT_EQ(mask.error().code, ErrorCode::kInvalidArgument);
  EXPECT_TRUE(contains(mask.error().message, "ends inside")) << mask.error().message;
}

TEST(CocoRle, RejectsOverlongNumber) {
  // Thirteen groups with the continuation bit ('o' = 63) exceed 64 bits.
  const auto mask = decodeCocoRle(rleJson("[10, 10]", R"("ooooooooooooo0")"), 10, 10);
  ASSERT_FALSE(mask.ok());
  EXPECT_EQ(mask.error().code, ErrorCode::kOutOfRange);
}

TEST(CocoRle, RejectsNegativeCounts) {
  // Uncompressed.
  for (const char* counts : {"[-1, 16]", "[3, -2, 14]"}) {
    const auto mask = decodeCocoRle(rleJson("[3, 5]", counts), 5, 3);
    ASSERT_FALSE(mask.ok()) << counts;
    EXPECT_EQ(mask.error().code, ErrorCode::kInvalidArgument) << counts;
  }
  // Compressed: "O" is -1 as the first count; in "5;O" the third count (stored without delta)
  // is -1; in "325OF" the fifth count is 5 + (-10) = -5.
  for (const char* counts : {R"("O")", R"("5;O")", R"("325OF")"}) {
    const auto mask = decodeCocoRle(rleJson("[3, 5]", counts), 5, 3);
    ASSERT_FALSE(mask.ok()) << counts;
    EXPECT_EQ(mask.error().code, ErrorCode::kInvalidArgument) << counts;
  }
  const auto mask = decodeCocoRle(rleJson("[3, 5]", R"("O")"), 5, 3);
  ASSERT_FALSE(mask.ok());
  EXPECT_TRUE(contains(mask.error().message, "negative")) << mask.error().message;
}

TEST(CocoRle, RejectsNonIntegerCounts) {
  for (const char* counts : {"[3.5, 11.5]", R"(["15"])", "[null]", "15", "null", "{}"}) {
    const auto mask = decodeCocoRle(rleJson("[3, 5]", counts), 5, 3);
    ASSERT_FALSE(mask.ok()) << counts;
    EXPECT_EQ(mask.error().code, ErrorCode::kInvalidArgument) << counts;
  }
}

TEST(CocoRle, RejectsMissingOrMalformedSize) {
  for (const char* json :
       {R"({"counts": [15]})", R"({"size": [3], "counts": [15]})",
        R"({"size": [3, 5, 1], "counts": [15]})", R"({"size": "3x5", "counts": [15]})",
        R"({"size": [3.0, 5.0], "counts": [15]})", R"({"size": ["3", "5"], "counts": [15]})"}) {
    const auto mask = decodeCocoRle(json, 5, 3);
    ASSERT_FALSE(mask.ok()) << json;
    EXPECT_EQ(mask.error().code, ErrorCode::kInvalidArgument) << json;
  }
}

TEST(CocoRle, RejectsMissingCountsAndNonObjects) {
  for (const char* json : {R"({"size": [3, 5]})", "[3, 5]", "\"325OO\"", "not json", ""}) {
    const auto mask = decodeCocoRle(json, 5, 3);
    ASSERT_FALSE(mask.ok()) << json;
    EXPECT_EQ(mask.error().code, ErrorCode::kInvalidArgument) << json;
  }
}

// ---------------------------------------------------------------------------------------------
// decodeRleInstances

namespace {

std::string instanceJson(int id, const std::string& cls, const std::string& rle) {
  return R"({"id": )" + std::to_string(id) + R"(, "class": ")" + cls +
         R"(", "score": 0.75, "rle": )" + rle + "}";
}

// 4 x 3 masks: `left` covers columns 0-2, `right` columns 2-3; they overlap in column 2.
std::vector<std::uint8_t> columns(int first, int last) {
  std::vector<std::uint8_t> m(12, 0);
  for (int v = 0; v < 3; ++v) {
    for (int u = first; u <= last; ++u) m[static_cast<std::size_t>(v) * 4 + u] = 1;
  }
  return m;
}

}  // namespace

TEST(DecodeRleInstances, LaterInstanceWinsWhereMasksOverlap) {
  const std::string left = encodeRle(columns(0, 2), 4, 3);
  const std::string right = encodeRle(columns(2, 3), 4, 3);
  const std::vector<std::uint8_t> none(12, 0);
  const std::string empty = encodeRle(none, 4, 3);

  const auto a = decodeRleInstances("[" + instanceJson(3, "Cup", left) + ", " +
                                        instanceJson(8, "bottle", right) + ", " +
                                        instanceJson(9, "chair", empty) + "]",
                                    4, 3);
  ASSERT_TRUE(a.ok()) << a.error().message;
  EXPECT_EQ(a->width, 4);
  EXPECT_EQ(a->height, 3);
  EXPECT_EQ(a->ids, (std::vector<std::uint32_t>{3, 3, 8, 8, 3, 3, 8, 8, 3, 3, 8, 8}));
  ASSERT_EQ(a->instances.size(), 3u);
  EXPECT_EQ(a->instances[0].id, 3u);
  EXPECT_EQ(a->instances[0].class_name, "cup");
  EXPECT_FLOAT_EQ(a->instances[0].score, 0.75f);
  EXPECT_EQ(a->instances[1].class_name, "bottle");
  EXPECT_EQ(a->instances[2].id, 9u) << "an instance without pixels stays listed";

  const auto b = decodeRleInstances(
      "[" + instanceJson(8, "bottle", right) + ", " + instanceJson(3, "cup", left) + "]", 4, 3);
  ASSERT_TRUE(b.ok()) << b.error().message;
  EXPECT_EQ(b->ids, (std::vector<std::uint32_t>{3, 3, 3, 8, 3, 3, 3, 8, 3, 3, 3, 8}));
}

TEST(DecodeRleInstances, AcceptsObjectWithInstances) {
  const std::string rle = encodeRle(columns(1, 1), 4, 3);
  const auto mask =
      decodeRleInstances(R"({"instances": [)" + instanceJson(5, "tv", rle) + "]}", 4, 3);
  ASSERT_TRUE(mask.ok()) << mask.error().message;
  EXPECT_EQ(mask->ids, (std::vector<std::uint32_t>{0, 5, 0, 0, 0, 5, 0, 0, 0, 5, 0, 0}));
}

TEST(DecodeRleInstances, AcceptsEmptyList) {
  const auto mask = decodeRleInstances("[]", 4, 3);
  ASSERT_TRUE(mask.ok()) << mask.error().message;
  EXPECT_EQ(mask->ids, std::vector<std::uint32_t>(12, 0));
  EXPECT_TRUE(mask->instances.empty());
}

TEST(DecodeRleInstances, RejectsMissingRle) {
  const std::string rle = encodeRle(columns(0, 0), 4, 3);
  const auto mask = decodeRleInstances(
      "[" + instanceJson(1, "cup", rle) + R"(, {"id": 2, "class": "cup"}])", 4, 3);
  ASSERT_FALSE(mask.ok());
  EXPECT_EQ(mask.error().code, ErrorCode::kInvalidArgument);
  EXPECT_TRUE(contains(mask.error().message, "instances[1]")) << mask.error().message;
  EXPECT_TRUE(contains(mask.error().message, "rle")) << mask.error().message;
}

TEST(DecodeRleInstances, ReportsBadRleWithInstanceIndex) {
  const std::string good = encodeRle(columns(0, 0), 4, 3);
  const std::string wrong_size = encodeRle(columns(0, 0), 3, 4);
  const auto mask = decodeRleInstances(
      "[" + instanceJson(1, "cup", good) + ", " + instanceJson(2, "cup", wrong_size) + "]", 4, 3);
  ASSERT_FALSE(mask.ok());
  EXPECT_EQ(mask.error().code, ErrorCode::kInvalidArgument);
  EXPECT_TRUE(contains(mask.error().message, "instances[1].rle")) << mask.error().message;

  const auto bad_chars =
      decodeRleInstances("[" + instanceJson(1, "cup", rleJson("[3, 4]", R"("1 1")")) + "]", 4, 3);
  ASSERT_FALSE(bad_chars.ok());
  EXPECT_TRUE(contains(bad_chars.error().message, "instances[0].rle")) << bad_chars.error().message;

  const auto overlong = decodeRleInstances(
      "[" + instanceJson(1, "cup", rleJson("[3, 4]", R"("ooooooooooooo0")")) + "]", 4, 3);
  ASSERT_FALSE(overlong.ok());
  EXPECT_EQ(overlong.error().code, ErrorCode::kOutOfRange) << "the RLE error's code is kept";
}

TEST(DecodeRleInstances, RejectsBadInstanceEntries) {
  const std::string rle = encodeRle(columns(0, 0), 4, 3);
  const auto dup = decodeRleInstances(
      "[" + instanceJson(1, "cup", rle) + ", " + instanceJson(1, "cup", rle) + "]", 4, 3);
  ASSERT_FALSE(dup.ok());
  EXPECT_TRUE(contains(dup.error().message, "twice")) << dup.error().message;

  EXPECT_FALSE(decodeRleInstances("[" + instanceJson(0, "cup", rle) + "]", 4, 3).ok());
  EXPECT_FALSE(decodeRleInstances("[" + instanceJson(1, "", rle) + "]", 4, 3).ok());
  EXPECT_FALSE(decodeRleInstances("not json", 4, 3).ok());
  EXPECT_FALSE(decodeRleInstances(R"({"detections": []})", 4, 3).ok());
  EXPECT_FALSE(decodeRleInstances("[42]", 4, 3).ok());
}

TEST(DecodeRleInstances, RejectsFrameSizeOutOfRange) {
  for (const auto& [w, h] :
       std::vector<std::pair<int, int>>{{0, 3}, {4, 0}, {-4, 3}, {16385, 1}, {1, 16385}}) {
    const auto mask = decodeRleInstances("[]", w, h);
    ASSERT_FALSE(mask.ok()) << w << "x" << h;
    EXPECT_EQ(mask.error().code, ErrorCode::kInvalidArgument);
  }
}

TEST(CocoRle, RejectsNegativeOrHugeExpectedSizes) {
  EXPECT_FALSE(decodeCocoRle(R"({"size":[-2,-2],"counts":[0,4]})", -2, -2).ok());
  EXPECT_FALSE(decodeCocoRle(R"({"size":[1,100000],"counts":[100000]})", 100000, 1).ok());
}

TEST(DecodeRleInstances, RefusesMasksPaintedOverAndOverAgain) {
  std::string list = "[";
  for (int id = 1; id <= 6; ++id) {
    list += std::string(id > 1 ? "," : "") + R"({"id":)" + std::to_string(id) +
            R"(,"class":"cup","rle":{"size":[10,10],"counts":[0,100]}})";
  }
  list += "]";
  const auto mask = decodeRleInstances(list, 10, 10);
  ASSERT_FALSE(mask.ok());
  EXPECT_EQ(mask.error().code, ErrorCode::kOutOfRange);
}

// Box-only instances: COCO's [x, y, width, height], the pixels whose centres lie inside.
TEST(BoxInstances, ABoxHoldsThePixelsWhoseCentresAreInIt) {
  const auto list = parseInstanceList(
      R"([{"id": 1, "class": "cup", "box": [203, 11, 330, 378]},
          {"id": 2, "class": "cup", "box": [10.4, 0.6, 2.2, 0.9]},
          {"id": 3, "class": "cup"}])");
  ASSERT_TRUE(list.ok()) << list.error().message;
  ASSERT_TRUE((*list)[0].box.has_value());
  const PixelBox& a = *(*list)[0].box;
  EXPECT_EQ(a.u_min, 203);
  EXPECT_EQ(a.u_max, 532);  // 330 pixels wide
  EXPECT_EQ(a.v_min, 11);
  EXPECT_EQ(a.v_max, 388);
  const PixelBox& b = *(*list)[1].box;
  EXPECT_EQ(b.u_min, 10);  // centre 10.5 is inside [10.4, 12.6]
  EXPECT_EQ(b.u_max, 12);  // centre 12.5 too, 13.5 not
  EXPECT_EQ(b.v_min, 1);   // centre 1.5 in [0.6, 1.5]
  EXPECT_EQ(b.v_max, 1);
  EXPECT_FALSE((*list)[2].box.has_value());
  for (const char* bad : {R"([{"id": 1, "class": "cup", "box": [1, 2, 3]}])",
                          R"([{"id": 1, "class": "cup", "box": [1, 2, -3, 4]}])",
                          R"([{"id": 1, "class": "cup", "box": [1, 2, 3, 1e9]}])",
                          R"([{"id": 1, "class": "cup", "box": "1 2 3 4"}])",
                          R"([{"id": 1, "class": "cup", "box": [0.6, 0.6, 0.8, 0.8]}])"}) {
    EXPECT_FALSE(parseInstanceList(bad).ok()) << bad;
  }
}

TEST(BoxInstances, MixWithRleMasksAndSplitIntoTheirBoxes) {
  const std::string left = encodeRle(columns(0, 2), 4, 3);
  const auto mask = decodeRleInstances(
      "[" + instanceJson(3, "cup", left) + R"(, {"id": 5, "class": "tv", "box": [2, 1, 5, 5]}])", 4,
      3);
  ASSERT_TRUE(mask.ok()) << mask.error().message;
  EXPECT_EQ(mask->ids, (std::vector<std::uint32_t>{3, 3, 3, 0, 3, 3, 3, 0, 3, 3, 3, 0}));
  const std::vector<Detection2D> dets = splitDetections(*mask);
  ASSERT_EQ(dets.size(), 2u);
  EXPECT_FALSE(dets[0].box_only);
  EXPECT_EQ(dets[0].pixels.size(), 9u);
  EXPECT_TRUE(dets[1].box_only);
  // Clipped to the 4 x 3 image: columns 2-3, rows 1-2.
  EXPECT_EQ(dets[1].box.u_min, 2);
  EXPECT_EQ(dets[1].box.u_max, 3);
  EXPECT_EQ(dets[1].box.v_min, 1);
  EXPECT_EQ(dets[1].box.v_max, 2);
  EXPECT_EQ(dets[1].pixels, (std::vector<std::int32_t>{6, 7, 10, 11}));
  EXPECT_FALSE(decodeRleInstances(
                   R"([{"id": 5, "class": "tv", "box": [2, 1, 5, 5], "rle": )" + left + "}]", 4, 3)
                   .ok());
}
