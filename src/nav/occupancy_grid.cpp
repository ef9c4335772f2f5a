#include "semmap/nav/occupancy_grid.h"

#include "semmap/core/image_size.h"

#include <algorithm>
#include <charconv>
#include <climits>
#include <cmath>
#include <cstdint>
#include <exception>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <system_error>

#include <yaml-cpp/yaml.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

namespace semmap {

namespace {

// Images wider or taller than this are refused, before decoding when the header tells.
constexpr int kMaxImageSide = 16384;
// 16M cells (e.g. 4096 x 4096, 205 m square at 5 cm): the planner's arrays stay within ~200 MB.
constexpr std::uint64_t kMaxImageCells = std::uint64_t{1} << 24;

// The ROS defaults, written when a grid's own thresholds cannot describe encodePgm's pixels.
constexpr double kDefaultOccupiedThresh = 0.65;
constexpr double kDefaultFreeThresh = 0.196;

// encodePgm's pixel values.
constexpr std::uint8_t kPgmOccupied = 0;
constexpr std::uint8_t kPgmFree = 254;
constexpr std::uint8_t kPgmUnknown = 205;

enum class Mode { kTrinary, kScale, kRaw };

// Everything the YAML document says, before the image is decoded.
struct MapHeader {
  std::string image;
  double resolution_m = 0.0;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  bool negate = false;
  double occupied_thresh = 0.0;
  double free_thresh = 0.0;
  Mode mode = Mode::kTrinary;
};

Error bad(const std::string& message) { return makeError(ErrorCode::kInvalidArgument, message); }

// The state of a pixel whose occupancy probability is p (trinary and scale modes).
CellState classifyProbability(double p, double occupied_thresh, double free_thresh) {
  if (p > occupied_thresh) return CellState::kOccupied;
  if (p < free_thresh) return CellState::kFree;
  return CellState::kUnknown;
}

// The state of a pixel whose value v is an occupancy percentage (raw mode).
CellState classifyRaw(double v, double occupied_thresh, double free_thresh) {
  if (v > 100.0) return CellState::kUnknown;
  if (v >= 100.0 * occupied_thresh) return CellState::kOccupied;
  if (v <= 100.0 * free_thresh) return CellState::kFree;
  return CellState::kUnknown;
}

// Occupancy probability of an 8-bit pixel value, as map_server computes it.
double probabilityOf8Bit(std::uint8_t v, bool negate) {
  return negate ? v / 255.0 : (255.0 - v) / 255.0;
}

// Whether thresholds decode encodePgm's three pixel values to the states they stand for.
bool thresholdsFitPgm(double occupied_thresh, double free_thresh) {
  if (!(std::isfinite(occupied_thresh) && std::isfinite(free_thresh) && free_thresh >= 0.0 &&
        free_thresh < occupied_thresh && occupied_thresh <= 1.0)) {
    return false;
  }
  auto state = [&](std::uint8_t v) {
    return classifyProbability(probabilityOf8Bit(v, false), occupied_thresh, free_thresh);
  };
  return state(kPgmOccupied) == CellState::kOccupied && state(kPgmFree) == CellState::kFree &&
         state(kPgmUnknown) == CellState::kUnknown;
}

// The shortest decimal text that reads back as exactly `v`.
std::string formatNumber(double v) {
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, res.ptr);
}

// `s` as a YAML double-quoted scalar.
std::string quoted(const std::string& s) {
  static const char kHex[] = "0123456789abcdef";
  std::string out = "\"";
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += ch;
    } else if (c < 0x20 || c == 0x7f) {
      out += "\\x";
      out += kHex[c >> 4];
      out += kHex[c & 15];
    } else {
      out += ch;
    }
  }
  return out + "\"";
}

// --- YAML --------------------------------------------------------------------------------

Result<YAML::Node> requireKey(const YAML::Node& root, const char* key) {
  const YAML::Node node = root[key];
  if (!node.IsDefined() || node.IsNull()) {
    return bad(std::string("map YAML has no '") + key + "' key");
  }
  return node;
}

Result<double> finiteNumber(const YAML::Node& node, const std::string& what) {
  double v = 0.0;
  if (!node.IsScalar() || !YAML::convert<double>::decode(node, v)) {
    return bad("map YAML key '" + what + "' must be a number");
  }
  if (!std::isfinite(v)) return bad("map YAML key '" + what + "' must be a finite number");
  return v;
}

