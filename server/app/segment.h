#pragma once
// The stateless segmentation of POST /v1/segment and the built-in demo frames: one frame in,
// its 3D detections out, nothing kept.

#include <string>

#include "semmap/proto/segment.h"

#include "frame_decoder.h"
#include "semmap/core/result.h"
#include "semmap/segmentation/segmenter.h"

namespace semmap::server {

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
Result<proto::Segmentation> segment(const SegmentRequest& request, const FrameLimits& limits);

/// The answer for a segmented frame.
proto::Segmentation segmentationAnswer(const FrameSegmentation& frame);

/// Frames of the built-in demo: the synthetic scene seen from a camera on an arc.
inline constexpr int kDemoFrames = 24;

/// Renders demo frame `frame_index`, degrades its masks as a segmenter would, and segments it
/// with `method`, removing the floor.
Result<proto::Segmentation> demoSegmentation(int frame_index, const std::string& method);

}  // namespace semmap::server
