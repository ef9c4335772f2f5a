#pragma once
// `semmap-eval localize`: builds a map from a recorded sequence at its ground-truth poses, then
// localizes frames in it, without a prior or from priors that are wrong by a known amount, and
// compares each answer with the frame's ground truth.

#include <cstdint>
#include <string>
#include <vector>

#include "semmap/core/result.h"
#include "semmap/dataset/tum_sequence.h"
#include "semmap/eval/map_eval.h"
#include "semmap/localization/localize.h"

namespace semmap::eval {

struct LocalizeEvalOptions {
  MapEvalOptions map;  ///< how the map is fused (at the ground-truth poses)
  /// Map from the first half of the frames and localize the second half; otherwise map from
  /// every frame and localize every frame.
  bool first_half = true;
  /// A ground robot: the mounting base_footprint -> sensor of each frame is given (its
  /// ground-truth pose split by splitCameraPose) and x, y, yaw are estimated. Otherwise no
  /// mounting is given and the sensor's pose is estimated in 6 DoF.
  bool planar = true;
  bool with_prior = false;
  double prior_m = 1.0;      ///< prior translation offset (m), uniform in [0, prior_m] ...
  double prior_deg = 30.0;   ///< ... and rotation offset (deg), uniform in [-prior_deg, prior_deg]
  bool prior_exact = false;  ///< offsets of exactly prior_m and prior_deg, random directions
  /// Declared sigma of the prior, per axis, as a share of the offsets' bounds.
  double prior_sigma_share = 0.5;
  double wrong_m = 0.1;        ///< an accepted answer farther off than this is wrong ...
  double wrong_deg = 5.0;      ///< ... or turned more than this
  std::uint64_t seed = 5;      ///< of the prior offsets
  std::size_t max_frames = 0;  ///< localize at most this many (0 = all)
  LocalizeOptions localize;
};

/// One localized frame.
struct LocalizeEvalFrame {
  int index = 0;
  bool refused = false;  ///< localize() answered an error
  std::string refusal;   ///< its message
  bool accepted = false;
  bool ambiguous = false;
  double error_m = 0.0;  ///< of the best hypothesis against the ground truth
  double error_deg = 0.0;
  double score = 0.0;
  std::size_t matches = 0;
  double prior_error_m = 0.0;  ///< of the prior, when one was given
  double prior_error_deg = 0.0;
  double ms = 0.0;  ///< the localize() call
};

struct LocalizeEvalReport {
  std::string data_dir;
  std::size_t map_frames = 0;
  std::size_t map_objects = 0;
  std::vector<LocalizeEvalFrame> frames;
  std::size_t localized = 0;    ///< accepted and unambiguous
  std::size_t ambiguous = 0;    ///< accepted but ambiguous
  std::size_t refused = 0;      ///< an error, or not accepted
  std::size_t wrong = 0;        ///< localized beyond wrong_m or wrong_deg
  double median_error_m = 0.0;  ///< over the localized frames
  double median_error_deg = 0.0;
  double max_error_m = 0.0;
  double max_error_deg = 0.0;
  double median_ms = 0.0;
  double max_ms = 0.0;
};

/// Fuses the map and localizes the frames; fails on unreadable frames or frames without a pose.
Result<LocalizeEvalReport> runLocalizeEval(const dataset::Sequence& sequence,
                                           const LocalizeEvalOptions& options);

/// The summary and the frames as Markdown tables.
std::string toTable(const LocalizeEvalReport& report, bool per_frame);

/// {"localized", "refused", "wrong", "median_error_m", ..., "frames": [...]}
std::string toJson(const LocalizeEvalReport& report);

}  // namespace semmap::eval
