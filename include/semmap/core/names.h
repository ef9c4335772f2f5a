#pragma once
// The one rule for names that users give: session names and class names, counted in Unicode
// code points of valid UTF-8, without control characters.

#include <cstddef>
#include <string>
#include <string_view>

#include "semmap/core/result.h"

namespace semmap {

/// Longest session name, in code points.
inline constexpr std::size_t kMaxSessionNameCodePoints = 128;
/// Longest class name after normalizeClassName, in code points.
inline constexpr std::size_t kMaxClassNameCodePoints = 64;

/// What a name names; decides its length limit and whether it is normalized first.
enum class NameKind {
  kSession,  ///< taken as it is, 1 to kMaxSessionNameCodePoints code points
  kClass,    ///< normalized (normalizeClassName), then 1 to kMaxClassNameCodePoints code points
};

/// Number of code points in `text` when it is valid UTF-8 (shortest forms, no surrogates, at
/// most U+10FFFF), else -1.
long utf8CodePoints(std::string_view text);

/// Checks a name against the rule for its kind: valid UTF-8, 1 to the kind's maximum of code
/// points, no C0 (U+0000..U+001F, U+007F) or C1 (U+0080..U+009F) control character. Returns the
/// name to store (a class name in its normalized form), or kInvalidArgument with a message that
/// starts with `where` (e.g. "session.name") and says the rule.
Result<std::string> checkName(std::string_view name, NameKind kind, std::string_view where);

}  // namespace semmap
