#pragma once
// One mapping session: the whole per-frame pipeline of the paper, from a frame's cloud, masks,
// transforms and pose covariance to the fused map and its objects (Algorithm 1, then equations
// 1-5). The server holds one per session; `semmap-eval map` drives one over a recorded sequence.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "semmap/core/class_registry.h"
#include "semmap/core/result.h"
#include "semmap/geometry/camera.h"
#include "semmap/geometry/frame_tree.h"
#include "semmap/geometry/pose_noise.h"
#include "semmap/mapping/objects.h"
#include "semmap/mapping/semantic_map.h"
#include "semmap/nav/planner.h"
#include "semmap/segmentation/segmenter.h"

namespace semmap {

/// Everything that shapes a session's map; fixed when the session is created.
struct SessionConfig {
  std::string method = "expansion";  ///< one of kSegmenterNames
  /// Segmentation options; with support_plane.mode kGiven the floor is z = 0 in
  /// base_footprint, placed in the sensor frame through the frame tree.
  SegmenterOptions segmenter = defaultSegmenterOptions();
  FusionOptions fusion;
  FrameNames frames;
  int samples = 10;  ///< N of equation 5, in [1, 1000]
  NoiseModel noise_model = NoiseModel::kFull;
  NoiseAt noise_at = NoiseAt::kRobotPose;
  std::uint64_t seed = 1;  ///< the noisy poses of frame s are drawn from (seed, s): runs repeat

  /// 2 cm segmentation voxels, floor removal from the frame tree.
  static SegmenterOptions defaultSegmenterOptions();
};

/// Ok when every part is valid; the message names the field.
Status validate(const SessionConfig& config);

/// One frame as the session takes it.
struct FrameInput {
  double stamp = 0.0;
  OrganizedCloud cloud;  ///< sensor frame
  InstanceMask mask;     ///< same size as the cloud
  /// The intrinsics the cloud was made with; without them no cell decays (see semantic_map.h).
  std::optional<PinholeIntrinsics> intrinsics;
  std::vector<FrameEdge> transforms;               ///< this frame's dynamic transforms
  Covariance6d covariance = Covariance6d::Zero();  ///< of the robot's pose in the map
};

/// One detection of a frame, in the sensor and the map frame.
struct DetectionResult {
  std::string class_name;
  float score = 0.0f;
  std::uint32_t instance = 0;  ///< its id in the mask
  std::size_t points = 0;      ///< points kept by the 3D segmentation
  std::size_t voxels = 0;      ///< segmentation voxels
  Aabb box_sensor;
  Eigen::Vector3f centroid_sensor = Eigen::Vector3f::Zero();
  Aabb box_map;  ///< the sensor box's corners in the map, boxed again
  Eigen::Vector3f centroid_map = Eigen::Vector3f::Zero();
  std::string dropped_reason;  ///< why nothing was kept, when nothing was
};

/// Time spent per stage of one frame (ms).
struct StageTimes {
  double segmentation_ms = 0.0;
  double fusion_ms = 0.0;
  double objects_ms = 0.0;
};

struct FrameResult {
  std::uint32_t sequence = 0;
  std::vector<DetectionResult> detections;
  FusionStats fusion;
  StageTimes times;
  Eigen::Isometry3d T_map_sensor = Eigen::Isometry3d::Identity();
};

/// A frame segmented, its poses drawn and its observations placed, but not yet fused: what
/// MappingSession::prepare() hands to apply(). Points into the FrameInput it came from, which
/// must outlive it.
struct PreparedFrame {
  FrameResult result;  ///< detections and segmentation time so far
  FrameUpdate update;  ///< for SemanticMap::integrate
  FrameTree tree;      ///< the session's tree with this frame's transforms
  Eigen::Isometry3d T_map_base = Eigen::Isometry3d::Identity();
};

class MappingSession {
 public:
  /// Fails on an invalid configuration.
  static Result<std::unique_ptr<MappingSession>> create(const SessionConfig& config,
                                                        ClassRegistry classes = {});

  const SessionConfig& config() const { return config_; }

  /// Sets a static transform (see FrameTree::setStatic).
  Status setStatic(const std::string& parent, const std::string& child,
                   const Eigen::Isometry3d& T_parent_child);
  const FrameTree& frameTree() const { return tree_; }

  /// Segments, fuses and regroups one frame. Fails, changing nothing, on a mask of another
  /// size, bad transforms (non-rigid, loops, no path from the sensor to the map, more than 64),
  /// a covariance
  /// that is not positive semi-definite, or anything integrate() rejects.
  Result<FrameResult> ingest(const FrameInput& frame);
  /// ingest() in two steps, so that a server can let readers see the map while a frame is
  /// segmented: prepare() reads the session and changes nothing (it may run alongside readers,
  /// not alongside a change); apply() fuses and regroups. apply() fails, changing nothing, when
  /// the session took another frame in between.
  Result<PreparedFrame> prepare(const FrameInput& frame) const;
  Result<FrameResult> apply(PreparedFrame prepared);

  const SemanticMap& map() const { return map_; }
  const ObjectTracker& objects() const { return objects_; }
  /// The cells changed since the last call (see SemanticMap::takeTouched), for a store that
  /// writes only those.
  SemanticMap::Touched takeTouched() { return map_.takeTouched(); }

  /// The map, objects and robot pose: what a store keeps and restore() puts back.
  struct Saved {
    SemanticMap map;
    std::vector<SemanticObject> objects;
    std::uint32_t next_object_id = 1;
    std::optional<Eigen::Isometry3d> T_map_base;
  };
  /// A copy of the session's state, for undoing a change its store could not keep.
  Saved save() const;
  /// Puts back a saved or stored state (the map's sequence and classes included); nothing is
  /// left touched.
  void restore(Saved saved);
  /// Puts back a stored state, as restore() does.
  void restore(SemanticMap map, std::vector<SemanticObject> objects, std::uint32_t next_object_id,
               std::optional<Eigen::Isometry3d> T_map_base);
  /// Replaces the map (an import): it keeps the session's frame count, its objects are grouped
  /// anew at `stamp_s` (ids continue after the old ones), and nothing is left touched.
  void replaceMap(SemanticMap map, double stamp_s);
  std::uint32_t frames() const { return map_.lastSequence(); }
  /// Sets the session's 2D occupancy grid (in the map frame), replacing any earlier one; path
  /// lengths and goals use it from then on.
  void setGrid(OccupancyGrid grid, const NavOptions& options = {});
  /// The planner over the session's grid, or nullptr without one.
  const GridPlanner* planner() const { return planner_.get(); }
  /// The same planner, shared, for readers that outlive a later setGrid().
  std::shared_ptr<const GridPlanner> sharedPlanner() const { return planner_; }

  /// The robot's (base_footprint's) pose in the map at the last frame.
  const std::optional<Eigen::Isometry3d>& lastRobotPose() const { return last_robot_pose_; }

 private:
  MappingSession(SessionConfig config, ClassRegistry classes, std::unique_ptr<Segmenter> segmenter);

  SessionConfig config_;
  std::unique_ptr<Segmenter> segmenter_;
  FrameTree tree_;
  SemanticMap map_;
  ObjectTracker objects_;
  std::optional<Eigen::Isometry3d> last_robot_pose_;
  std::shared_ptr<const GridPlanner> planner_;
};

}  // namespace semmap
