#pragma once
// The steps of localize() before the refinement: class-consistent correspondences between a
// frame's detections and the map's objects, pose hypotheses from minimal sets of them, and the
// score of a pose by how well every detection agrees with the map.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "semmap/core/types.h"
#include "semmap/geometry/pose_noise.h"
#include "semmap/localization/refine.h"
#include "semmap/mapping/objects.h"
#include "semmap/mapping/semantic_map.h"

namespace semmap {

/// One 3D detection of the frame as localization uses it, in the pose frame P (base_footprint,
/// or the sensor when no mounting is known).
struct LocalizeDetection {
  std::uint32_t instance = 0;  ///< its id in the frame's mask
  std::string class_name;
  Eigen::Vector3f centroid_P = Eigen::Vector3f::Zero();  ///< m, of its points
  Aabb box_P;                                            ///< box of its points
  std::vector<Eigen::Vector3f> points_P;                 ///< its segmentation voxels' centres (m)
};

/// A pairing of detection `detection` with map object `object` (indices into the lists).
struct Correspondence {
  std::size_t detection = 0;
  std::size_t object = 0;
};

/// One detection's match under a hypothesis.
struct LocalizeMatch {
  std::uint32_t instance = 0;  ///< the detection's id in the frame's mask
  std::string class_name;
  std::uint32_t object = 0;  ///< the map object's id
  /// RMS distance (m) from the detection's points, placed by the hypothesis, to the nearest
  /// cell of the object; its centroid's distance to the object's before a refinement.
  double residual_m = 0.0;
};

/// Tolerances of the hypothesis steps.
struct HypothesisOptions {
  /// A detection's centroid may lie this far from its object's: it is of the seen surface only,
  /// the object's is of every cell seen from any side.
  double centroid_gate_m = 0.4;
  /// Box sides of a detection may exceed its object's by this much (m) and still pair.
  double extent_slack_m = 0.25;
  double centroid_sigma_m = 0.15;  ///< sigma of the score's centroid term (m)
  double box_margin_m = 0.1;       ///< the object's box grown by this for the score's box term
  /// A detection point is supported when a cell of its class lies within this many map cells.
  int support_cells = 1;
  std::size_t max_hypotheses = 5000;  ///< minimal sets tried at most
};

/// Every pair (detection, object) of the same class whose sizes are compatible. With a prior,
/// only objects the detection's centroid can reach from it (`gate_m` around the prior's
/// prediction: the centroid gate plus the prior's sigmas) pair.
std::vector<Correspondence> classCorrespondences(
    const std::vector<LocalizeDetection>& detections, const std::vector<SemanticObject>& objects,
    const HypothesisOptions& options, const std::optional<Eigen::Isometry3d>& T_map_prior,
    double gate_m);

/// The number of detections that have at least one correspondence.
std::size_t matchedDetections(const std::vector<Correspondence>& correspondences);

/// Poses T_map_P from minimal sets of correspondences of distinct detections and distinct
/// objects whose distances agree within twice the centroid gate: pairs give x, y, yaw (P's z
/// axis is the map's, its height from the mounting) with z = 0 in the map, triples all six
/// axes (Umeyama's least squares). At most options.max_hypotheses.
std::vector<Eigen::Isometry3d> makeHypotheses(const std::vector<LocalizeDetection>& detections,
                                              const std::vector<SemanticObject>& objects,
                                              const std::vector<Correspondence>& correspondences,
                                              PoseDof dof, const HypothesisOptions& options);

/// The cells of each object, by object id, as centres in the map (m).
struct ObjectCells {
  std::vector<std::uint32_t> ids;                         ///< sorted object ids
  std::vector<std::vector<Eigen::Vector3f>> centres_map;  ///< same order
  /// The centres of object `id`, or nullptr.
  const std::vector<Eigen::Vector3f>* find(std::uint32_t id) const;
};

/// Gathers every cell that belongs to an object.
ObjectCells objectCells(const SemanticMap& map);

/// How well a pose explains the detections.
struct HypothesisScore {
  /// Mean over all detections of (centroid term + box term + support term) / 3 for its best
  /// object of the same class: exp(-d^2 / 2 sigma^2) of the centroid distance d, the share of
  /// the detection's box inside the object's (grown by box_margin_m), and the share of its
  /// points with a cell of its class within support_cells; 0 for a detection without one. In
  /// [0, 1].
  double score = 0.0;
  std::vector<LocalizeMatch> matches;  ///< detections with an object, by decreasing agreement
};

/// Scores T_map_P. Each object is matched to at most one detection (the better agreeing).
HypothesisScore scoreHypothesis(const SemanticMap& map, const std::vector<SemanticObject>& objects,
                                const std::vector<LocalizeDetection>& detections,
                                const Eigen::Isometry3d& T_map_P, const HypothesisOptions& options);

/// The quick score of a hypothesis before the cells are looked at: the number of detections
/// whose centroid lies within the centroid gate of an object of its class, each weighted by
/// its centroid term.
double preScore(const std::vector<SemanticObject>& objects,
                const std::vector<LocalizeDetection>& detections, const Eigen::Isometry3d& T_map_P,
                const HypothesisOptions& options);

/// The difference of two poses as a perturbation (dx, dy, dz, roll, pitch, yaw) in the ROS
/// order: translation in map axes, rotation (as a rotation vector) about the first's origin,
/// taking `from` to `to`.
Vector6d poseDifference(const Eigen::Isometry3d& from, const Eigen::Isometry3d& to);

}  // namespace semmap
