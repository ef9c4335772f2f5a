#pragma once
// Images for posted frames from a robot's own arrays: lossless PNG, as FrameParts and
// SegmentRequest carry them. Written with libpng; this header needs none of it.
//
// Pixels are row-major without padding, the top row first.

#include <cstdint>
#include <string>

#include "semmap/core/result.h"

namespace semmap::client {

/// An 8-bit image: channels 1 (grey, or an instance-id mask with ids 1 to 255) or 3 (RGB
/// colour), width * channels bytes a row.
Result<std::string> encodePng8(const std::uint8_t* pixels, int width, int height, int channels);

/// A 16-bit single-channel image: depth in units of 1 / depth_scale metres (0 = no reading; the
/// frame's meta.depth_scale, 5000 per metre by default), or an instance-id mask.
Result<std::string> encodePng16(const std::uint16_t* pixels, int width, int height);

}  // namespace semmap::client
