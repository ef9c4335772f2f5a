#include "frame_decoder.h"

#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>

#include <png.h>
#include <nlohmann/json.hpp>

#include "semmap/core/image_size.h"
#include "semmap/proto/json.h"
#include "semmap/segmentation/decode.h"
#include "semmap/segmentation/pcd_header.h"

namespace semmap::server {

using namespace proto;  // the API's JSON forms

namespace {

Error bad(const std::string& message) { return makeError(ErrorCode::kInvalidArgument, message); }

// The image's size from its header, checked against the limit and the expected size.
Status checkImage(const std::string& bytes, const char* part, const FrameLimits& limits,
                  const PinholeIntrinsics* K) {
  std::uint64_t w = 0;
  std::uint64_t h = 0;
  if (!peekImageSize(bytes, w, h)) {
    // Formats without a known header (JPEG, TIFF) are checked after decoding.
    return {};
  }
  if (w * h > limits.max_image_pixels) {
    return makeError(ErrorCode::kTooLarge, std::string("the ") + part + " image has " +
                                               std::to_string(w) + "x" + std::to_string(h) +
                                               " pixels, more than the server's limit of " +
                                               std::to_string(limits.max_image_pixels));
  }
  if (K != nullptr &&
      (w != static_cast<std::uint64_t>(K->width) || h != static_cast<std::uint64_t>(K->height))) {
    return bad(std::string("the ") + part + " image is " + std::to_string(w) + "x" +
               std::to_string(h) + " but the intrinsics say " + std::to_string(K->width) + "x" +
               std::to_string(K->height));
  }
  return {};
}

// libpng reports errors by longjmp from its error callback; the message is kept here.
struct PngHeaderError {
  char message[200] = "";
};

void pngHeaderFail(png_structp png, png_const_charp message) {
  auto* error = static_cast<PngHeaderError*>(png_get_error_ptr(png));
  std::snprintf(error->message, sizeof error->message, "%s", message);
  png_longjmp(png, 1);
}

void pngHeaderWarn(png_structp, png_const_charp) {}

struct PngHeaderSource {
  const std::string* bytes;
  std::size_t offset = 0;
};

void pngHeaderRead(png_structp png, png_bytep out, png_size_t n) {
  auto* src = static_cast<PngHeaderSource*>(png_get_io_ptr(png));
  if (src->bytes->size() - src->offset < n) png_error(png, "the PNG is truncated");
  std::memcpy(out, src->bytes->data() + src->offset, n);
  src->offset += n;
}

bool isPng(const std::string& bytes) {
  return bytes.size() >= 8 &&
         png_sig_cmp(reinterpret_cast<png_const_bytep>(bytes.data()), 0, 8) == 0;
}

// A PNG colour image checked without decoding its pixels: libpng reads the signature and the
// chunks up to the image data, checking IHDR (its CRC, a width and height above 0, a valid
// combination of bit depth and colour type); the size must be the depth image's. Every valid
// combination is accepted, as the decoder turns each into 8-bit RGB.
Status checkPngColourHeader(const std::string& bytes, int width, int height) {
  PngHeaderError error;
  png_structp png =
      png_create_read_struct(PNG_LIBPNG_VER_STRING, &error, pngHeaderFail, pngHeaderWarn);
  if (png == nullptr) return makeError(ErrorCode::kInternal, "cannot start libpng");
  png_infop info = png_create_info_struct(png);
  if (info == nullptr) {
    png_destroy_read_struct(&png, nullptr, nullptr);
    return makeError(ErrorCode::kInternal, "cannot start libpng");
  }
  PngHeaderSource source{&bytes, 0};
  png_uint_32 w = 0;
  png_uint_32 h = 0;
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    return bad(std::string("color: not a readable PNG: ") + error.message);
  }
  png_set_read_fn(png, &source, pngHeaderRead);
  png_read_info(png, info);
  w = png_get_image_width(png, info);
  h = png_get_image_height(png, info);
  png_destroy_read_struct(&png, &info, nullptr);
  if (w != static_cast<png_uint_32>(width) || h != static_cast<png_uint_32>(height)) {
    return bad("color image is " + std::to_string(w) + "x" + std::to_string(h) +
               " but the depth image is " + std::to_string(width) + "x" + std::to_string(height));
  }
  return {};
}

Result<OrganizedCloud> readPostedPcd(const std::string& bytes, const FrameLimits& limits) {
  // The declared size against the limit and the part's length, before anything is written or
  // allocated for it.
  if (auto head = checkPcdHeader(bytes, bytes.size(), limits.max_image_pixels); !head.ok()) {
    return makeError(head.error().code, "the cloud part: " + head.error().message);
  }
  static std::atomic<unsigned> counter{0};
  const std::string path = limits.temp_dir + "/upload-" + std::to_string(::getpid()) + "-" +
                           std::to_string(counter++) + ".pcd";
  {
    std::ofstream out(path, std::ios::binary);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    if (!out) {
      std::remove(path.c_str());
      return makeError(ErrorCode::kIo, "cannot buffer the posted cloud");
    }
  }
  auto cloud = readOrganizedPcd(path, limits.max_image_pixels);
  std::remove(path.c_str());
  if (!cloud.ok()) {
    // The message names the temporary file; the client only needs to know the part is bad.
    return bad("the cloud part is not an organized PCD cloud");
  }
  return cloud;
}

}  // namespace

