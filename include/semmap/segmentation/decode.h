#pragma once
// Decoders of the frame inputs: colour and depth images, organized PCD clouds and instance
// masks. Every malformed input comes back as an Error; none of these throws or aborts.

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "semmap/core/result.h"
#include "semmap/geometry/camera.h"
#include "semmap/segmentation/frame.h"
#include "semmap/segmentation/pcd_header.h"

namespace semmap {

/// An 8-bit RGB image, row-major.
struct ColourImage {
  int width = 0;
  int height = 0;
  std::vector<Rgb> pixels;
};

/// A depth image in metres along the optical axis, row-major; NaN where there is no reading.
struct DepthImage {
  int width = 0;
  int height = 0;
  std::vector<float> depth_m;
};

/// Decodes a PNG or JPEG colour image (grey images are expanded to RGB).
Result<ColourImage> decodeColourImage(std::string_view bytes);

/// Decodes a depth image: a 16-bit single-channel PNG whose value / depth_scale is metres
/// (0 = no reading), or a 32-bit float single-channel TIFF in metres (0, NaN = no reading).
/// depth_scale must be in [0.001, 1e9] (TUM/Kinect: 5000 per metre).
Result<DepthImage> decodeDepthImage(std::string_view bytes, double depth_scale);

/// Wraps raw little-endian float32 depth in metres (width * height * 4 bytes).
Result<DepthImage> depthFromFloat32(std::string_view bytes, int width, int height);

/// Back-projects depth through the intrinsics into an organized cloud; colour may be empty,
/// else its size must match. Fails when the sizes disagree.
Result<OrganizedCloud> makeOrganizedCloud(const DepthImage& depth, const ColourImage* colour,
                                          const PinholeIntrinsics& intrinsics);

/// Reads an organized XYZ or XYZRGB PCD file (height > 1); NaN points have no depth. Its header
/// is checked before PCL reads it (checkPcdHeader in pcd_header.h): at most `max_points`
/// declared points (kTooLarge beyond), as many as the file's length can hold.
Result<OrganizedCloud> readOrganizedPcd(const std::string& path,
                                        std::uint64_t max_points = kDefaultMaxPcdPoints);

/// Parses a JSON list of instances: [{"id": 1, "class": "cup", "score": 0.9}, ...]; also
/// accepts an object with an "instances" member. Ids must be unique and in [1, 65535], scores
/// in [0, 1] (default 1), classes non-empty. An optional "box": [x, y, width, height] (pixels,
/// finite, width and height above 0) makes a box-only instance: InstanceInfo::box holds the
/// pixels whose centres lie in it.
Result<std::vector<InstanceInfo>> parseInstanceList(std::string_view json);

/// Decodes an instance-id PNG (8 or 16 bit, one channel) of the given size. Every non-zero id in
/// the image must be listed in `instances`.
Result<InstanceMask> decodeInstanceMask(std::string_view png_bytes,
                                        std::vector<InstanceInfo> instances, int expected_width,
                                        int expected_height);

/// Decodes one COCO run-length encoding ({"size": [h, w], "counts": "..."} compressed, or
/// "counts": [ints]) into a row-major binary mask (1 = inside) of the expected size.
Result<std::vector<std::uint8_t>> decodeCocoRle(std::string_view json, int expected_width,
                                                int expected_height);

/// Encodes a row-major binary mask as compressed COCO RLE JSON (the inverse of decodeCocoRle);
/// fails when the mask does not hold width * height values.
Result<std::string> encodeCocoRle(const std::vector<std::uint8_t>& mask, int width, int height);

/// Builds an instance mask from per-instance COCO RLE masks: a JSON list
/// [{"id":1, "class":"cup", "score":0.9, "rle": {...}}, ...]. Where instances overlap, the one
/// listed later wins, as when a segmenter paints its masks in order. An instance may have a
/// "box" instead of "rle" (box-only), not both.
Result<InstanceMask> decodeRleInstances(std::string_view json, int expected_width,
                                        int expected_height);

/// A frame's instances as POST .../frames takes them: the "instances" list (`list_json`, a JSON
/// array) with the "masks" part (`masks`, an id PNG, or empty). Members with a COCO "rle" paint
/// their own pixels (and exclude a masks part); box-only members need no mask and must have no
/// pixels in one; every other member needs the masks part. Boxes must meet the image.
Result<InstanceMask> decodeFrameInstances(std::string_view list_json, std::string_view masks,
                                          int width, int height);

}  // namespace semmap
