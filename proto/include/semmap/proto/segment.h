#pragma once
// The answer of the stateless segmentation (POST /v1/segment, GET /v1/demo/frames/{n}/
// segmentation): one frame's detections in 3D, in the camera optical frame.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "semmap/proto/json.h"

namespace semmap::proto {

/// One detection, in the camera optical frame (x right, y down, z forward).
struct SegmentDetection {
  std::uint32_t id = 0;  ///< the instance's id in the mask
  std::string class_name;
  float score = 0.0f;
  std::string colour;  ///< the class colour, "#rrggbb"
  std::uint64_t points = 0;
  std::vector<Eigen::Vector3i> voxels;  ///< segmentation voxel keys
  std::string dropped;                  ///< why nothing was kept; empty when kept
  Eigen::Vector3f centroid_C = Eigen::Vector3f::Zero();
  Aabb box_C;
};

struct Segmentation {
  std::string method;
  double voxel_m = 0.0;
  std::string frame_id;
  std::vector<SegmentDetection> detections;
  /// The support plane n . p + d = 0 that was removed, in the camera frame, when there was one.
  std::optional<Eigen::Vector4d> support_plane;
};

json toJson(const Segmentation& s);
Status fromJson(const json& j, Segmentation& out);

}  // namespace semmap::proto
