#pragma once
// Semantic classes and their colours: the paper's table 2 defaults, the COCO names, and a stable
// distinct colour for any other name.

#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "semmap/core/result.h"
#include "semmap/core/types.h"

namespace semmap {

/// The paper's table 2 colours (cup, bottle, chair, oven, tv), used unless overridden.
struct PaperClassColour {
  const char* name;
  Rgb colour;
};
inline constexpr PaperClassColour kPaperClassColours[] = {
    {"cup", {0xFF, 0x00, 0x00}},  {"bottle", {0x00, 0xFF, 0x00}}, {"chair", {0x00, 0x00, 0xFF}},
    {"oven", {0xFF, 0x00, 0xFF}}, {"tv", {0x00, 0xFF, 0xFF}},
};

/// The 80 COCO (2017) class names, in the detector's index order.
const std::vector<std::string>& cocoClassNames();

/// Canonical form of a class name: trimmed, lower case, inner whitespace and '_' as one space.
std::string normalizeClassName(std::string_view name);

/// The colour a name gets when nobody configured one: a pure function of the name, so that
/// every process and every session agrees on it.
Rgb defaultClassColour(std::string_view name);

/// Maps class names to colours. Copyable; one per session.
class ClassRegistry {
 public:
  /// A registry holding the paper's colours and the COCO names.
  ClassRegistry();

  /// Colour of `name`: the configured one, else defaultClassColour(name).
  Rgb colourOf(std::string_view name) const;

  /// Sets the colour of `name`; fails on an empty name.
  Status setColour(std::string_view name, Rgb colour);

  /// Whether `name` was registered (paper, COCO or set explicitly).
  bool known(std::string_view name) const;

  /// All registered names with their colours, sorted by name.
  std::vector<std::pair<std::string, Rgb>> entries() const;

 private:
  std::unordered_map<std::string, Rgb> colours_;
};

/// Parses "#RRGGBB" or "RRGGBB".
Result<Rgb> parseHexColour(std::string_view text);

/// Formats as "#rrggbb".
std::string toHexColour(Rgb colour);

}  // namespace semmap
