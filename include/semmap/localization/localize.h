#pragma once
// Semantic relocalization (the paper's future work): where a frame was taken in a session's map,
// from the objects it sees. The frame is segmented in 3D with the session's method, its
// detections are paired with the map's objects of the same class, minimal sets of pairs give
// pose hypotheses (2 for a ground robot whose camera mounting is known: x, y, yaw; 3 in 6 DoF),
// each is scored by how well every detection agrees with the map (centroids, boxes, cells), the
// best are refined by PCL's ICP against the objects' cells, and the covariance comes from the
// point-to-plane Hessian at the optimum. The map is not changed.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "semmap/core/result.h"
#include "semmap/geometry/frame_tree.h"
#include "semmap/geometry/pose_noise.h"
#include "semmap/localization/hypotheses.h"
#include "semmap/mapping/objects.h"
#include "semmap/mapping/semantic_map.h"
#include "semmap/mapping/session.h"
#include "semmap/segmentation/segmenter.h"

namespace semmap {

/// Which degrees of freedom localize() estimates.
enum class LocalizeDof {
  kAuto,    ///< planar when the mounting base_footprint -> sensor is known, else full
  kPlanar,  ///< x, y, yaw of base_footprint; z, roll, pitch from the mounting (floor z = 0)
  kFull,    ///< all six, of base_footprint when the mounting is known, else of the sensor
};

/// A pose the caller believes, with its uncertainty.
struct PosePrior {
  /// Pose of the answer's frame (base_footprint, or the sensor without a mounting) in the map.
  Eigen::Isometry3d T_map_pose = Eigen::Isometry3d::Identity();
  /// ROS order x, y, z, roll, pitch, yaw (m^2, rad^2), translation in map axes and rotation
  /// about the pose's origin (NoiseAt::kRobotPose); positive definite in the estimated axes.
  Covariance6d covariance = Covariance6d::Identity();
};

/// How localize() works; defaults suit 5 cm maps of rooms.
struct LocalizeOptions {
  std::string method = "expansion";  ///< 3D segmentation method, one of kSegmenterNames
  SegmenterOptions segmenter = SessionConfig::defaultSegmenterOptions();
  FrameNames frames;
  LocalizeDof dof = LocalizeDof::kAuto;
  HypothesisOptions hypotheses;
  RefineOptions refine;
  int max_hypotheses = 3;  ///< k: hypotheses answered, best first, in [1, 20]
  int refined = 8;         ///< hypotheses refined by ICP, best pre-scores first, in [1, 100]
  /// The best hypothesis is accepted when its score reaches this (score in [0, 1]).
  double accept_score = 0.55;
  /// The answer is ambiguous when a distinct hypothesis scores at least this share of the best.
  double ambiguity_ratio = 0.8;
  /// With a prior, hypotheses whose Mahalanobis distance to it exceeds this many sigmas are
  /// dropped, and correspondences are gated by the same bound.
  double prior_sigmas = 4.0;
  /// The best is accepted only when its covariance's largest translation sigma (m) and
  /// rotation sigma (deg) stay within these: one flat face seen alone lets the pose slide.
  double max_sigma_m = 0.05;
  double max_sigma_deg = 2.0;
};

/// Ok when every field is in its range; the message names the field.
Status validate(const LocalizeOptions& options);

/// One ranked hypothesis.
struct LocalizeHypothesis {
  /// Pose of the answer's frame in the map.
  Eigen::Isometry3d T_map_pose = Eigen::Isometry3d::Identity();
  /// ROS order x, y, z, roll, pitch, yaw (m^2, rad^2), as PosePrior's; the axes a planar answer
  /// takes from the mounting have zero variance.
  Covariance6d covariance = Covariance6d::Zero();
  double score = 0.0;      ///< in [0, 1], see scoreHypothesis()
  double fitness_m = 0.0;  ///< RMS distance of the aligned detection points to the cells
  bool converged = false;  ///< ICP converged
  std::vector<LocalizeMatch> matches;
};

/// What localize() found.
struct LocalizeAnswer {
  std::string frame;    ///< the frame whose pose is answered: base_footprint or the sensor
  bool planar = false;  ///< x, y, yaw estimated; z, roll and pitch from the mounting
  /// T_pose_sensor: the mounting used (identity when the pose is the sensor's).
  Eigen::Isometry3d T_pose_sensor = Eigen::Isometry3d::Identity();
  std::vector<LocalizeHypothesis> hypotheses;  ///< best first, at most max_hypotheses
  bool accepted = false;         ///< the best reaches accept_score (and the prior's bound, if any)
  bool ambiguous = false;        ///< a distinct hypothesis scores close to the best
  std::size_t detections = 0;    ///< 3D detections kept by the segmentation
  std::size_t matched = 0;       ///< detections with an object of their class in reach
  double segmentation_ms = 0.0;  ///< the 3D segmentation
  double total_ms = 0.0;         ///< the whole call

  /// Whether a frame may be fused at hypotheses[0]: accepted and not ambiguous.
  bool unambiguous() const { return accepted && !ambiguous && !hypotheses.empty(); }
  /// The sensor's pose in the map under hypothesis i.
  Eigen::Isometry3d T_map_sensor(std::size_t i = 0) const {
    return hypotheses.at(i).T_map_pose * T_pose_sensor;
  }
};

/// Localizes one frame in a map. `statics` holds the session's static transforms (the
/// mounting); the frame's own transforms are added to them, its covariance is ignored.
/// Errors: kInvalidArgument for bad options, a mask of another size, bad transforms or a prior
/// whose covariance is not symmetric positive definite in the estimated axes; kUnprocessable
/// when fewer detections match an object of their class than a hypothesis needs (2 planar, 3
/// in 6 DoF, 1 with a prior), or when no pose agrees with them, saying how many matched and
/// how many are needed.
Result<LocalizeAnswer> localize(const SemanticMap& map, const std::vector<SemanticObject>& objects,
                                const FrameTree& statics, const FrameInput& frame,
                                const std::optional<PosePrior>& prior,
                                const LocalizeOptions& options);

/// The same on a session's map, with its method, segmentation options, frame names and static
/// transforms in place of those of `options`.
Result<LocalizeAnswer> localize(const MappingSession& session, const FrameInput& frame,
                                const std::optional<PosePrior>& prior,
                                LocalizeOptions options = {});

}  // namespace semmap
