// The frame decoder's colour part: decoded when a 2D segmenter or a replay needs it, else
// checked from its PNG header alone, with the same refusals of a malformed or mis-sized image.
#include <cstdint>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <zlib.h>
#include <nlohmann/json.hpp>

#include "app/frame_decoder.h"
#include "semmap/client/images.h"

using namespace semmap;
using namespace semmap::server;
using nlohmann::json;

namespace {

constexpr int kW = 8;
constexpr int kH = 6;

std::string colourPng(int w, int h) {
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(w) * h * 3);
  for (std::size_t i = 0; i < rgb.size(); ++i) rgb[i] = static_cast<std::uint8_t>(i * 7);
  auto png = client::encodePng8(rgb.data(), w, h, 3);
  EXPECT_TRUE(png.ok());
  return png.ok() ? *png : std::string();
}

proto::FrameParts frame(bool with_instances, std::string colour) {
  json meta = {{"stamp", 1.0},
               {"intrinsics",
                {{"width", kW}, {"height", kH}, {"fx", 10.0}, {"fy", 10.0}, {"cx", 4}, {"cy", 3}}}};
  std::vector<std::uint16_t> depth(kW * kH, 5000);  // 1 m
  std::vector<std::uint8_t> ids(kW * kH, 0);
  for (int v = 1; v < 4; ++v) ids[static_cast<std::size_t>(v) * kW + 2] = 1;
  proto::FrameParts parts;
  parts.colour = std::move(colour);
  parts.depth = *client::encodePng16(depth.data(), kW, kH);
  if (with_instances) {
    meta["instances"] = json::array({{{"id", 1}, {"class", "chair"}}});
    parts.masks = *client::encodePng8(ids.data(), kW, kH, 1);
  }
  parts.meta = meta.dump();
  return parts;
}

FrameLimits limits() {
  FrameLimits l;
  l.temp_dir = ".";
  return l;
}

TEST(FrameDecoderColour, FrameWithInstancesKeepsNoColourUnlessAsked) {
  const proto::FrameParts parts = frame(true, colourPng(kW, kH));
  auto header_only = decodeFrame(parts, limits(), ColourDecode::kWhenSegmenting);
  ASSERT_TRUE(header_only.ok()) << header_only.error().message;
  EXPECT_TRUE(header_only->input.cloud.colours.empty());
  EXPECT_EQ(header_only->input.cloud.points_C.size(), static_cast<std::size_t>(kW * kH));
  auto decoded = decodeFrame(parts, limits(), ColourDecode::kAlways);
  ASSERT_TRUE(decoded.ok()) << decoded.error().message;
  ASSERT_EQ(decoded->input.cloud.colours.size(), static_cast<std::size_t>(kW * kH));
  EXPECT_EQ(decoded->input.cloud.colours[1].r, 3 * 7);  // pixel 1's red: byte 3
  // The same cloud and mask either way.
  ASSERT_EQ(decoded->input.mask.ids, header_only->input.mask.ids);
  for (std::size_t i = 0; i < decoded->input.cloud.points_C.size(); ++i) {
    EXPECT_EQ(decoded->input.cloud.points_C[i], header_only->input.cloud.points_C[i]);
  }
}

TEST(FrameDecoderColour, FrameWithoutInstancesHasItsColourDecoded) {
  auto decoded =
      decodeFrame(frame(false, colourPng(kW, kH)), limits(), ColourDecode::kWhenSegmenting);
  ASSERT_TRUE(decoded.ok()) << decoded.error().message;
  EXPECT_EQ(decoded->input.cloud.colours.size(), static_cast<std::size_t>(kW * kH));
}

TEST(FrameDecoderColour, HeaderOnlyStillRefusesAWrongSizeOrAMalformedHeader) {
  for (const auto mode : {ColourDecode::kAlways, ColourDecode::kWhenSegmenting}) {
    SCOPED_TRACE(mode == ColourDecode::kAlways ? "decoded" : "header only");
    auto wrong_size = decodeFrame(frame(true, colourPng(kW + 1, kH)), limits(), mode);
    ASSERT_FALSE(wrong_size.ok());
    EXPECT_EQ(wrong_size.error().code, ErrorCode::kInvalidArgument);

    // The right size in IHDR, but a bit depth of 3, which no RGB PNG has, under a CRC that
    // matches it, so that the depth check itself refuses it.
    std::string bad_depth = colourPng(kW, kH);
    bad_depth[24] = 3;
    const auto* ihdr = reinterpret_cast<const Bytef*>(bad_depth.data() + 12);  // type + 13 bytes
    const uLong crc = crc32(crc32(0L, Z_NULL, 0), ihdr, 17);
    for (int i = 0; i < 4; ++i) bad_depth[29 + i] = static_cast<char>((crc >> (24 - 8 * i)) & 0xff);
    auto bad = decodeFrame(frame(true, bad_depth), limits(), mode);
    ASSERT_FALSE(bad.ok());
    EXPECT_EQ(bad.error().code, ErrorCode::kInvalidArgument);

    // The same bytes with the stale CRC are refused too.
    std::string bad_crc = colourPng(kW, kH);
    bad_crc[24] = 3;
    auto stale = decodeFrame(frame(true, bad_crc), limits(), mode);
    ASSERT_FALSE(stale.ok());
    EXPECT_EQ(stale.error().code, ErrorCode::kInvalidArgument);

    // Cut inside IHDR: the size is readable (bytes 16 to 23), the rest of the header is not.
    auto truncated = decodeFrame(frame(true, colourPng(kW, kH).substr(0, 26)), limits(), mode);
    ASSERT_FALSE(truncated.ok());
    EXPECT_EQ(truncated.error().code, ErrorCode::kInvalidArgument);

    auto not_png = decodeFrame(frame(true, "not an image"), limits(), mode);
    ASSERT_FALSE(not_png.ok());
    EXPECT_EQ(not_png.error().code, ErrorCode::kInvalidArgument);
  }
}

}  // namespace