Result<OrganizedCloud> decodeCloud(const CloudParts& parts,
                                   const std::optional<PinholeIntrinsics>& intrinsics,
                                   double depth_scale, const FrameLimits& limits,
                                   bool decode_colour) {
  if (parts.depth.empty() == parts.cloud.empty()) {
    return bad("a frame needs exactly one of the parts \"depth\" and \"cloud\"");
  }
  if (!parts.depth.empty() && !intrinsics) {
    return bad("meta.intrinsics is required with a depth image");
  }
  const PinholeIntrinsics* K = intrinsics ? &*intrinsics : nullptr;
  for (const auto& [bytes, name] :
       {std::pair{&parts.colour, "color"}, std::pair{&parts.depth, "depth"},
        std::pair{&parts.masks, "masks"}}) {
    if (bytes->empty()) continue;
    if (Status s = checkImage(*bytes, name, limits, parts.cloud.empty() ? K : nullptr); !s.ok()) {
      return s.error();
    }
  }
  if (!parts.depth.empty()) {
    auto depth = decodeDepthImage(parts.depth, depth_scale);
    if (!depth.ok()) return bad("depth: " + depth.error().message);
    if (static_cast<std::uint64_t>(depth->width) * static_cast<std::uint64_t>(depth->height) >
        limits.max_image_pixels) {
      return makeError(ErrorCode::kTooLarge, "the depth image is beyond the server's size limit");
    }
    std::optional<ColourImage> colour;
    if (!parts.colour.empty() && !decode_colour && isPng(parts.colour)) {
      if (Status s = checkPngColourHeader(parts.colour, depth->width, depth->height); !s.ok()) {
        return s.error();
      }
    } else if (!parts.colour.empty()) {
      auto c = decodeColourImage(parts.colour);
      if (!c.ok()) return bad("color: " + c.error().message);
      colour = std::move(*c);
    }
    auto cloud = makeOrganizedCloud(*depth, colour ? &*colour : nullptr, *intrinsics);
    if (!cloud.ok()) return bad(cloud.error().message);
    return cloud;
  }
  auto cloud = readPostedPcd(parts.cloud, limits);
  if (!cloud.ok()) return cloud.error();
  if (static_cast<std::uint64_t>(cloud->width) * static_cast<std::uint64_t>(cloud->height) >
      limits.max_image_pixels) {
    return makeError(ErrorCode::kTooLarge, "the cloud has more points than the server's limit");
  }
  if (intrinsics && (intrinsics->width != cloud->width || intrinsics->height != cloud->height)) {
    return bad("the cloud is " + std::to_string(cloud->width) + "x" +
               std::to_string(cloud->height) + " but the intrinsics say " +
               std::to_string(intrinsics->width) + "x" + std::to_string(intrinsics->height));
  }
  return cloud;
}

Result<InstanceMask> decodeInstances(const json& instances, const std::string& masks, int w, int h,
                                     const FrameLimits& limits) {
  if (!instances.is_array()) return bad("meta.instances must be an array");
  if (instances.size() > limits.max_instances) {
    return makeError(ErrorCode::kTooLarge, std::to_string(instances.size()) +
                                               " instances, more than the server's limit of " +
                                               std::to_string(limits.max_instances));
  }
  auto mask = decodeFrameInstances(instances.dump(), masks, w, h);
  if (!mask.ok()) return bad(mask.error().message);
  return mask;
}

