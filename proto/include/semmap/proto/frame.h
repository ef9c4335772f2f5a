#pragma once
// Frames on the wire: the parts of POST /v1/sessions/{id}/frames, its answer, the frame log and
// the trajectory.

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "semmap/proto/json.h"
#include "semmap/proto/localize.h"

namespace semmap::proto {

/// The parts of POST .../frames (FrameMeta in proto/openapi.yaml): meta is JSON; colour and
/// depth (or cloud) are image bytes as on disk; masks is an instance-id PNG or empty.
struct FrameParts {
  std::string meta;
  std::string colour;
  std::string depth;
  std::string cloud;
  std::string masks;
};

/// One detection of a frame's answer; sensor and map boxes are absent when it was dropped.
struct DetectionAnswer {
  std::uint32_t instance = 0;  ///< its id in the mask
  std::string class_name;
  float score = 0.0f;
  std::uint64_t points = 0;
  std::uint64_t voxels = 0;
  std::string dropped;                                   ///< why nothing was kept; empty when kept
  Eigen::Vector3f centroid_S = Eigen::Vector3f::Zero();  ///< sensor frame
  Aabb box_S;
  Eigen::Vector3f centroid_map = Eigen::Vector3f::Zero();
  Aabb box_map;
};

/// What fusion did with a frame.
struct FusionAnswer {
  std::uint64_t observed_cells = 0;
  std::uint64_t decayed_cells = 0;
  std::uint64_t pruned_cells = 0;
  std::uint64_t cells = 0;  ///< in the map afterwards
};

/// An instance the server's 2D segmenter found in a frame posted without instances.
struct Segmented2dInstance {
  std::uint32_t id = 0;
  std::string class_name;
  float score = 0.0f;
  int box[4] = {0, 0, 0, 0};  ///< x, y, width, height (pixels)
  std::uint64_t pixels = 0;
};

/// The 201 answer of POST .../frames.
struct FrameAnswer {
  std::uint32_t sequence = 0;
  double stamp_s = 0.0;
  std::vector<DetectionAnswer> detections;
  FusionAnswer fusion;
  Eigen::Isometry3d T_map_sensor = Eigen::Isometry3d::Identity();
  /// Per stage: decode, segment_2d (when it ran), segmentation, fusion, objects, store, total.
  std::map<std::string, double> times_ms;
  std::uint32_t objects = 0;  ///< objects in the map afterwards
  std::string segmenter_2d;   ///< the 2D segmenter that ran, or empty
  std::vector<Segmented2dInstance> segmented_2d;
  /// With "pose": "localize" in the meta: the pose the frame was fused at.
  std::optional<FrameLocalization> localized;

  /// Detections the map took (not dropped).
  std::uint32_t kept() const;
};

json toJson(const FrameAnswer& a);
Status fromJson(const json& j, FrameAnswer& out);

/// One entry of GET .../frames.
struct FrameLogEntry {
  std::uint32_t sequence = 0;
  double stamp_s = 0.0;
  double received_s = 0.0;                      ///< Unix time the server got it
  std::optional<Eigen::Isometry3d> robot_pose;  ///< base_footprint in the map
  bool raw = false;                             ///< whether the posted parts are kept
};

struct FrameLog {
  std::vector<FrameLogEntry> frames;
};
json toJson(const FrameLog& l);
Status fromJson(const json& j, FrameLog& out);

/// GET .../frames/{sequence}: the entry, the metadata posted and the answer given.
struct FrameRecord : FrameLogEntry {
  json meta;    ///< as posted
  json result;  ///< the FrameAnswer, as answered then
};
json toJson(const FrameRecord& r);
Status fromJson(const json& j, FrameRecord& out);

/// GET .../trajectory: the robot's pose at every frame, in the map frame.
struct TrajectoryPose {
  std::uint32_t sequence = 0;
  double stamp_s = 0.0;
  Eigen::Isometry3d T_map_base = Eigen::Isometry3d::Identity();
};
struct Trajectory {
  std::vector<TrajectoryPose> poses;
};
json toJson(const Trajectory& t);
Status fromJson(const json& j, Trajectory& out);

}  // namespace semmap::proto
