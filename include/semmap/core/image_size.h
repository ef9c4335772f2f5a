#pragma once
// Image sizes read from a file's header, before anything is decoded: limits on untrusted
// images are checked without decoding them.

#include <cstdint>
#include <string_view>

namespace semmap {

/// Width and height from a PNG's IHDR chunk or a PNM (PBM, PGM, PPM) header; false when the
/// bytes are neither.
bool peekImageSize(std::string_view bytes, std::uint64_t& width, std::uint64_t& height);

}  // namespace semmap
