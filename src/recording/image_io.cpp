#include "image_io.h"

#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <utility>

#include <jpeglib.h>
#include <png.h>

namespace semmap::recording::detail {

namespace {

constexpr int kMaxSide = 16384;

bool isPng(std::string_view bytes) {
  return bytes.size() >= 8 &&
         png_sig_cmp(reinterpret_cast<png_const_bytep>(bytes.data()), 0, 8) == 0;
}

bool isJpeg(std::string_view bytes) {
  return bytes.size() >= 3 && static_cast<unsigned char>(bytes[0]) == 0xFF &&
         static_cast<unsigned char>(bytes[1]) == 0xD8 &&
         static_cast<unsigned char>(bytes[2]) == 0xFF;
}

// libpng reports errors by longjmp from its error callback; the message is kept here.
struct PngError {
  char message[200] = "";
};

void pngFail(png_structp png, png_const_charp message) {
  auto* error = static_cast<PngError*>(png_get_error_ptr(png));
  std::snprintf(error->message, sizeof error->message, "%s", message);
  png_longjmp(png, 1);
}

void pngWarn(png_structp, png_const_charp) {}

struct PngSource {
  std::string_view bytes;
  std::size_t offset = 0;
};

void pngRead(png_structp png, png_bytep out, png_size_t n) {
  auto* src = static_cast<PngSource*>(png_get_io_ptr(png));
  if (src->bytes.size() - src->offset < n) png_error(png, "the PNG is truncated");
  std::memcpy(out, src->bytes.data() + src->offset, n);
  src->offset += n;
}

void pngWrite(png_structp png, png_bytep data, png_size_t n) {
  static_cast<std::string*>(png_get_io_ptr(png))->append(reinterpret_cast<const char*>(data), n);
}

void pngFlush(png_structp) {}

// What libpng and libjpeg write into, owned by the caller: their errors return by longjmp into
// the function that called setjmp, so that function owns no C++ object that changes after it.
struct Buffers {
  std::vector<std::uint8_t> data;
  std::vector<unsigned char*> rows;
  std::string out;
};

// Decodes a PNG into rows of `channels` samples of 8 (bits == 8) or 16 bits (host order), with
// `setup` choosing the transformations once the header is read.
template <typename Setup>
Status readPng(std::string_view bytes, Setup setup, int& width, int& height, int& channels,
               int& bits, Buffers& buffers) {
  PngError error;
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &error, pngFail, pngWarn);
  if (png == nullptr) return makeError(ErrorCode::kInternal, "cannot start libpng");
  png_infop info = png_create_info_struct(png);
  if (info == nullptr) {
    png_destroy_read_struct(&png, nullptr, nullptr);
    return makeError(ErrorCode::kInternal, "cannot start libpng");
  }
  PngSource source{bytes, 0};
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    return makeError(ErrorCode::kInvalidArgument, std::string("bad PNG: ") + error.message);
  }
  png_set_read_fn(png, &source, pngRead);
  png_read_info(png, info);
  const png_uint_32 w = png_get_image_width(png, info);
  const png_uint_32 h = png_get_image_height(png, info);
  if (w < 1 || h < 1 || w > kMaxSide || h > kMaxSide) png_error(png, "its size is out of range");
  if (!setup(png, info)) png_error(png, "its colour type is not the one expected");
  png_read_update_info(png, info);
  width = static_cast<int>(w);
  height = static_cast<int>(h);
  channels = png_get_channels(png, info);
  bits = png_get_bit_depth(png, info);
  const std::size_t stride = png_get_rowbytes(png, info);
  buffers.data.assign(stride * h, 0);
  buffers.rows.resize(h);
  for (png_uint_32 v = 0; v < h; ++v) buffers.rows[v] = buffers.data.data() + v * stride;
  png_read_image(png, buffers.rows.data());
  png_read_end(png, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);
  return Status();
}

Status writePng(int width, int height, int channels, int bits, const void* data, Buffers& buffers) {
  PngError error;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &error, pngFail, pngWarn);
  if (png == nullptr) return makeError(ErrorCode::kInternal, "cannot start libpng");
  png_infop info = png_create_info_struct(png);
  if (info == nullptr) {
    png_destroy_write_struct(&png, nullptr);
    return makeError(ErrorCode::kInternal, "cannot start libpng");
  }
  buffers.rows.resize(static_cast<std::size_t>(height));
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return makeError(ErrorCode::kInternal, std::string("cannot encode a PNG: ") + error.message);
  }
  png_set_write_fn(png, &buffers.out, pngWrite, pngFlush);
  png_set_IHDR(png, info, static_cast<png_uint_32>(width), static_cast<png_uint_32>(height), bits,
               channels == 3 ? PNG_COLOR_TYPE_RGB : PNG_COLOR_TYPE_GRAY, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  // Fast compression: these PNGs are sent once, and the server decodes them.
  png_set_compression_level(png, 1);
  png_write_info(png, info);
  if (bits == 16) png_set_swap(png);  // host (little-endian) order in, network order out
  const std::size_t stride = static_cast<std::size_t>(width) * channels * (bits / 8);
  auto* base = static_cast<png_bytep>(const_cast<void*>(data));
  for (int v = 0; v < height; ++v) buffers.rows[static_cast<std::size_t>(v)] = base + v * stride;
  png_write_image(png, buffers.rows.data());
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return Status();
}