Result<double> numberKey(const YAML::Node& root, const char* key) {
  auto node = requireKey(root, key);
  if (!node) return node.error();
  return finiteNumber(*node, key);
}

Result<MapHeader> parseHeader(std::string_view yaml_text) {
  YAML::Node root;
  try {
    root = YAML::Load(std::string(yaml_text));
  } catch (const YAML::Exception& e) {
    return bad(std::string("map YAML is not valid YAML: ") + e.what());
  }
  if (!root.IsMap()) return bad("map YAML must be a mapping of keys (image, resolution, ...)");
  const YAML::Node& doc = root;
  MapHeader h;

  auto image = requireKey(doc, "image");
  if (!image) return image.error();
  if (!image->IsScalar()) return bad("map YAML key 'image' must be a file name");
  h.image = image->Scalar();
  if (h.image.empty()) return bad("map YAML key 'image' is empty");

  auto resolution = numberKey(doc, "resolution");
  if (!resolution) return resolution.error();
  if (!(*resolution >= 1e-3 && *resolution <= 10.0)) {
    return bad("map YAML key 'resolution' must be in [0.001, 10] m/pixel");
  }
  h.resolution_m = *resolution;

  auto origin = requireKey(doc, "origin");
  if (!origin) return origin.error();
  const YAML::Node origin_list = *origin;
  if (!origin_list.IsSequence() || origin_list.size() != 3) {
    return bad("map YAML key 'origin' must be a list [x, y, yaw]");
  }
  for (int i = 0; i < 3; ++i) {
    auto v =
        finiteNumber(origin_list[static_cast<std::size_t>(i)], "origin[" + std::to_string(i) + "]");
    if (!v) return v.error();
    h.origin[i] = *v;
  }

  auto negate = requireKey(doc, "negate");
  if (!negate) return negate.error();
  int negate_int = 0;
  bool negate_bool = false;
  if (negate->IsScalar() && YAML::convert<int>::decode(*negate, negate_int) &&
      (negate_int == 0 || negate_int == 1)) {
    h.negate = negate_int == 1;
  } else if (negate->IsScalar() && YAML::convert<bool>::decode(*negate, negate_bool)) {
    h.negate = negate_bool;
  } else {
    return bad("map YAML key 'negate' must be 0 or 1");
  }

  auto occupied = numberKey(doc, "occupied_thresh");
  if (!occupied) return occupied.error();
  auto free = numberKey(doc, "free_thresh");
  if (!free) return free.error();
  if (!(*free >= 0.0 && *free < *occupied && *occupied <= 1.0)) {
    return bad("map YAML thresholds must satisfy 0 <= free_thresh < occupied_thresh <= 1 (got " +
               formatNumber(*free) + " and " + formatNumber(*occupied) + ")");
  }
  h.occupied_thresh = *occupied;
  h.free_thresh = *free;

  const YAML::Node mode = doc["mode"];
  if (mode.IsDefined() && !mode.IsNull()) {
    const std::string m = mode.IsScalar() ? mode.Scalar() : std::string();
    if (m == "trinary") {
      h.mode = Mode::kTrinary;
    } else if (m == "scale") {
      h.mode = Mode::kScale;
    } else if (m == "raw") {
      h.mode = Mode::kRaw;
    } else {
      return bad("map YAML key 'mode' must be trinary, scale or raw");
    }
  }
  return h;
}

// --- Image -------------------------------------------------------------------------------

