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

}  // namespace semmap::proto
