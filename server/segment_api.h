#pragma once
// HTTP handlers of the segmentation API, kept apart from main() so that tests can call them.

#include <string>

#include "semmap/core/result.h"
#include "semmap/segmentation/segmenter.h"

namespace semmap::server {

/// An HTTP answer: status and JSON body.
struct Reply {
  int status = 200;
  std::string body;
};

/// The HTTP status of an error code: the one place where codes map to statuses.
int httpStatus(ErrorCode code);

/// {"error": {"code": ..., "message": ...}} with the status of the code.
Reply errorReply(const Error& error);

/// The parts of a POST /v1/segment request (multipart/form-data fields).
struct SegmentRequest {
  std::string colour;         ///< PNG/JPEG bytes, optional
  std::string depth;          ///< 16-bit PNG or float TIFF bytes
  std::string mask;           ///< instance-id PNG bytes (or empty when rle_instances is set)
  std::string instances;      ///< JSON list of instances for `mask`
  std::string rle_instances;  ///< JSON list of instances with COCO RLE masks
  std::string intrinsics;     ///< JSON {"width","height","fx","fy","cx","cy"}
  std::string options;  ///< JSON {"method", "voxel_m", "depth_scale", "floor": {...}}, optional
};

/// Segments one frame; the body lists every detection with its box, centroid and voxels.
Reply segment(const SegmentRequest& request);

/// The JSON answer for a segmented frame.
Reply segmentationReply(const FrameSegmentation& frame);

/// Frames of the built-in demo: the synthetic scene seen from a camera on an arc.
inline constexpr int kDemoFrames = 24;

/// Renders demo frame `frame_index`, degrades its masks as a segmenter would, and segments it
/// with `method`, removing the floor.
Reply demoSegmentation(int frame_index, const std::string& method);

}  // namespace semmap::server
