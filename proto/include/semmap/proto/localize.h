#pragma once
// Semantic relocalization on the wire: POST /v1/sessions/{id}/localize takes a frame's parts
// (as /frames does) and an optional prior, and answers where the frame was taken.

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "semmap/proto/json.h"

namespace semmap::proto {

/// The `prior` part: a pose the robot believes and its 6x6 covariance (ROS order x, y, z, roll,
/// pitch, yaw; row-major), of base_footprint, or of the sensor without a mounting.
struct LocalizePrior {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  std::array<double, 36> covariance{};
};
json toJson(const LocalizePrior& p);
/// A unit quaternion and 36 finite numbers; positive definiteness is the server's to check.
Status fromJson(const json& j, LocalizePrior& out);

/// A detection paired with a map object.
struct LocalizeMatch {
  std::uint32_t instance = 0;  ///< the detection's id in the frame's mask
  std::string class_name;
  std::uint32_t object = 0;  ///< the map object's id
  double residual_m = 0.0;
};

/// One ranked pose hypothesis.
struct LocalizeHypothesis {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  ///< of `frame` in the map
  std::array<double, 36> covariance{};                     ///< ROS order, row-major
  double score = 0.0;                                      ///< in [0, 1]
  double fitness_m = 0.0;
  bool converged = false;
  std::vector<LocalizeMatch> matches;
};
json toJson(const LocalizeHypothesis& h);
Status fromJson(const json& j, LocalizeHypothesis& out);

/// The answer of POST .../localize.
struct Localization {
  std::string frame;    ///< base_footprint, or the sensor's frame without a mounting
  bool planar = false;  ///< x, y, yaw estimated; z, roll and pitch from the mounting
  bool accepted = false;
  bool ambiguous = false;
  std::size_t detections = 0;
  std::size_t matched = 0;
  std::vector<LocalizeHypothesis> hypotheses;  ///< best first
  double segmentation_ms = 0.0;
  double total_ms = 0.0;
};
json toJson(const Localization& l);
Status fromJson(const json& j, Localization& out);

/// The "localized" member of a frame's 201 answer when its meta said "pose": "localize": the
/// hypothesis the frame was fused at (its pose, of `frame` in the map, and its covariance, which
/// became the frame's pose uncertainty).
struct FrameLocalization {
  std::string frame;  ///< base_footprint
  LocalizeHypothesis hypothesis;
};
json toJson(const FrameLocalization& l);
Status fromJson(const json& j, FrameLocalization& out);

/// The "localized" event: a localization ran, through POST .../localize or for a frame posted
/// with "pose": "localize".
struct LocalizedEvent {
  std::string source;                     ///< "localize" or "frame"
  double stamp_s = 0.0;                   ///< the frame's stamp
  std::optional<std::uint32_t> sequence;  ///< the frame fused at the pose, when one was
  std::string frame;                      ///< whose pose; empty when refused before any pose
  bool planar = false;
  bool accepted = false;
  bool ambiguous = false;
  bool fused = false;                      ///< a frame was fused at best
  std::optional<LocalizeHypothesis> best;  ///< absent when no pose was found
  std::string refused;                     ///< why nothing was answered or fused; else empty
};
json toJson(const LocalizedEvent& e);
Status fromJson(const json& j, LocalizedEvent& out);

}  // namespace semmap::proto