struct JpegError {
  jpeg_error_mgr manager;
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX] = "";
};

void jpegFail(j_common_ptr cinfo) {
  auto* error = reinterpret_cast<JpegError*>(cinfo->err);
  (*cinfo->err->format_message)(cinfo, error->message);
  std::longjmp(error->jump, 1);
}

void jpegQuiet(j_common_ptr, int) {}

Status decodeJpeg(std::string_view bytes, Image8& out) {
  jpeg_decompress_struct cinfo;
  JpegError error;
  cinfo.err = jpeg_std_error(&error.manager);
  error.manager.error_exit = jpegFail;
  error.manager.emit_message = jpegQuiet;
  if (setjmp(error.jump)) {
    jpeg_destroy_decompress(&cinfo);
    return makeError(ErrorCode::kInvalidArgument, std::string("bad JPEG: ") + error.message);
  }
  jpeg_create_decompress(&cinfo);
  jpeg_mem_src(&cinfo, reinterpret_cast<const unsigned char*>(bytes.data()),
               static_cast<unsigned long>(bytes.size()));
  jpeg_read_header(&cinfo, TRUE);
  cinfo.out_color_space = JCS_RGB;
  if (cinfo.image_width < 1 || cinfo.image_height < 1 || cinfo.image_width > kMaxSide ||
      cinfo.image_height > kMaxSide) {
    jpeg_destroy_decompress(&cinfo);
    return makeError(ErrorCode::kInvalidArgument, "bad JPEG: its size is out of range");
  }
  jpeg_start_decompress(&cinfo);
  out.width = static_cast<int>(cinfo.output_width);
  out.height = static_cast<int>(cinfo.output_height);
  out.channels = 3;
  out.data.assign(static_cast<std::size_t>(out.width) * out.height * 3, 0);
  while (cinfo.output_scanline < cinfo.output_height) {
    JSAMPROW row =
        out.data.data() + static_cast<std::size_t>(cinfo.output_scanline) * out.width * 3;
    jpeg_read_scanlines(&cinfo, &row, 1);
  }
  jpeg_finish_decompress(&cinfo);
  jpeg_destroy_decompress(&cinfo);
  return Status();
}

}  // namespace

Result<Image8> decodeColour(std::string_view bytes) {
  Image8 out;
  if (isJpeg(bytes)) {
    if (Status s = decodeJpeg(bytes, out); !s.ok()) return s.error();
    return out;
  }
  if (!isPng(bytes)) return makeError(ErrorCode::kInvalidArgument, "neither a JPEG nor a PNG");
  Buffers buffers;
  int bits = 0;
  auto to_rgb8 = [](png_structp png, png_infop info) {
    const int type = png_get_color_type(png, info);
    png_set_expand(png);  // palette and low-bit grey to 8 bits, tRNS to alpha
    png_set_strip_16(png);
    png_set_strip_alpha(png);
    if (type == PNG_COLOR_TYPE_GRAY || type == PNG_COLOR_TYPE_GRAY_ALPHA) png_set_gray_to_rgb(png);
    return true;
  };
  if (Status s = readPng(bytes, to_rgb8, out.width, out.height, out.channels, bits, buffers);
      !s.ok()) {
    return s.error();
  }
  out.data = std::move(buffers.data);
  return out;
}

Result<Image16> decodeGrey(std::string_view bytes) {
  if (!isPng(bytes)) return makeError(ErrorCode::kInvalidArgument, "not a PNG");
  auto grey = [](png_structp png, png_infop info) {
    if (png_get_color_type(png, info) != PNG_COLOR_TYPE_GRAY) return false;
    if (png_get_bit_depth(png, info) < 8) png_set_expand_gray_1_2_4_to_8(png);
    if (png_get_bit_depth(png, info) == 16) png_set_swap(png);
    return true;
  };
  int width = 0, height = 0, channels = 0, bits = 0;
  Buffers buffers;
  if (Status s = readPng(bytes, grey, width, height, channels, bits, buffers); !s.ok()) {
    return s.error();
  }
  Image16 out;
  out.width = width;
  out.height = height;
  out.bits = bits;
  const std::size_t n = static_cast<std::size_t>(width) * height;
  out.data.resize(n);
  if (bits == 16) {
    std::memcpy(out.data.data(), buffers.data.data(), n * 2);
  } else {
    for (std::size_t i = 0; i < n; ++i) out.data[i] = buffers.data[i];
  }
  return out;
}

Result<std::string> encodePng(const Image8& image) {
  if (image.channels != 1 && image.channels != 3) {
    return makeError(ErrorCode::kInternal, "a PNG of 1 or 3 channels");
  }
  Buffers buffers;
  if (Status s = writePng(image.width, image.height, image.channels, 8, image.data.data(), buffers);
      !s.ok()) {
    return s.error();
  }
  return std::move(buffers.out);
}

Result<std::string> encodePng(const Image16& image) {
  Buffers buffers;
  if (Status s = writePng(image.width, image.height, 1, 16, image.data.data(), buffers); !s.ok()) {
    return s.error();
  }
  return std::move(buffers.out);
}

}  // namespace semmap::recording::detail
