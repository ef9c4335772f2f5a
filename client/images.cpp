#include "semmap/client/images.h"

#include <png.h>

#include <csetjmp>
#include <vector>

namespace semmap::client {

namespace {

void append(png_structp png, png_bytep data, png_size_t length) {
  auto* out = static_cast<std::string*>(png_get_io_ptr(png));
  out->append(reinterpret_cast<const char*>(data), length);
}

void flush(png_structp) {}

/// rows: one pointer per row, each of width * channels samples of bit_depth bits (16-bit
/// samples big-endian, as PNG stores them).
Result<std::string> write(int width, int height, int bit_depth, int colour_type,
                          const std::vector<png_bytep>& rows) {
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png != nullptr ? png_create_info_struct(png) : nullptr;
  if (info == nullptr) {
    png_destroy_write_struct(&png, nullptr);
    return makeError(ErrorCode::kInternal, "libpng: cannot create a writer");
  }
  std::string out;
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return makeError(ErrorCode::kInternal, "libpng: the image could not be written");
  }
  png_set_write_fn(png, &out, append, flush);
  png_set_IHDR(png, info, static_cast<png_uint_32>(width), static_cast<png_uint_32>(height),
               bit_depth, colour_type, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  png_set_compression_level(png, 3);
  png_write_info(png, info);
  png_write_image(png, const_cast<png_bytepp>(rows.data()));
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return out;
}

Status checkSize(const void* pixels, int width, int height) {
  if (pixels == nullptr) return makeError(ErrorCode::kInvalidArgument, "no pixels");
  if (width < 1 || height < 1 || width > 65535 || height > 65535) {
    return makeError(ErrorCode::kInvalidArgument, "an image is 1 to 65535 pixels on a side, not " +
                                                      std::to_string(width) + " x " +
                                                      std::to_string(height));
  }
  return {};
}

}  // namespace

Result<std::string> encodePng8(const std::uint8_t* pixels, int width, int height, int channels) {
  if (Status s = checkSize(pixels, width, height); !s.ok()) return s.error();
  if (channels != 1 && channels != 3) {
    return makeError(ErrorCode::kInvalidArgument,
                     "an 8-bit image has 1 or 3 channels, not " + std::to_string(channels));
  }
  const std::size_t stride = static_cast<std::size_t>(width) * static_cast<std::size_t>(channels);
  std::vector<png_bytep> rows(static_cast<std::size_t>(height));
  for (std::size_t y = 0; y < rows.size(); ++y) {
    rows[y] = const_cast<png_bytep>(pixels + y * stride);
  }
  return write(width, height, 8, channels == 1 ? PNG_COLOR_TYPE_GRAY : PNG_COLOR_TYPE_RGB, rows);
}

Result<std::string> encodePng16(const std::uint16_t* pixels, int width, int height) {
  if (Status s = checkSize(pixels, width, height); !s.ok()) return s.error();
  // PNG stores 16-bit samples big-endian.
  const std::size_t n = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  std::vector<png_byte> be(2 * n);
  for (std::size_t i = 0; i < n; ++i) {
    be[2 * i] = static_cast<png_byte>(pixels[i] >> 8);
    be[2 * i + 1] = static_cast<png_byte>(pixels[i] & 0xFF);
  }
  std::vector<png_bytep> rows(static_cast<std::size_t>(height));
  for (std::size_t y = 0; y < rows.size(); ++y) {
    rows[y] = be.data() + y * 2 * static_cast<std::size_t>(width);
  }
  return write(width, height, 16, PNG_COLOR_TYPE_GRAY, rows);
}

}  // namespace semmap::client
