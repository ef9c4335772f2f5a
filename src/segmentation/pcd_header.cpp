#include "semmap/segmentation/pcd_header.h"

#include <algorithm>
#include <cstring>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

namespace semmap {

namespace {

// LZF (PCL's binary_compressed) writes at most 264 bytes with one 3-byte back reference.
constexpr std::uint64_t kMaxLzfExpansion = 88;
constexpr std::size_t kMaxHeaderLines = 64;
constexpr std::uint64_t kMaxPointBytes = std::uint64_t{1} << 20;
constexpr std::uint64_t kMaxPointsCap = std::uint64_t{1} << 40;

Error bad(const std::string& message) {
  return makeError(ErrorCode::kInvalidArgument, "PCD header: " + message);
}

// A decimal integer of at most 12 digits (no sign, no other characters).
bool parseCount(const std::string& token, std::uint64_t& out) {
  if (token.empty() || token.size() > 12) return false;
  out = 0;
  for (char c : token) {
    if (c < '0' || c > '9') return false;
    out = out * 10 + static_cast<std::uint64_t>(c - '0');
  }
  return true;
}

std::vector<std::string> tokens(std::string_view line) {
  std::istringstream in{std::string(line)};
  std::vector<std::string> out;
  for (std::string t; in >> t;) out.push_back(t);
  return out;
}

}  // namespace

std::uint64_t pcdDeclaredBytes(const PcdHeader& header) {
  return header.points * header.point_bytes;  // both bounded by checkPcdHeader
}

Result<PcdHeader> checkPcdHeader(std::string_view head, std::uint64_t file_bytes,
                                 std::uint64_t max_points) {
  PcdHeader h;
  std::size_t fields = 0;
  std::vector<std::uint64_t> sizes, counts;
  std::size_t types = 0;
  bool has_width = false, has_height = false, has_points = false, has_data = false;
  std::size_t pos = 0;
  for (std::size_t n = 0; n < kMaxHeaderLines && !has_data && pos < head.size(); ++n) {
    std::size_t end = head.find('\n', pos);
    if (end == std::string_view::npos) return bad("it ends before its DATA line");
    std::string_view line = head.substr(pos, end - pos);
    pos = end + 1;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    const std::vector<std::string> t = tokens(line);
    if (t.empty() || t[0][0] == '#') continue;
    const std::string& key = t[0];
    const std::size_t values = t.size() - 1;
    if (key == "FIELDS") {
      fields = values;
    } else if (key == "SIZE" || key == "COUNT") {
      std::vector<std::uint64_t>& list = key == "SIZE" ? sizes : counts;
      list.clear();
      for (std::size_t i = 1; i < t.size(); ++i) {
        std::uint64_t v = 0;
        if (!parseCount(t[i], v)) return bad(key + " must list whole numbers");
        list.push_back(v);
      }
    } else if (key == "TYPE") {
      types = values;
    } else if (key == "WIDTH" || key == "HEIGHT" || key == "POINTS") {
      std::uint64_t v = 0;
      if (values != 1 || !parseCount(t[1], v)) return bad(key + " must be one whole number");
      if (key == "WIDTH") h.width = v, has_width = true;
      if (key == "HEIGHT") h.height = v, has_height = true;
      if (key == "POINTS") h.points = v, has_points = true;
    } else if (key == "DATA") {
      if (values != 1) return bad("DATA must be ascii, binary or binary_compressed");
      if (t[1] == "ascii") {
        h.data = PcdData::kAscii;
      } else if (t[1] == "binary") {
        h.data = PcdData::kBinary;
      } else if (t[1] == "binary_compressed") {
        h.data = PcdData::kBinaryCompressed;
      } else {
        return bad("DATA must be ascii, binary or binary_compressed, not " + t[1]);
      }
      has_data = true;
    }
  }
  if (!(fields > 0 && has_width && has_height && has_data)) {
    return bad("it needs FIELDS, SIZE, TYPE, WIDTH, HEIGHT and DATA lines");
  }
  if (sizes.size() != fields || types != fields) {
    return bad("SIZE and TYPE must have one entry for each of the " + std::to_string(fields) +
               " FIELDS");
  }
  if (counts.empty()) counts.assign(fields, 1);
  if (counts.size() != fields) return bad("COUNT must have one entry for each field");
  for (std::size_t i = 0; i < fields; ++i) {
    if (!(sizes[i] == 1 || sizes[i] == 2 || sizes[i] == 4 || sizes[i] == 8)) {
      return bad("SIZE must be 1, 2, 4 or 8 bytes");
    }
    if (counts[i] < 1 || counts[i] > 65536) return bad("COUNT must be in [1, 65536]");
    h.point_bytes += sizes[i] * counts[i];
    h.values_per_point += counts[i];
    if (h.point_bytes > kMaxPointBytes) return bad("a point must hold at most 1 MiB");
  }
  // With points below 2^40 and a point below 2^20 bytes, no product below overflows.
  max_points = std::min(max_points, kMaxPointsCap);
  // Width and height are compared one at a time first, so that their product cannot overflow.
  if (h.width > max_points || h.height > max_points ||
      (h.width > 0 && h.height > max_points / h.width)) {
    return makeError(ErrorCode::kTooLarge, "the PCD declares " + std::to_string(h.width) + " x " +
                                               std::to_string(h.height) +
                                               " points, more than the limit of " +
                                               std::to_string(max_points));
  }
  const std::uint64_t declared = h.width * h.height;
  if (has_points && h.points != declared) {
    return bad("POINTS " + std::to_string(h.points) + " differs from WIDTH * HEIGHT " +
               std::to_string(declared));
  }
  h.points = declared;
  h.data_offset = pos;
  const std::uint64_t available = file_bytes > pos ? file_bytes - pos : 0;
  const std::uint64_t needed = pcdDeclaredBytes(h);
  auto short_by = [&](const std::string& what) {
    return bad("its " + std::to_string(h.points) + " points need " + what + ", but " +
               std::to_string(available) + " bytes follow the header");
  };
  switch (h.data) {
    case PcdData::kAscii:
      // A value takes at least a digit and a separator (the last line may lack its newline).
      if (h.points > 0 && available + 1 < 2 * h.points * h.values_per_point) {
        return short_by("at least " + std::to_string(2 * h.points * h.values_per_point - 1) +
                        " bytes of text");
      }
      break;
    case PcdData::kBinary:
      if (available < needed) return short_by(std::to_string(needed) + " bytes");
      break;
    case PcdData::kBinaryCompressed: {
      if (available < 8 || head.size() < pos + 8) return short_by("two sizes of 4 bytes first");
      std::uint32_t compressed = 0, uncompressed = 0;
      std::memcpy(&compressed, head.data() + pos, 4);  // little endian, as PCL writes them
      std::memcpy(&uncompressed, head.data() + pos + 4, 4);
      if (uncompressed != needed) {
        return bad("its uncompressed size " + std::to_string(uncompressed) + " is not the " +
                   std::to_string(needed) + " bytes of its points");
      }
      if (compressed > available - 8) {
        return short_by(std::to_string(compressed) + " compressed bytes");
      }
      if (uncompressed > kMaxLzfExpansion * static_cast<std::uint64_t>(compressed)) {
        return bad("its " + std::to_string(compressed) + " compressed bytes cannot hold " +
                   std::to_string(uncompressed));
      }
      break;
    }
  }
  return h;
}

}  // namespace semmap
