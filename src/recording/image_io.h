#pragma once
// The image codecs the recording readers need, on libpng and libjpeg: colour (JPEG or PNG) to
// 8-bit RGB, one-channel PNGs to 16 bits, and 8-bit or 16-bit images back to PNG bytes. The
// readers resample and convert with these without a vision library, so that a client reading
// recordings links no OpenCV.

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "semmap/core/result.h"

namespace semmap::recording::detail {

/// An 8-bit image, rows packed: channels 3 (RGB) or 1 (grey).
struct Image8 {
  int width = 0;
  int height = 0;
  int channels = 3;
  std::vector<std::uint8_t> data;  ///< width * height * channels values
};

/// A one-channel 16-bit image (depth units, instance or label ids), rows packed.
struct Image16 {
  int width = 0;
  int height = 0;
  std::vector<std::uint16_t> data;  ///< width * height values
  int bits = 16;                    ///< the bit depth it was decoded from
};

/// A JPEG or PNG (any colour type, 8 or 16 bits) as 8-bit RGB.
Result<Image8> decodeColour(std::string_view bytes);
/// A one-channel PNG of 1 to 16 bits, its values as they are (no gamma, no scaling).
Result<Image16> decodeGrey(std::string_view bytes);

/// PNG bytes of an 8-bit RGB or grey image.
Result<std::string> encodePng(const Image8& image);
/// PNG bytes of a 16-bit one-channel image.
Result<std::string> encodePng(const Image16& image);

}  // namespace semmap::recording::detail