Result<cv::Mat> decodeImage(std::string_view bytes) {
  if (bytes.empty()) return bad("map image is empty");
  if (bytes.size() > static_cast<std::size_t>(INT_MAX)) return bad("map image is too large");
  const std::string too_large =
      "map image is larger than " + std::to_string(kMaxImageSide) + " pixels on a side";
  std::uint64_t w = 0, h = 0;
  // Only formats whose size can be read before decoding: PNG and PGM.
  if (!peekImageSize(bytes, w, h)) return bad("map image must be a PNG or a PGM");
  if (w > kMaxImageSide || h > kMaxImageSide) return bad(too_large);
  if (w * h > kMaxImageCells) {
    return bad("map image has more than " + std::to_string(kMaxImageCells) + " pixels");
  }
  cv::Mat img;
  try {
    const cv::Mat buf(1, static_cast<int>(bytes.size()), CV_8UC1,
                      const_cast<char*>(bytes.data()));  // imdecode only reads it
    img = cv::imdecode(buf, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    return bad(std::string("map image could not be decoded: ") + e.what());
  }
  if (img.empty()) return bad("map image is not a readable PGM or PNG image");
  if (img.dims != 2 || img.cols > kMaxImageSide || img.rows > kMaxImageSide) return bad(too_large);
  if (img.depth() != CV_8U && img.depth() != CV_16U) {
    return bad("map image must have 8 or 16 bits per channel");
  }
  if (img.channels() < 1 || img.channels() > 4) return bad("map image must have 1 to 4 channels");
  return img;
}

// Mean of the colour channels of pixel (row, col), alpha left out, in the image's own units.
template <typename T>
double pixelMean(const cv::Mat& img, int row, int col) {
  const int n = img.channels();
  const T* px = img.ptr<T>(row) + static_cast<std::ptrdiff_t>(col) * n;
  if (n <= 2) return px[0];  // grey, or grey + alpha
  return (static_cast<double>(px[0]) + px[1] + px[2]) / 3.0;
}

OccupancyGrid buildGrid(const MapHeader& h, const cv::Mat& img) {
  OccupancyGrid g;
  g.width = img.cols;
  g.height = img.rows;
  g.resolution_m = h.resolution_m;
  g.origin = h.origin;
  g.occupied_thresh = h.occupied_thresh;
  g.free_thresh = h.free_thresh;
  g.negate = h.negate;
  g.cells.resize(static_cast<std::size_t>(g.width) * static_cast<std::size_t>(g.height));
  const bool sixteen = img.depth() == CV_16U;
  const double max_value = sixteen ? 65535.0 : 255.0;
  for (int row = 0; row < img.rows; ++row) {
    const int cy = g.height - 1 - row;  // the image's top row is the grid's highest
    for (int cx = 0; cx < img.cols; ++cx) {
      const double mean =
          sixteen ? pixelMean<std::uint16_t>(img, row, cx) : pixelMean<std::uint8_t>(img, row, cx);
      CellState s;
      if (h.mode == Mode::kRaw) {
        const double v = sixteen ? std::round(mean / max_value * 255.0) : std::round(mean);
        s = classifyRaw(v, h.occupied_thresh, h.free_thresh);
      } else {
        const double p = h.negate ? mean / max_value : (max_value - mean) / max_value;
        s = classifyProbability(p, h.occupied_thresh, h.free_thresh);
      }
      g.cells[static_cast<std::size_t>(cy) * static_cast<std::size_t>(g.width) +
              static_cast<std::size_t>(cx)] = s;
    }
  }
  return g;
}

Result<OccupancyGrid> parseWithHeader(const MapHeader& header, std::string_view image_bytes) {
  auto img = decodeImage(image_bytes);
  if (!img) return img.error();
  return buildGrid(header, *img);
}

Result<std::string> readFile(const std::filesystem::path& path, const char* what) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    return makeError(ErrorCode::kIo, std::string(what) + " " + path.string() + " is a folder");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    return makeError(ErrorCode::kIo, std::string("cannot open ") + what + " " + path.string());
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) {
    return makeError(ErrorCode::kIo, std::string("cannot read ") + what + " " + path.string());
  }
  return ss.str();
}

}  // namespace

Eigen::Vector2d OccupancyGrid::cellCentre(int cx, int cy) const {
  const double c = std::cos(origin.z()), s = std::sin(origin.z());
  const double lx = (cx + 0.5) * resolution_m, ly = (cy + 0.5) * resolution_m;
  return Eigen::Vector2d(origin.x() + c * lx - s * ly, origin.y() + s * lx + c * ly);
}

std::optional<Eigen::Vector2i> OccupancyGrid::cellOf(const Eigen::Vector2d& p_map) const {
  if (!(resolution_m > 0.0) || !p_map.allFinite()) return std::nullopt;
  const double c = std::cos(origin.z()), s = std::sin(origin.z());
  const double dx = p_map.x() - origin.x(), dy = p_map.y() - origin.y();
  const double fx = std::floor((c * dx + s * dy) / resolution_m);  // rotate by -yaw
  const double fy = std::floor((-s * dx + c * dy) / resolution_m);
  if (!(fx >= 0.0 && fy >= 0.0 && fx < width && fy < height)) return std::nullopt;
  return Eigen::Vector2i(static_cast<int>(fx), static_cast<int>(fy));
}

