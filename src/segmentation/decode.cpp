#include "semmap/segmentation/decode.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <unordered_set>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "semmap/core/class_registry.h"
#include "semmap/core/image_size.h"
#include "semmap/core/names.h"

namespace semmap {

namespace {

using nlohmann::json;

// Images larger than this are refused (a 16k x 16k frame is not an RGB-D frame); PNGs before
// decoding, from their header, other formats after.
constexpr int kMaxImageSide = 16384;
constexpr std::uint64_t kMaxPixels = std::uint64_t{4096} * 4096;

Result<cv::Mat> decodeAny(std::string_view bytes, int flags, const char* what) {
  if (bytes.empty()) return makeError(ErrorCode::kInvalidArgument, std::string(what) + " is empty");
  std::uint64_t png_w = 0, png_h = 0;
  if (peekImageSize(bytes, png_w, png_h) && png_w * png_h > kMaxPixels) {
    return makeError(ErrorCode::kOutOfRange,
                     std::string(what) + " is larger than 4096 x 4096 pixels");
  }
  cv::Mat img;
  try {
    const cv::Mat buf(1, static_cast<int>(bytes.size()), CV_8UC1,
                      const_cast<char*>(bytes.data()));  // imdecode only reads it
    img = cv::imdecode(buf, flags);
  } catch (const cv::Exception& e) {
    return makeError(ErrorCode::kInvalidArgument,
                     std::string(what) + " could not be decoded: " + e.what());
  }
  if (img.empty()) {
    return makeError(ErrorCode::kInvalidArgument,
                     std::string(what) + " is not a readable PNG, JPEG or TIFF image");
  }
  if (img.cols > kMaxImageSide || img.rows > kMaxImageSide ||
      static_cast<std::uint64_t>(img.cols) * static_cast<std::uint64_t>(img.rows) > kMaxPixels) {
    return makeError(ErrorCode::kOutOfRange,
                     std::string(what) + " is larger than 4096 x 4096 pixels");
  }
  return img;
}

std::string sizeText(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

}  // namespace

Result<ColourImage> decodeColourImage(std::string_view bytes) {
  auto img = decodeAny(bytes, cv::IMREAD_COLOR, "colour image");
  if (!img) return img.error();
  const cv::Mat& bgr = *img;
  if (bgr.depth() != CV_8U || bgr.channels() != 3) {
    return makeError(ErrorCode::kInvalidArgument, "colour image must be 8-bit");
  }
  ColourImage out;
  out.width = bgr.cols;
  out.height = bgr.rows;
  out.pixels.resize(static_cast<std::size_t>(bgr.cols) * static_cast<std::size_t>(bgr.rows));
  for (int v = 0; v < bgr.rows; ++v) {
    const auto* row = bgr.ptr<cv::Vec3b>(v);
    for (int u = 0; u < bgr.cols; ++u) {
      out.pixels[static_cast<std::size_t>(v) * static_cast<std::size_t>(bgr.cols) + u] =
          Rgb{row[u][2], row[u][1], row[u][0]};
    }
  }
  return out;
}

Result<DepthImage> decodeDepthImage(std::string_view bytes, double depth_scale) {
  // Outside [1e-3, 1e9] units per metre a 16-bit depth is no longer a depth in metres.
  if (!(std::isfinite(depth_scale) && depth_scale >= 1e-3 && depth_scale <= 1e9)) {
    return makeError(ErrorCode::kInvalidArgument,
                     "depth scale must be in [0.001, 1e9] units per metre");
  }
  auto img = decodeAny(bytes, cv::IMREAD_UNCHANGED, "depth image");
  if (!img) return img.error();
  const cv::Mat& m = *img;
  if (m.channels() != 1) {
    return makeError(ErrorCode::kInvalidArgument,
                     "depth image must have one channel, got " + std::to_string(m.channels()));
  }
  DepthImage out;
  out.width = m.cols;
  out.height = m.rows;
  out.depth_m.resize(static_cast<std::size_t>(m.cols) * static_cast<std::size_t>(m.rows));
  const float nan = std::numeric_limits<float>::quiet_NaN();
  if (m.depth() == CV_16U) {
    const float inv_scale = static_cast<float>(1.0 / depth_scale);
    for (int v = 0; v < m.rows; ++v) {
      const auto* row = m.ptr<std::uint16_t>(v);
      for (int u = 0; u < m.cols; ++u) {
        out.depth_m[static_cast<std::size_t>(v) * m.cols + u] =
            row[u] == 0 ? nan : static_cast<float>(row[u]) * inv_scale;
      }
    }
  } else if (m.depth() == CV_32F) {
    for (int v = 0; v < m.rows; ++v) {
      const auto* row = m.ptr<float>(v);
      for (int u = 0; u < m.cols; ++u) {
        const float z = row[u];
        out.depth_m[static_cast<std::size_t>(v) * m.cols + u] =
            (std::isfinite(z) && z > 0.0f) ? z : nan;
      }
    }
  } else {
    return makeError(ErrorCode::kInvalidArgument,
                     "depth image must be 16-bit unsigned or 32-bit float");
  }
  return out;
}

Result<DepthImage> depthFromFloat32(std::string_view bytes, int width, int height) {
  if (width <= 0 || height <= 0 || width > kMaxImageSide || height > kMaxImageSide ||
      static_cast<std::uint64_t>(width) * static_cast<std::uint64_t>(height) > kMaxPixels) {
    return makeError(ErrorCode::kInvalidArgument,
                     "float depth: size " + sizeText(width, height) + " is out of range");
  }
  const std::size_t n = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  if (bytes.size() != n * sizeof(float)) {
    return makeError(ErrorCode::kInvalidArgument,
                     "float depth: expected " + std::to_string(n * sizeof(float)) + " bytes for " +
                         sizeText(width, height) + ", got " + std::to_string(bytes.size()));
  }
  DepthImage out{width, height, std::vector<float>(n)};
  std::memcpy(out.depth_m.data(), bytes.data(), bytes.size());
  for (float& z : out.depth_m) {
    if (!(std::isfinite(z) && z > 0.0f)) z = std::numeric_limits<float>::quiet_NaN();
  }
  return out;
}

Result<OrganizedCloud> makeOrganizedCloud(const DepthImage& depth, const ColourImage* colour,
                                          const PinholeIntrinsics& intrinsics) {
  if (Status s = intrinsics.validate(); !s) return s.error();
  if (depth.width != intrinsics.width || depth.height != intrinsics.height) {
    return makeError(ErrorCode::kInvalidArgument,
                     "depth image is " + sizeText(depth.width, depth.height) +
                         " but the intrinsics say " +
                         sizeText(intrinsics.width, intrinsics.height));
  }
  const std::size_t n =
      static_cast<std::size_t>(depth.width) * static_cast<std::size_t>(depth.height);
  if (depth.depth_m.size() != n) {
    return makeError(ErrorCode::kInvalidArgument, "depth image holds " +
                                                      std::to_string(depth.depth_m.size()) +
                                                      " values, not " + std::to_string(n));
  }
  if (colour != nullptr && colour->pixels.size() != n) {
    return makeError(ErrorCode::kInvalidArgument, "colour image holds " +
                                                      std::to_string(colour->pixels.size()) +
                                                      " pixels, not " + std::to_string(n));
  }
  if (colour != nullptr && (colour->width != depth.width || colour->height != depth.height)) {
    return makeError(ErrorCode::kInvalidArgument,
                     "colour image is " + sizeText(colour->width, colour->height) +
                         " but the depth image is " + sizeText(depth.width, depth.height));
  }
  OrganizedCloud cloud;
  cloud.width = depth.width;
  cloud.height = depth.height;
  cloud.points_C.resize(depth.depth_m.size());
  const float nan = std::numeric_limits<float>::quiet_NaN();
  // Per-column and per-row ray slopes once, instead of a division per pixel.
  std::vector<float> sx(static_cast<std::size_t>(depth.width));
  std::vector<float> sy(static_cast<std::size_t>(depth.height));
  for (int u = 0; u < depth.width; ++u)
    sx[u] = static_cast<float>((u - intrinsics.cx) / intrinsics.fx);
  for (int v = 0; v < depth.height; ++v)
    sy[v] = static_cast<float>((v - intrinsics.cy) / intrinsics.fy);
  for (int v = 0; v < depth.height; ++v) {
    for (int u = 0; u < depth.width; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * depth.width + u;
      const float z = depth.depth_m[i];
      cloud.points_C[i] = std::isfinite(z) ? Eigen::Vector3f(sx[u] * z, sy[v] * z, z)
                                           : Eigen::Vector3f(nan, nan, nan);
    }
  }
  if (colour != nullptr) cloud.colours = colour->pixels;
  return cloud;
}

namespace {

Result<InstanceInfo> parseOneInstance(const json& j, std::size_t index) {
  const std::string where = "instances[" + std::to_string(index) + "]";
  if (!j.is_object()) return makeError(ErrorCode::kInvalidArgument, where + " is not an object");
  InstanceInfo info;
  const auto id = j.find("id");
  if (id == j.end() || !id->is_number_integer()) {
    return makeError(ErrorCode::kInvalidArgument, where + ".id must be an integer");
  }
  const auto id_value = id->get<std::int64_t>();
  if (id_value < 1 || id_value > 65535) {
    return makeError(ErrorCode::kOutOfRange, where + ".id must be in [1, 65535]");
  }
  info.id = static_cast<std::uint32_t>(id_value);
  auto cls = j.find("class");
  if (cls == j.end()) cls = j.find("class_name");
  if (cls == j.end() || !cls->is_string()) {
    return makeError(ErrorCode::kInvalidArgument, where + ".class must be a string");
  }
  auto class_name = checkName(cls->get<std::string>(), NameKind::kClass, where + ".class");
  if (!class_name.ok()) return class_name.error();
  info.class_name = std::move(*class_name);
  const auto score = j.find("score");
  if (score != j.end()) {
    if (!score->is_number()) {
      return makeError(ErrorCode::kInvalidArgument, where + ".score must be a number");
    }
    const double s = score->get<double>();
    if (!(s >= 0.0 && s <= 1.0)) {
      return makeError(ErrorCode::kOutOfRange, where + ".score must be in [0, 1]");
    }
    info.score = static_cast<float>(s);
  }
  const auto box = j.find("box");
  if (box != j.end()) {
    // COCO's [x, y, width, height] in pixels; a pixel is in the box when its centre is.
    const std::string msg = where +
                            ".box must be [x, y, width, height]: 4 finite numbers (pixels) " +
                            "with width and height above 0, within 1e6";
    if (!box->is_array() || box->size() != 4) return makeError(ErrorCode::kInvalidArgument, msg);
    double v[4];
    for (int k = 0; k < 4; ++k) {
      if (!(*box)[k].is_number()) return makeError(ErrorCode::kInvalidArgument, msg);
      v[k] = (*box)[k].get<double>();
      if (!std::isfinite(v[k]) || std::fabs(v[k]) > 1e6) {
        return makeError(ErrorCode::kInvalidArgument, msg);
      }
    }
    if (!(v[2] > 0.0 && v[3] > 0.0)) return makeError(ErrorCode::kInvalidArgument, msg);
    info.box =
        PixelBox{static_cast<int>(std::ceil(v[0] - 0.5)), static_cast<int>(std::ceil(v[1] - 0.5)),
                 static_cast<int>(std::floor(v[0] + v[2] - 0.5)),
                 static_cast<int>(std::floor(v[1] + v[3] - 0.5))};
    if (info.box->empty()) {
      return makeError(ErrorCode::kInvalidArgument, where + ".box holds no pixel centre");
    }
  }
  return info;
}

Result<std::vector<InstanceInfo>> parseInstanceArray(const json& arr) {
  if (!arr.is_array()) {
    return makeError(ErrorCode::kInvalidArgument, "instances must be a JSON array");
  }
  std::vector<InstanceInfo> out;
  std::unordered_set<std::uint32_t> seen;
  for (std::size_t i = 0; i < arr.size(); ++i) {
    auto info = parseOneInstance(arr[i], i);
    if (!info) return info.error();
    if (!seen.insert(info->id).second) {
      return makeError(ErrorCode::kInvalidArgument,
                       "instance id " + std::to_string(info->id) + " is listed twice");
    }
    out.push_back(std::move(*info));
  }
  return out;
}

Result<json> parseJson(std::string_view text, const char* what) {
  json j = json::parse(text.begin(), text.end(), nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) {
    return makeError(ErrorCode::kInvalidArgument, std::string(what) + " is not valid JSON");
  }
  return j;
}

}  // namespace

Result<std::vector<InstanceInfo>> parseInstanceList(std::string_view text) {
  auto j = parseJson(text, "instance list");
  if (!j) return j.error();
  if (j->is_object()) {
    const auto it = j->find("instances");
    if (it == j->end()) {
      return makeError(ErrorCode::kInvalidArgument, "instance list object has no \"instances\"");
    }
    return parseInstanceArray(*it);
  }
  return parseInstanceArray(*j);
}

Result<InstanceMask> decodeInstanceMask(std::string_view png_bytes,
                                        std::vector<InstanceInfo> instances, int expected_width,
                                        int expected_height) {
  auto img = decodeAny(png_bytes, cv::IMREAD_UNCHANGED, "instance mask");
  if (!img) return img.error();
  const cv::Mat& m = *img;
  if (m.channels() != 1 || (m.depth() != CV_8U && m.depth() != CV_16U)) {
    return makeError(ErrorCode::kInvalidArgument,
                     "instance mask must be a one-channel 8-bit or 16-bit image");
  }
  if (m.cols != expected_width || m.rows != expected_height) {
    return makeError(ErrorCode::kInvalidArgument, "instance mask is " + sizeText(m.cols, m.rows) +
                                                      " but the frame is " +
                                                      sizeText(expected_width, expected_height));
  }
  std::vector<bool> listed(65536, false);
  for (const auto& inst : instances) {
    if (inst.id == 0 || inst.id > 65535) {
      return makeError(ErrorCode::kOutOfRange, "instance ids must be in [1, 65535]");
    }
    if (m.depth() == CV_8U && inst.id > 255) {
      return makeError(ErrorCode::kOutOfRange,
                       "instance id " + std::to_string(inst.id) + " cannot occur in an 8-bit mask");
    }
    listed[inst.id] = true;
  }
  InstanceMask out;
  out.width = m.cols;
  out.height = m.rows;
  out.ids.resize(static_cast<std::size_t>(m.cols) * static_cast<std::size_t>(m.rows));
  for (int v = 0; v < m.rows; ++v) {
    for (int u = 0; u < m.cols; ++u) {
      const std::uint32_t id =
          m.depth() == CV_8U ? m.at<std::uint8_t>(v, u) : m.at<std::uint16_t>(v, u);
      if (id != 0 && !listed[id]) {
        return makeError(ErrorCode::kOutOfRange, "instance mask has id " + std::to_string(id) +
                                                     " at pixel (" + std::to_string(u) + ", " +
                                                     std::to_string(v) +
                                                     ") that the instance list does not name");
      }
      out.ids[static_cast<std::size_t>(v) * m.cols + u] = id;
    }
  }
  out.instances = std::move(instances);
  return out;
}

namespace {

// COCO's compressed counts: LEB128-like 5-bit groups offset by 48, with the sign in bit 4 of
// the last group, and each count from the third on stored as a difference to the one two back.
Result<std::vector<std::uint64_t>> decodeCocoCounts(const std::string& s) {
  std::vector<std::int64_t> counts;
  std::size_t p = 0;
  while (p < s.size()) {
    std::int64_t x = 0;
    int k = 0;
    bool more = true;
    while (more) {
      if (p >= s.size()) {
        return makeError(ErrorCode::kInvalidArgument, "RLE counts string ends inside a number");
      }
      const int c = static_cast<int>(static_cast<unsigned char>(s[p])) - 48;
      if (c < 0 || c > 63) {
        return makeError(ErrorCode::kInvalidArgument, "RLE counts string has an invalid character");
      }
      if (k > 55) return makeError(ErrorCode::kOutOfRange, "RLE count does not fit 64 bits");
      x |= static_cast<std::int64_t>(c & 0x1f) << k;
      more = (c & 0x20) != 0;
      ++p;
      k += 5;
      if (!more && (c & 0x10) != 0) x |= -(std::int64_t{1} << k);
    }
    if (counts.size() > 2) x += counts[counts.size() - 2];
    counts.push_back(x);
  }
  std::vector<std::uint64_t> out;
  out.reserve(counts.size());
  for (std::int64_t c : counts) {
    if (c < 0) return makeError(ErrorCode::kInvalidArgument, "RLE has a negative run length");
    out.push_back(static_cast<std::uint64_t>(c));
  }
  return out;
}

}  // namespace

namespace {

// The run lengths of one COCO RLE object, checked against the frame size.
Result<std::vector<std::uint64_t>> parseRleRuns(const json& j, int expected_width,
                                                int expected_height) {
  if (!j.is_object()) return makeError(ErrorCode::kInvalidArgument, "RLE must be a JSON object");
  const auto size = j.find("size");
  if (size == j.end() || !size->is_array() || size->size() != 2 ||
      !(*size)[0].is_number_integer() || !(*size)[1].is_number_integer()) {
    return makeError(ErrorCode::kInvalidArgument, "RLE size must be [height, width]");
  }
  const auto h = (*size)[0].get<std::int64_t>();
  const auto w = (*size)[1].get<std::int64_t>();
  if (h != expected_height || w != expected_width) {
    return makeError(ErrorCode::kInvalidArgument, "RLE size is " + std::to_string(w) + "x" +
                                                      std::to_string(h) + " but the frame is " +
                                                      sizeText(expected_width, expected_height));
  }
  const auto counts_it = j.find("counts");
  if (counts_it == j.end()) return makeError(ErrorCode::kInvalidArgument, "RLE has no counts");
  std::vector<std::uint64_t> counts;
  if (counts_it->is_string()) {
    auto c = decodeCocoCounts(counts_it->get<std::string>());
    if (!c) return c.error();
    counts = std::move(*c);
  } else if (counts_it->is_array()) {
    for (const auto& c : *counts_it) {
      if (!c.is_number_integer() || c.get<std::int64_t>() < 0) {
        return makeError(ErrorCode::kInvalidArgument, "RLE counts must be non-negative integers");
      }
      counts.push_back(c.get<std::uint64_t>());
    }
  } else {
    return makeError(ErrorCode::kInvalidArgument, "RLE counts must be a string or an array");
  }
  const std::uint64_t n = static_cast<std::uint64_t>(w) * static_cast<std::uint64_t>(h);
  std::uint64_t total = 0;
  for (std::uint64_t c : counts) {
    total += c;
    if (total > n) break;
  }
  if (total != n) {
    return makeError(ErrorCode::kInvalidArgument, "RLE run lengths add up to " +
                                                      std::to_string(total) + ", not " +
                                                      std::to_string(n) + " pixels");
  }
  return counts;
}

// Calls paint(row-major index) for every pixel inside the mask: runs alternate 0/1 starting with
// 0, in column-major (Fortran) order. Costs the mask's area, not the frame's.
template <typename Paint>
void paintRuns(const std::vector<std::uint64_t>& counts, int width, int height, Paint paint) {
  const auto h = static_cast<std::uint64_t>(height);
  const auto w = static_cast<std::uint64_t>(width);
  std::uint64_t pos = 0;
  for (std::size_t r = 0; r < counts.size(); ++r) {
    if (r % 2 == 1) {
      for (std::uint64_t k = pos; k < pos + counts[r]; ++k) paint((k % h) * w + k / h);
    }
    pos += counts[r];
  }
}

std::uint64_t onesOf(const std::vector<std::uint64_t>& counts) {
  std::uint64_t ones = 0;
  for (std::size_t r = 1; r < counts.size(); r += 2) ones += counts[r];
  return ones;
}

Status checkFrameSize(int width, int height) {
  if (width <= 0 || height <= 0 || width > kMaxImageSide || height > kMaxImageSide ||
      static_cast<std::uint64_t>(width) * static_cast<std::uint64_t>(height) > kMaxPixels) {
    return makeError(
        ErrorCode::kInvalidArgument,
        "frame size " + sizeText(width, height) + " is empty or larger than 4096 x 4096 pixels");
  }
  return {};
}

}  // namespace

Result<std::vector<std::uint8_t>> decodeCocoRle(std::string_view text, int expected_width,
                                                int expected_height) {
  if (Status s = checkFrameSize(expected_width, expected_height); !s) return s.error();
  auto j = parseJson(text, "RLE");
  if (!j) return j.error();
  auto runs = parseRleRuns(*j, expected_width, expected_height);
  if (!runs) return runs.error();
  std::vector<std::uint8_t> mask(static_cast<std::size_t>(expected_width) * expected_height, 0);
  paintRuns(*runs, expected_width, expected_height, [&mask](std::uint64_t i) { mask[i] = 1; });
  return mask;
}

Result<std::string> encodeCocoRle(const std::vector<std::uint8_t>& mask, int width, int height) {
  if (width <= 0 || height <= 0 ||
      mask.size() != static_cast<std::size_t>(width) * static_cast<std::size_t>(height)) {
    return makeError(ErrorCode::kInvalidArgument,
                     "RLE: the mask does not hold width * height values");
  }
  std::vector<std::int64_t> counts;
  std::uint8_t current = 0;
  std::int64_t run = 0;
  for (int u = 0; u < width; ++u) {
    for (int v = 0; v < height; ++v) {
      const std::uint8_t m = mask[static_cast<std::size_t>(v) * width + u] != 0 ? 1 : 0;
      if (m != current) {
        counts.push_back(run);
        run = 0;
        current = m;
      }
      ++run;
    }
  }
  counts.push_back(run);
  std::string s;
  for (std::size_t i = 0; i < counts.size(); ++i) {
    std::int64_t x = counts[i];
    if (i > 2) x -= counts[i - 2];
    bool more = true;
    while (more) {
      int c = static_cast<int>(x & 0x1f);
      x >>= 5;
      more = (c & 0x10) ? x != -1 : x != 0;
      if (more) c |= 0x20;
      s.push_back(static_cast<char>(c + 48));
    }
  }
  json j = {{"size", {height, width}}, {"counts", s}};
  return j.dump();
}

Result<InstanceMask> decodeRleInstances(std::string_view text, int expected_width,
                                        int expected_height) {
  if (Status s = checkFrameSize(expected_width, expected_height); !s) return s.error();
  auto j = parseJson(text, "RLE instance list");
  if (!j) return j.error();
  const json* arr = &*j;
  if (j->is_object() && j->contains("instances")) arr = &(*j)["instances"];
  auto infos = parseInstanceArray(*arr);
  if (!infos) return infos.error();
  const std::uint64_t frame = static_cast<std::uint64_t>(expected_width) * expected_height;
  std::vector<std::vector<std::uint64_t>> runs;
  std::uint64_t painted = 0;
  for (std::size_t i = 0; i < infos->size(); ++i) {
    const auto rle = (*arr)[i].find("rle");
    const bool box_only = (*infos)[i].box.has_value();
    if (rle == (*arr)[i].end() && box_only) {
      runs.emplace_back();  // its pixels are its box's
      continue;
    }
    if (box_only) {
      return makeError(ErrorCode::kInvalidArgument,
                       "instances[" + std::to_string(i) +
                           "] has both \"rle\" and \"box\": give a mask or a box, not both");
    }
    if (rle == (*arr)[i].end()) {
      return makeError(ErrorCode::kInvalidArgument,
                       "instances[" + std::to_string(i) + "] has neither \"rle\" nor \"box\"");
    }
    auto r = parseRleRuns(*rle, expected_width, expected_height);
    if (!r) {
      return makeError(r.error().code,
                       "instances[" + std::to_string(i) + "].rle: " + r.error().message);
    }
    // Overlaps beyond a few layers are no segmenter's output; refusing them bounds the work.
    painted += onesOf(*r);
    if (painted > 4 * frame) {
      return makeError(ErrorCode::kOutOfRange,
                       "RLE masks cover the frame more than four times over");
    }
    runs.push_back(std::move(*r));
  }
  InstanceMask out;
  out.width = expected_width;
  out.height = expected_height;
  out.ids.assign(static_cast<std::size_t>(frame), 0);
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const std::uint32_t id = (*infos)[i].id;
    paintRuns(runs[i], expected_width, expected_height,
              [&out, id](std::uint64_t k) { out.ids[k] = id; });
  }
  out.instances = std::move(*infos);
  return out;
}

Result<InstanceMask> decodeFrameInstances(std::string_view list_json, std::string_view masks, int w,
                                          int h) {
  auto bad = [](const std::string& message) {
    return makeError(ErrorCode::kInvalidArgument, message);
  };
  const nlohmann::json list = nlohmann::json::parse(list_json, nullptr, false);
  if (!list.is_array()) return bad("the instances must be a JSON array");
  bool rle = false;
  for (const nlohmann::json& i : list) rle = rle || (i.is_object() && i.contains("rle"));
  InstanceMask out;
  if (rle) {
    if (!masks.empty()) {
      return bad("give masks either as the \"masks\" part or as RLE in meta, not both");
    }
    auto mask = decodeRleInstances(list_json, w, h);
    if (!mask.ok()) return bad("instances: " + mask.error().message);
    out = std::move(*mask);
  } else {
    auto infos = parseInstanceList(list_json);
    if (!infos.ok()) return bad("instances: " + infos.error().message);
    if (masks.empty()) {
      for (const InstanceInfo& i : *infos) {
        if (!i.box) {
          return bad("instance " + std::to_string(i.id) +
                     " needs a mask (the \"masks\" part or RLE) or a \"box\"");
        }
      }
      out = InstanceMask{w, h, std::vector<std::uint32_t>(static_cast<std::size_t>(w) * h, 0),
                         std::move(*infos)};
    } else {
      auto mask = decodeInstanceMask(masks, std::move(*infos), w, h);
      if (!mask.ok()) return bad("masks: " + mask.error().message);
      out = std::move(*mask);
      // A box-only instance has no mask: its id in the masks part would be a second one.
      std::vector<bool> boxed(65536, false);
      for (const InstanceInfo& i : out.instances) boxed[i.id] = i.box.has_value();
      for (std::uint32_t id : out.ids) {
        if (id != 0 && boxed[id]) {
          return bad("instance " + std::to_string(id) +
                     " has a \"box\" and pixels in the masks part: give a mask or a box, not both");
        }
      }
    }
  }
  for (const InstanceInfo& i : out.instances) {
    if (i.box && (i.box->u_max < 0 || i.box->v_max < 0 || i.box->u_min >= w || i.box->v_min >= h)) {
      return bad("the box of instance " + std::to_string(i.id) + " lies outside the " +
                 std::to_string(w) + "x" + std::to_string(h) + " image");
    }
  }
  return out;
}

}  // namespace semmap
