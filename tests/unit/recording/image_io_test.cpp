// The recording readers' own image codecs (src/recording/image_io.h, on libpng and libjpeg),
// checked against OpenCV's: what one writes the other reads back value for value, and bad
// bytes are errors, never crashes.
#include "image_io.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>

namespace semmap::recording::detail {
namespace {

std::string bytesOf(const std::vector<std::uint8_t>& v) { return std::string(v.begin(), v.end()); }

cv::Mat decodedByOpenCv(const std::string& bytes, int flags) {
  return cv::imdecode(std::vector<std::uint8_t>(bytes.begin(), bytes.end()), flags);
}

TEST(ImageIo, SixteenBitPngsRoundTripEveryValue) {
  Image16 image{256, 256, std::vector<std::uint16_t>(256 * 256)};
  for (std::size_t i = 0; i < image.data.size(); ++i) image.data[i] = static_cast<std::uint16_t>(i);
  auto png = encodePng(image);
  ASSERT_TRUE(png.ok()) << png.error().message;
  auto back = decodeGrey(*png);
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(back->bits, 16);
  EXPECT_EQ(back->width, 256);
  EXPECT_EQ(back->data, image.data);
  const cv::Mat m = decodedByOpenCv(*png, cv::IMREAD_UNCHANGED);
  ASSERT_EQ(m.type(), CV_16UC1);
  for (int v = 0; v < 256; ++v) {
    for (int u = 0; u < 256; ++u) ASSERT_EQ(m.at<std::uint16_t>(v, u), v * 256 + u);
  }
}

TEST(ImageIo, EightBitGreyPngsReadAsTheirValues) {
  cv::Mat ids(3, 5, CV_8UC1);
  for (int k = 0; k < 15; ++k)
    ids.at<std::uint8_t>(k / 5, k % 5) = static_cast<std::uint8_t>(k * 17);
  std::vector<std::uint8_t> buf;
  ASSERT_TRUE(cv::imencode(".png", ids, buf));
  auto back = decodeGrey(bytesOf(buf));
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(back->bits, 8);
  ASSERT_EQ(back->data.size(), 15u);
  for (int k = 0; k < 15; ++k) EXPECT_EQ(back->data[k], k * 17);
}

TEST(ImageIo, ColourPngsAreRgbBothWays) {
  Image8 rgb{4, 2, 3, {}};
  for (int k = 0; k < 8; ++k) {
    rgb.data.insert(rgb.data.end(), {static_cast<std::uint8_t>(10 * k), 200, 7});
  }
  auto png = encodePng(rgb);
  ASSERT_TRUE(png.ok()) << png.error().message;
  const cv::Mat bgr = decodedByOpenCv(*png, cv::IMREAD_COLOR);
  ASSERT_EQ(bgr.type(), CV_8UC3);
  EXPECT_EQ(bgr.at<cv::Vec3b>(1, 3), cv::Vec3b(7, 200, 70));  // OpenCV's order is BGR
  auto back = decodeColour(*png);
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(back->data, rgb.data);
  // A grey PNG becomes RGB with three equal channels.
  Image8 grey{2, 1, 1, {40, 90}};
  auto grey_png = encodePng(grey);
  ASSERT_TRUE(grey_png.ok());
  auto grey_back = decodeColour(*grey_png);
  ASSERT_TRUE(grey_back.ok()) << grey_back.error().message;
  EXPECT_EQ(grey_back->data, (std::vector<std::uint8_t>{40, 40, 40, 90, 90, 90}));
}

TEST(ImageIo, JpegsDecodeAsOpenCvDecodesThem) {
  cv::Mat bgr(48, 64, CV_8UC3);
  for (int v = 0; v < 48; ++v) {
    for (int u = 0; u < 64; ++u) bgr.at<cv::Vec3b>(v, u) = cv::Vec3b(u * 4, v * 5, 128);
  }
  std::vector<std::uint8_t> buf;
  ASSERT_TRUE(cv::imencode(".jpg", bgr, buf));
  const std::string jpeg = bytesOf(buf);
  auto ours = decodeColour(jpeg);
  ASSERT_TRUE(ours.ok()) << ours.error().message;
  ASSERT_EQ(ours->width, 64);
  ASSERT_EQ(ours->height, 48);
  const cv::Mat theirs = decodedByOpenCv(jpeg, cv::IMREAD_COLOR);
  int worst = 0;
  for (int v = 0; v < 48; ++v) {
    for (int u = 0; u < 64; ++u) {
      const cv::Vec3b p = theirs.at<cv::Vec3b>(v, u);
      const std::uint8_t* q = &ours->data[(static_cast<std::size_t>(v) * 64 + u) * 3];
      for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(int(q[c]) - int(p[2 - c])));
    }
  }
  EXPECT_LE(worst, 1) << "the same libjpeg decodes the same pixels";
}

TEST(ImageIo, BadBytesAreErrors) {
  EXPECT_FALSE(decodeColour("").ok());
  EXPECT_FALSE(decodeGrey("").ok());
  EXPECT_FALSE(decodeColour("not an image at all").ok());
  EXPECT_FALSE(decodeColour(std::string("\xFF\xD8\xFF\x00garbage", 11)).ok());
  Image16 image{64, 64, std::vector<std::uint16_t>(64 * 64, 1234)};
  auto png = encodePng(image);
  ASSERT_TRUE(png.ok());
  for (std::size_t cut : {std::size_t{8}, std::size_t{30}, png->size() / 2, png->size() - 4}) {
    EXPECT_FALSE(decodeGrey(png->substr(0, cut)).ok()) << "cut at " << cut;
  }
  // A colour PNG is not a one-channel image.
  Image8 rgb{2, 2, 3, std::vector<std::uint8_t>(12, 9)};
  auto colour = encodePng(rgb);
  ASSERT_TRUE(colour.ok());
  EXPECT_FALSE(decodeGrey(*colour).ok());
}

}  // namespace
}  // namespace semmap::recording::detail
