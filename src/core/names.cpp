#include "semmap/core/names.h"

#include <cstdint>

#include "semmap/core/class_registry.h"

namespace semmap {

namespace {

// Decodes the code point that starts at text[pos] and advances pos past it; false on a byte
// sequence that is not the shortest UTF-8 form of a scalar value.
bool nextCodePoint(std::string_view text, std::size_t& pos, std::uint32_t& cp) {
  const auto lead = static_cast<unsigned char>(text[pos]);
  std::size_t extra = 0;
  std::uint32_t min = 0;
  if (lead < 0x80) {
    cp = lead;
  } else if (lead >= 0xC2 && lead <= 0xDF) {  // 0xC0 and 0xC1 only start overlong forms
    cp = lead & 0x1Fu;
    extra = 1;
    min = 0x80;
  } else if (lead >= 0xE0 && lead <= 0xEF) {
    cp = lead & 0x0Fu;
    extra = 2;
    min = 0x800;
  } else if (lead >= 0xF0 && lead <= 0xF4) {
    cp = lead & 0x07u;
    extra = 3;
    min = 0x10000;
  } else {
    return false;  // a continuation byte, or a lead beyond U+10FFFF
  }
  if (text.size() - pos - 1 < extra) return false;
  for (std::size_t i = 1; i <= extra; ++i) {
    const auto b = static_cast<unsigned char>(text[pos + i]);
    if ((b & 0xC0u) != 0x80u) return false;
    cp = (cp << 6) | (b & 0x3Fu);
  }
  if (cp < min || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return false;
  pos += extra + 1;
  return true;
}

bool isControl(std::uint32_t cp) { return cp < 0x20 || (cp >= 0x7F && cp <= 0x9F); }

}  // namespace

long utf8CodePoints(std::string_view text) {
  long n = 0;
  std::uint32_t cp = 0;
  for (std::size_t pos = 0; pos < text.size(); ++n) {
    if (!nextCodePoint(text, pos, cp)) return -1;
  }
  return n;
}

Result<std::string> checkName(std::string_view name, NameKind kind, std::string_view where) {
  const bool is_class = kind == NameKind::kClass;
  const std::size_t max = is_class ? kMaxClassNameCodePoints : kMaxSessionNameCodePoints;
  std::string out = is_class ? normalizeClassName(name) : std::string(name);
  auto fail = [&](const std::string& why) {
    return makeError(ErrorCode::kInvalidArgument,
                     std::string(where) + " must be a " + (is_class ? "class" : "session") +
                         " name of 1 to " + std::to_string(max) +
                         " characters of UTF-8 without control characters: " + why);
  };
  std::size_t count = 0;
  std::uint32_t cp = 0;
  for (std::size_t pos = 0; pos < out.size(); ++count) {
    const std::size_t at = pos;
    if (!nextCodePoint(out, pos, cp)) {
      return fail("byte " + std::to_string(at) + " is not valid UTF-8");
    }
    if (isControl(cp)) {
      static const char* kHex = "0123456789ABCDEF";
      std::string code = "U+00";
      code += kHex[(cp >> 4) & 0xFu];
      code += kHex[cp & 0xFu];
      return fail("it holds the control character " + code);
    }
  }
  if (count == 0) return fail("it is empty");
  if (count > max) return fail("it has " + std::to_string(count) + " characters");
  return out;
}

}  // namespace semmap
