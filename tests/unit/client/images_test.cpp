// The client's PNG writer (client/images.cpp): what it writes, OpenCV reads back pixel for
// pixel, in every form a frame needs (RGB colour, 16-bit depth, 8- and 16-bit instance ids).
#include <cstdint>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "semmap/client/images.h"

namespace semmap::client {
namespace {

cv::Mat decode(const std::string& png) {
  const std::vector<std::uint8_t> bytes(png.begin(), png.end());
  return cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
}

TEST(ClientImages, RgbColourReadsBackAsWritten) {
  const int w = 7, h = 5;
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(w * h * 3));
  for (std::size_t i = 0; i < rgb.size(); ++i) rgb[i] = static_cast<std::uint8_t>(i * 37 % 256);
  auto png = encodePng8(rgb.data(), w, h, 3);
  ASSERT_TRUE(png.ok()) << png.error().message;
  const cv::Mat m = decode(*png);
  ASSERT_EQ(m.type(), CV_8UC3);
  ASSERT_EQ(m.cols, w);
  ASSERT_EQ(m.rows, h);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const cv::Vec3b bgr = m.at<cv::Vec3b>(y, x);  // OpenCV reads BGR
      const std::size_t i = static_cast<std::size_t>((y * w + x) * 3);
      EXPECT_EQ(bgr[2], rgb[i]);
      EXPECT_EQ(bgr[1], rgb[i + 1]);
      EXPECT_EQ(bgr[0], rgb[i + 2]);
    }
  }
}

TEST(ClientImages, SixteenBitDepthAndEightBitIdsReadBackAsWritten) {
  const int w = 4, h = 3;
  const std::vector<std::uint16_t> depth = {0,    1,     255,   256,   1000,  4095,
                                            5000, 10000, 32768, 50000, 65534, 65535};
  auto png16 = encodePng16(depth.data(), w, h);
  ASSERT_TRUE(png16.ok()) << png16.error().message;
  const cv::Mat d = decode(*png16);
  ASSERT_EQ(d.type(), CV_16UC1);
  for (int i = 0; i < w * h; ++i) EXPECT_EQ(d.at<std::uint16_t>(i / w, i % w), depth[i]);

  const std::vector<std::uint8_t> ids = {0, 0, 1, 1, 0, 2, 2, 0, 255, 255, 0, 0};
  auto png8 = encodePng8(ids.data(), w, h, 1);
  ASSERT_TRUE(png8.ok());
  const cv::Mat m = decode(*png8);
  ASSERT_EQ(m.type(), CV_8UC1);
  for (int i = 0; i < w * h; ++i) EXPECT_EQ(m.at<std::uint8_t>(i / w, i % w), ids[i]);
}

TEST(ClientImages, BadSizesAndChannelsAreRefused) {
  const std::uint8_t px[4] = {0, 0, 0, 0};
  EXPECT_FALSE(encodePng8(px, 0, 1, 1).ok());
  EXPECT_FALSE(encodePng8(px, 1, 1, 2).ok());
  EXPECT_FALSE(encodePng8(nullptr, 1, 1, 1).ok());
  EXPECT_EQ(encodePng16(nullptr, 1, 1).error().code, ErrorCode::kInvalidArgument);
}

}  // namespace
}  // namespace semmap::client
