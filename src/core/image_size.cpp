#include "semmap/core/image_size.h"

namespace semmap {

bool peekImageSize(std::string_view bytes, std::uint64_t& width, std::uint64_t& height) {
  static const char kPng[] = "\x89PNG\r\n\x1a\n";
  if (bytes.size() >= 24 && bytes.substr(0, 8) == std::string_view(kPng, 8)) {
    auto be32 = [&bytes](std::size_t at) {
      std::uint64_t v = 0;
      for (std::size_t i = 0; i < 4; ++i) v = (v << 8) | static_cast<std::uint8_t>(bytes[at + i]);
      return v;
    };
    width = be32(16);
    height = be32(20);
    return true;
  }
  if (bytes.size() < 3 || bytes[0] != 'P' || bytes[1] < '1' || bytes[1] > '6') return false;
  std::size_t at = 2;
  auto number = [&](std::uint64_t& out) {
    while (at < bytes.size()) {  // whitespace and # comments
      const char c = bytes[at];
      if (c == '#') {
        while (at < bytes.size() && bytes[at] != '\n' && bytes[at] != '\r') ++at;
      } else if (c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f') {
        ++at;
      } else {
        break;
      }
    }
    const std::size_t begin = at;
    out = 0;
    while (at < bytes.size() && bytes[at] >= '0' && bytes[at] <= '9' && at - begin < 12) {
      out = out * 10 + static_cast<std::uint64_t>(bytes[at] - '0');
      ++at;
    }
    return at > begin;
  };
  return number(width) && number(height);
}

}  // namespace semmap
