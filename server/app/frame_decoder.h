#pragma once
// A posted frame (the parts of POST /v1/sessions/{id}/frames) decoded into the session's input.
//
// Parts: `meta` (JSON, required), `color` or `colour` (PNG/JPEG, optional), `depth` (16-bit PNG
// with meta.depth_scale, or 32-bit float TIFF in metres) or `cloud` (organized PCD), and `masks`
// (an instance-id PNG; omitted when the instances carry COCO RLE masks or there are none).
// meta: {"stamp": s, "intrinsics": {"width", "height", "fx", "fy", "cx", "cy"},
//        "depth_scale": 5000, "transforms": [{"parent", "child", "translation", "rotation"}],
//        "covariance": [36 numbers, row-major, x y z roll pitch yaw],
//        "instances": [{"id", "class", "score", "rle"? | "box"?}],
//        "pose": "localize", "localize_prior": {"pose", "covariance"}}
// With "pose": "localize" the server finds the frame's pose in the map (from an optional
// "localize_prior", the `prior` part of POST .../localize) and fuses it there.
// An instance with "box" ([x, y, width, height], pixels) and no mask is box-only. A frame
// without "instances" is segmented by the session's 2D segmenter, when it has one.

#include <cstddef>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "semmap/core/result.h"
#include "semmap/mapping/session.h"
#include "semmap/proto/frame.h"

namespace semmap::server {

using proto::FrameParts;

struct FrameLimits {
  std::uint64_t max_image_pixels = 4096ull * 4096ull;  ///< per image, checked before decoding
  std::size_t max_instances = 256;
  std::string temp_dir = ".";  ///< where a posted PCD is written for PCL to read
};

/// A decoded frame, and whether it brought its own instances.
struct DecodedFrame {
  FrameInput input;
  /// meta has "instances" (possibly empty: the robot's segmenter found nothing). Without it,
  /// a session with a 2D segmenter segments the colour image itself.
  bool has_instances = false;
  /// meta.pose is "localize": the frame is fused at the pose localization finds.
  bool localize_pose = false;
  std::optional<proto::LocalizePrior> localize_prior;  ///< meta.localize_prior
};

/// The image parts of a frame, as posted.
struct CloudParts {
  std::string colour;  ///< PNG/JPEG, optional
  std::string depth;   ///< 16-bit PNG or 32-bit float TIFF; or
  std::string cloud;   ///< an organized PCD
  std::string masks;   ///< the instance-id PNG, only checked for its size here
};

/// The frame's cloud in the sensor frame, from its depth image and intrinsics (depth_scale units
/// per metre) or from its PCD, with the colour when given; every image's size is checked from
/// its header against the intrinsics and the limits before anything is decoded. Without
/// `decode_colour` a PNG colour part is only checked from its header (signature, IHDR: size,
/// bit depth and colour type, read by libpng) and the cloud has no colours; colour parts in
/// other formats are still decoded, as they have no header the server reads.
Result<OrganizedCloud> decodeCloud(const CloudParts& parts,
                                   const std::optional<PinholeIntrinsics>& intrinsics,
                                   double depth_scale, const FrameLimits& limits,
                                   bool decode_colour = true);

/// The instance mask of a w x h frame: `instances` is the JSON list of meta.instances (COCO RLE
/// masks, or ids of the `masks` PNG, or boxes).
Result<InstanceMask> decodeInstances(const nlohmann::json& instances, const std::string& masks,
                                     int w, int h, const FrameLimits& limits);

/// Decodes and checks every part; fails without side effects on anything malformed: bad JSON,
/// missing parts, images whose size disagrees with the intrinsics or is beyond the limits,
/// masks naming unlisted instances, boxes outside the image or of instances that also have a
/// mask, non-finite or non-unit transforms, a covariance that is not 36 finite numbers
/// (positive semi-definiteness is checked by the session).
///
/// The colour is only needed by a 2D segmenter, which runs on frames without "instances", and
/// by a replay of kept raw frames, which must decode it then: with kWhenSegmenting a frame that
/// brings its instances has its PNG colour part checked from the header alone (see decodeCloud):
/// damage inside the image data of a colour part that nothing reads is then not detected.
enum class ColourDecode { kAlways, kWhenSegmenting };
Result<DecodedFrame> decodeFrame(const FrameParts& parts, const FrameLimits& limits,
                                 ColourDecode colour = ColourDecode::kAlways);

}  // namespace semmap::server
