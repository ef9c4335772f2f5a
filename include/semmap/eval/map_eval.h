#pragma once
// `semmap-eval map`: fuses a recorded sequence (TUM layout: the cabinet data or a synthetic one)
// into a session map, optionally with pose noise added to the ground-truth poses and a
// covariance declared for it, and compares the objects with the ground-truth boxes. Any other
// recording (recording/recording.h) is fused at its own poses; a ScanNet scene's objects are
// compared with its aggregated instances (scannet_truth.h) when it has them.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "semmap/core/result.h"
#include "semmap/dataset/tum_sequence.h"
#include "semmap/eval/scannet_truth.h"
#include "semmap/mapping/session.h"

namespace semmap::eval {

struct MapEvalOptions {
  SessionConfig session = defaultSession();
  double pose_noise_m = 0.0;    ///< sigma of the noise added to x and y (and z when full)
  double pose_noise_rad = 0.0;  ///< sigma of the noise added to yaw (and roll, pitch when full)
  bool full_dof_noise = false;  ///< noise on all six axes instead of x, y, yaw
  std::uint64_t noise_seed = 7;
  /// Covariance declared with each frame: by default the one of the added noise.
  std::optional<Covariance6d> declared_covariance;
  std::size_t max_frames = 0;       ///< 0 = all
  double min_pose_agreement = 0.0;  ///< frames of masks.json below this are skipped

  /// 5 cm map voxels, N = 10, K = 0.85, expansion at 2 cm with the floor from the pose.
  static SessionConfig defaultSession();
};

/// How one ground-truth box compares with the object matched to it (nearest centre, same
/// class when the sequence names the boxes' classes).
struct TruthMatch {
  std::size_t truth_index = 0;
  std::string class_name;  ///< empty when the sequence does not name it
  std::optional<std::uint32_t> object;
  double centre_error_m = 0.0;    ///< between the box centres
  double max_side_error_m = 0.0;  ///< largest of the six face offsets (axis-aligned boxes)
  std::uint32_t instance_id = 0;  ///< ScanNet's instance id (objectId + 1); 0 otherwise
};

struct MapEvalReport {
  std::string data_dir;
  std::size_t frames = 0;
  std::size_t frames_skipped = 0;
  std::vector<SemanticObject> objects;
  std::vector<TruthMatch> truth;
  /// The file the truth came from (truth_objects.txt, a ScanNet aggregation); empty: none.
  std::string truth_source;
  std::size_t cells = 0;
  std::size_t memory_bytes = 0;
  double segmentation_ms_mean = 0.0;
  double fusion_ms_mean = 0.0;
  double objects_ms_mean = 0.0;
  std::shared_ptr<MappingSession> session;  ///< the fused session, for exports
};

/// Fuses the sequence; fails on unreadable frames or frames without a pose.
Result<MapEvalReport> runMapEval(const dataset::Sequence& sequence, const MapEvalOptions& options);

/// Fuses every frame of `recording` in order at its own poses (no pose noise: the declared
/// covariance only) and compares the objects with the boxes of `scannet` when given.
Result<MapEvalReport> runMapEval(recording::Recording& recording, const MapEvalOptions& options,
                                 const ScanNetTruth* scannet = nullptr);

/// Fuses the recording at `path` in whichever format it has: the TUM layout as a
/// dataset::Sequence (masks from `masks_dir`), a ScanNet scene compared with its aggregated
/// instances when it has them, any other recording without truth. Pose noise is for the TUM
/// layout only; instances_dir implies allow_empty (frames without a file have no instance).
Result<MapEvalReport> runMapEval(const std::string& path, recording::RecordingOptions recording,
                                 const MapEvalOptions& options, const std::string& masks_dir = "");

/// Per box, the object nearest its centre (of classes[b] when that is not empty).
std::vector<TruthMatch> matchTruth(const std::vector<SemanticObject>& objects,
                                   const std::vector<Aabb>& boxes,
                                   const std::vector<std::string>& classes);

/// The axis-aligned box of a ground-truth box (yaw applied).
Aabb alignedBox(const dataset::GtBox& box);

/// {"objects": [{"id", "class", "centroid", "min", "max", "confidence", "observations", ...}],
///  "truth": [...], "frames", "cells", ...}
std::string toJson(const MapEvalReport& report);

/// The objects and the truth comparison as Markdown tables.
std::string toTable(const MapEvalReport& report);

}  // namespace semmap::eval