Result<OccupancyGrid> parseMapServer(std::string_view yaml_text, std::string_view image_bytes) {
  try {
    auto header = parseHeader(yaml_text);
    if (!header) return header.error();
    return parseWithHeader(*header, image_bytes);
  } catch (const YAML::Exception& e) {
    return bad(std::string("map YAML could not be read: ") + e.what());
  } catch (const std::exception& e) {
    return makeError(ErrorCode::kInternal, std::string("map could not be parsed: ") + e.what());
  }
}

Result<OccupancyGrid> loadMapServer(const std::string& yaml_path) {
  try {
    auto yaml = readFile(yaml_path, "map YAML");
    if (!yaml) return yaml.error();
    auto header = parseHeader(*yaml);
    if (!header) {
      return makeError(header.error().code, yaml_path + ": " + header.error().message);
    }
    std::filesystem::path image_path(header->image);
    if (image_path.is_relative()) {
      image_path = std::filesystem::path(yaml_path).parent_path() / image_path;
    }
    auto image = readFile(image_path, "map image");
    if (!image) return image.error();
    auto grid = parseWithHeader(*header, *image);
    if (!grid) {
      return makeError(grid.error().code, image_path.string() + ": " + grid.error().message);
    }
    return grid;
  } catch (const YAML::Exception& e) {
    return bad(yaml_path + ": map YAML could not be read: " + e.what());
  } catch (const std::exception& e) {
    return makeError(ErrorCode::kInternal, yaml_path + ": map could not be loaded: " + e.what());
  }
}

std::string mapServerYaml(const OccupancyGrid& grid, const std::string& image_name) {
  // Thresholds that would misread encodePgm's pixels are replaced by the ROS defaults.
  const bool fit = thresholdsFitPgm(grid.occupied_thresh, grid.free_thresh);
  const double occupied = fit ? grid.occupied_thresh : kDefaultOccupiedThresh;
  const double free = fit ? grid.free_thresh : kDefaultFreeThresh;
  YAML::Emitter name;  // quotes the name when YAML needs it
  name << image_name;
  std::string out;
  out += "image: " + (name.good() ? std::string(name.c_str()) : quoted(image_name)) + "\n";
  out += "mode: trinary\n";
  out += "resolution: " + formatNumber(grid.resolution_m) + "\n";
  out += "origin: [" + formatNumber(grid.origin.x()) + ", " + formatNumber(grid.origin.y()) + ", " +
         formatNumber(grid.origin.z()) + "]\n";
  out += "negate: 0\n";
  out += "occupied_thresh: " + formatNumber(occupied) + "\n";
  out += "free_thresh: " + formatNumber(free) + "\n";
  return out;
}

std::string encodePgm(const OccupancyGrid& grid) {
  const int w = std::max(grid.width, 0), h = std::max(grid.height, 0);
  std::string out = "P5\n" + std::to_string(w) + " " + std::to_string(h) + "\n255\n";
  const std::size_t header = out.size();
  out.resize(header + static_cast<std::size_t>(w) * static_cast<std::size_t>(h),
             static_cast<char>(kPgmUnknown));
  for (int row = 0; row < h; ++row) {
    const int cy = h - 1 - row;
    for (int cx = 0; cx < w; ++cx) {
      const std::size_t i =
          static_cast<std::size_t>(cy) * static_cast<std::size_t>(w) + static_cast<std::size_t>(cx);
      if (i >= grid.cells.size()) continue;  // a short cell vector reads as unknown
      std::uint8_t v = kPgmUnknown;
      if (grid.cells[i] == CellState::kOccupied) v = kPgmOccupied;
      if (grid.cells[i] == CellState::kFree) v = kPgmFree;
      out[header + static_cast<std::size_t>(row) * static_cast<std::size_t>(w) +
          static_cast<std::size_t>(cx)] = static_cast<char>(v);
    }
  }
  return out;
}

}  // namespace semmap
