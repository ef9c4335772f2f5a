#pragma once
// A posted frame (the parts of POST /v1/sessions/{id}/frames) decoded into the session's input.
//
// Parts: `meta` (JSON, required), `color` or `colour` (PNG/JPEG, optional), `depth` (16-bit PNG
// with meta.depth_scale, or 32-bit float TIFF in metres) or `cloud` (organized PCD), and `masks`
// (an instance-id PNG; omitted when the instances carry COCO RLE masks or there are none).
// meta: {"stamp": s, "intrinsics": {"width", "height", "fx", "fy", "cx", "cy"},
//        "depth_scale": 5000, "transforms": [{"parent", "child", "translation", "rotation"}],
//        "covariance": [36 numbers, row-major, x y z roll pitch yaw],
//        "instances": [{"id", "class", "score", "rle"? | "box"?}]}
// An instance with "box" ([x, y, width, height], pixels) and no mask is box-only. A frame
// without "instances" is segmented by the session's 2D segmenter, when it has one.

#include <cstddef>
#include <string>

#include "semmap/core/result.h"
#include "semmap/mapping/session.h"
#include "semmap/proto/wire.h"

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
};

/// Decodes and checks every part; fails without side effects on anything malformed: bad JSON,
/// missing parts, images whose size disagrees with the intrinsics or is beyond the limits,
/// masks naming unlisted instances, boxes outside the image or of instances that also have a
/// mask, non-finite or non-unit transforms, a covariance that is not 36 finite numbers
/// (positive semi-definiteness is checked by the session).
Result<DecodedFrame> decodeFrame(const FrameParts& parts, const FrameLimits& limits);

}  // namespace semmap::server
