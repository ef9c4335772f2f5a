#include "semmap/core/class_registry.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>

namespace semmap {

const std::vector<std::string>& cocoClassNames() {
  static const std::vector<std::string> kNames = {"person",        "bicycle",      "car",
                                                  "motorcycle",    "airplane",     "bus",
                                                  "train",         "truck",        "boat",
                                                  "traffic light", "fire hydrant", "stop sign",
                                                  "parking meter", "bench",        "bird",
                                                  "cat",           "dog",          "horse",
                                                  "sheep",         "cow",          "elephant",
                                                  "bear",          "zebra",        "giraffe",
                                                  "backpack",      "umbrella",     "handbag",
                                                  "tie",           "suitcase",     "frisbee",
                                                  "skis",          "snowboard",    "sports ball",
                                                  "kite",          "baseball bat", "baseball glove",
                                                  "skateboard",    "surfboard",    "tennis racket",
                                                  "bottle",        "wine glass",   "cup",
                                                  "fork",          "knife",        "spoon",
                                                  "bowl",          "banana",       "apple",
                                                  "sandwich",      "orange",       "broccoli",
                                                  "carrot",        "hot dog",      "pizza",
                                                  "donut",         "cake",         "chair",
                                                  "couch",         "potted plant", "bed",
                                                  "dining table",  "toilet",       "tv",
                                                  "laptop",        "mouse",        "remote",
                                                  "keyboard",      "cell phone",   "microwave",
                                                  "oven",          "toaster",      "sink",
                                                  "refrigerator",  "book",         "clock",
                                                  "vase",          "scissors",     "teddy bear",
                                                  "hair drier",    "toothbrush"};
  return kNames;
}

std::string normalizeClassName(std::string_view name) {
  std::string out;
  bool pending_space = false;
  for (char c : name) {
    const bool space = std::isspace(static_cast<unsigned char>(c)) != 0 || c == '_';
    if (space) {
      pending_space = !out.empty();
      continue;
    }
    if (pending_space) out.push_back(' ');
    pending_space = false;
    out.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
  }
  return out;
}

namespace {

std::uint32_t fnv1a(std::string_view s) {
  std::uint32_t h = 2166136261u;
  for (char c : s) {
    h ^= static_cast<std::uint8_t>(c);
    h *= 16777619u;
  }
  return h;
}

Rgb hsvToRgb(double h_deg, double s, double v) {
  const double c = v * s;
  const double hp = std::fmod(h_deg, 360.0) / 60.0;
  const double x = c * (1.0 - std::fabs(std::fmod(hp, 2.0) - 1.0));
  double r = 0, g = 0, b = 0;
  if (hp < 1) {
    r = c, g = x;
  } else if (hp < 2) {
    r = x, g = c;
  } else if (hp < 3) {
    g = c, b = x;
  } else if (hp < 4) {
    g = x, b = c;
  } else if (hp < 5) {
    r = x, b = c;
  } else {
    r = c, b = x;
  }
  const double m = v - c;
  auto to8 = [m](double u) { return static_cast<std::uint8_t>(std::lround((u + m) * 255.0)); };
  return Rgb{to8(r), to8(g), to8(b)};
}

}  // namespace

Rgb defaultClassColour(std::string_view name) {
  const std::string key = normalizeClassName(name);
  for (const auto& p : kPaperClassColours) {
    if (key == p.name) return p.colour;
  }
  // Hue, saturation and value from separate bits of the hash; saturation and value stay away
  // from the pure primaries of table 2 and from grey, so generated colours do not pass for them.
  const std::uint32_t h = fnv1a(key);
  const double hue = static_cast<double>(h % 3600u) / 10.0;
  const double sat = 0.45 + 0.35 * static_cast<double>((h >> 12) % 256u) / 255.0;
  const double val = 0.60 + 0.30 * static_cast<double>((h >> 20) % 256u) / 255.0;
  return hsvToRgb(hue, sat, val);
}

ClassRegistry::ClassRegistry() {
  for (const auto& name : cocoClassNames()) colours_[name] = defaultClassColour(name);
  for (const auto& p : kPaperClassColours) colours_[p.name] = p.colour;
}

Rgb ClassRegistry::colourOf(std::string_view name) const {
  const auto it = colours_.find(normalizeClassName(name));
  return it != colours_.end() ? it->second : defaultClassColour(name);
}

Status ClassRegistry::setColour(std::string_view name, Rgb colour) {
  std::string key = normalizeClassName(name);
  if (key.empty()) return makeError(ErrorCode::kInvalidArgument, "class name is empty");
  colours_[std::move(key)] = colour;
  return {};
}

bool ClassRegistry::known(std::string_view name) const {
  return colours_.count(normalizeClassName(name)) > 0;
}

std::vector<std::pair<std::string, Rgb>> ClassRegistry::entries() const {
  std::vector<std::pair<std::string, Rgb>> out(colours_.begin(), colours_.end());
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  return out;
}

Result<Rgb> parseHexColour(std::string_view text) {
  if (!text.empty() && text.front() == '#') text.remove_prefix(1);
  if (text.size() != 6) {
    return makeError(ErrorCode::kInvalidArgument, "colour must be #RRGGBB");
  }
  std::uint8_t bytes[3];
  for (int i = 0; i < 3; ++i) {
    int value = 0;
    for (int j = 0; j < 2; ++j) {
      const char c = static_cast<char>(std::tolower(static_cast<unsigned char>(text[2 * i + j])));
      int digit;
      if (c >= '0' && c <= '9') {
        digit = c - '0';
      } else if (c >= 'a' && c <= 'f') {
        digit = 10 + c - 'a';
      } else {
        return makeError(ErrorCode::kInvalidArgument, "colour must be #RRGGBB");
      }
      value = value * 16 + digit;
    }
    bytes[i] = static_cast<std::uint8_t>(value);
  }
  return Rgb{bytes[0], bytes[1], bytes[2]};
}

std::string toHexColour(Rgb colour) {
  char buf[8];
  std::snprintf(buf, sizeof(buf), "#%02x%02x%02x", colour.r, colour.g, colour.b);
  return buf;
}

}  // namespace semmap