Result<DecodedFrame> decodeFrame(const FrameParts& parts, const FrameLimits& limits,
                                 ColourDecode colour) {
  if (parts.meta.empty()) return bad("the \"meta\" part (JSON) is required");
  const json meta = parseRequestJson(parts.meta);
  if (meta.is_discarded()) {
    return bad("the \"meta\" part is not valid JSON (or nested deeper than 64 levels)");
  }
  if (!meta.is_object()) return bad("the \"meta\" part must be a JSON object");
  for (auto it = meta.begin(); it != meta.end(); ++it) {
    static const char* const kKeys[] = {"stamp",      "intrinsics",    "depth_scale",
                                        "transforms", "covariance",    "instances",
                                        "pose",       "localize_prior"};
    bool known = false;
    for (const char* k : kKeys) known = known || it.key() == k;
    if (!known) return bad("meta: unknown field \"" + it.key() + "\"");
  }
  FrameInput in;
  if (!meta.contains("stamp") || !meta["stamp"].is_number() ||
      !std::isfinite(meta["stamp"].get<double>())) {
    return bad("meta.stamp (seconds) must be a finite number");
  }
  in.stamp = meta["stamp"].get<double>();
  if (meta.contains("intrinsics")) {
    auto K = parseIntrinsics(meta["intrinsics"], "meta.intrinsics");
    if (!K.ok()) return K.error();
    in.intrinsics = *K;
  }
  double depth_scale = 5000.0;
  if (meta.contains("depth_scale")) {
    if (!meta["depth_scale"].is_number()) return bad("meta.depth_scale must be a number");
    depth_scale = meta["depth_scale"].get<double>();
  }

  // Transforms and covariance before any image is decoded: they are cheap to check.
  if (meta.contains("transforms")) {
    const json& t = meta["transforms"];
    if (!t.is_array()) return bad("meta.transforms must be an array");
    if (t.size() > 64) return makeError(ErrorCode::kTooLarge, "more than 64 transforms");
    for (std::size_t i = 0; i < t.size(); ++i) {
      auto e = parseEdge(t[i], "meta.transforms[" + std::to_string(i) + "]");
      if (!e.ok()) return e.error();
      e->is_static = false;
      in.transforms.push_back(*e);
    }
  }
  if (meta.contains("covariance")) {
    const json& c = meta["covariance"];
    if (!c.is_array() || c.size() != 36) {
      return bad("meta.covariance must be 36 numbers (6x6, row-major, x y z roll pitch yaw)");
    }
    for (int i = 0; i < 36; ++i) {
      if (!c[i].is_number() || !std::isfinite(c[i].get<double>())) {
        return bad("meta.covariance must hold finite numbers");
      }
      in.covariance(i / 6, i % 6) = c[i].get<double>();
    }
  }

  bool localize_pose = false;
  std::optional<LocalizePrior> localize_prior;
  if (meta.contains("pose")) {
    if (meta["pose"] != "localize") {
      return bad(
          "meta.pose may only be \"localize\" (the server finds the pose); a known pose "
          "comes as meta.transforms");
    }
    localize_pose = true;
  }
  if (meta.contains("localize_prior")) {
    if (!localize_pose) return bad("meta.localize_prior needs meta.pose \"localize\"");
    LocalizePrior p;
    if (Status st = fromJson(meta["localize_prior"], p); !st.ok()) {
      return bad("meta.localize_prior: " + st.error().message);
    }
    localize_prior = p;
  }

  static const json kNone = json::array();
  const json& instances = meta.contains("instances") ? meta["instances"] : kNone;
  // The instance list's shape and size before any image is decoded.
  if (!instances.is_array()) return bad("meta.instances must be an array");
  if (instances.size() > limits.max_instances) {
    return makeError(ErrorCode::kTooLarge, std::to_string(instances.size()) +
                                               " instances, more than the server's limit of " +
                                               std::to_string(limits.max_instances));
  }
  const bool decode_colour = colour == ColourDecode::kAlways || !meta.contains("instances");
  auto cloud = decodeCloud({parts.colour, parts.depth, parts.cloud, parts.masks}, in.intrinsics,
                           depth_scale, limits, decode_colour);
  if (!cloud.ok()) return cloud.error();
  in.cloud = std::move(*cloud);
  auto mask = decodeInstances(instances, parts.masks, in.cloud.width, in.cloud.height, limits);
  if (!mask.ok()) return mask.error();
  in.mask = std::move(*mask);
  return DecodedFrame{std::move(in), meta.contains("instances"), localize_pose,
                      std::move(localize_prior)};
}

}  // namespace semmap::server
