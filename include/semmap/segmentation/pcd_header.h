#pragma once
// The header of a PCD file, read and checked before PCL sees the file: PCL sizes its buffers
// from the declared WIDTH, HEIGHT and fields, so a small file could make it allocate gigabytes.

#include <cstddef>
#include <cstdint>
#include <string_view>

#include "semmap/core/result.h"

namespace semmap {

/// Default cap on a PCD's points: the largest image a frame may have, 4096 x 4096 pixels.
inline constexpr std::uint64_t kDefaultMaxPcdPoints = 4096ull * 4096ull;

/// How a PCD stores its points after the header.
enum class PcdData { kAscii, kBinary, kBinaryCompressed };

/// What a PCD header declares.
struct PcdHeader {
  std::uint64_t width = 0;
  std::uint64_t height = 0;
  std::uint64_t points = 0;            ///< POINTS, equal to width * height
  std::uint64_t point_bytes = 0;       ///< bytes of one point: the sum of SIZE * COUNT
  std::uint64_t values_per_point = 0;  ///< numbers on one ascii line: the sum of COUNT
  PcdData data = PcdData::kAscii;
  std::size_t data_offset = 0;  ///< where the points start, past the DATA line
};

/// Bytes of the points that `header` declares (points * point_bytes), what PCL allocates.
std::uint64_t pcdDeclaredBytes(const PcdHeader& header);

/// Parses the header at the start of `head` (the first bytes of a PCD file of `file_bytes` bytes
/// in all, at least its header and 8 bytes more) and checks it before anything is allocated for
/// its points: FIELDS, SIZE (1, 2, 4 or 8), TYPE and COUNT agree, WIDTH * HEIGHT = POINTS is at
/// most `max_points` (kTooLarge beyond), and the bytes after the header can hold that many
/// points (kInvalidArgument otherwise): binary, points * point_bytes; ascii, two characters a
/// value; binary_compressed, its two declared sizes, the uncompressed one equal to the points'
/// bytes and at most 88 times the compressed one (LZF's largest expansion), which must fit.
Result<PcdHeader> checkPcdHeader(std::string_view head, std::uint64_t file_bytes,
                                 std::uint64_t max_points);

}  // namespace semmap
