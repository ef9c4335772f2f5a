#pragma once
// The session map M_t of paper section 3.2 (equation 5): a voxel grid in the map frame whose
// cells hold class probabilities, fused frame by frame from the detections cut out in 3D, with
// the pose uncertainty spread over N noisy sensor poses.
//
// What one frame changes (the paper is silent; this is semmap's rule):
//  - every cell an observation reaches, through any of the N poses, gets
//      p_c <- K * p_c + (1 - K) * o_c,   o_c = max over class-c detections d of score_d * n_d / N,
//    where n_d is the number of poses that move at least one of d's cells into this cell: the
//    sum over the N poses of equation 5, with the detection score as the observation's weight;
//    o is scaled down to sum to at most 1, so that sum_c p_c <= 1 (1 - sum is "no object");
//  - a cell no observation reaches but that the camera saw, i.e. its centre projects into the
//    depth image and a depth measured on its footprint ends inside the cell's cube (seen as a
//    surface the detector did not report) or the one at its centre beyond it (seen empty),
//    within surface_band_m, gets the same update with o = 0: it decays;
//  - cells out of the image, beyond the depth range, without depth, or behind the measured
//    surface (occluded) keep their value.
// Cells whose every probability fell below prune_below are removed.
//
// Instances (semmap's rule; the object-level mappers such as Voxblox++ do the like): every cell
// has one owner, the instance it belongs to, and an evidence counter for it. Each detection of a
// frame is associated with the instance of its class that holds the largest share of the
// detection's pose hits (the cells it reaches, weighted by how many of the N poses reach them),
// counted over the cells whose most likely class is the detection's; when that share is below
// kInstanceOverlap, the detection starts a new candidate instance. Within a frame a cell reached
// by several detections is claimed by the one of highest score x pose share. A claim by the
// owner raises its evidence (up to kMaxEvidence); a claim by another instance lowers it, and
// takes the cell over when it would fall to zero. So two adjacent objects seen as two detections
// keep their cells where they touch, and objects merge only when detections span both for as
// many frames as the evidence of the cells they take. Candidates become objects (and get an
// object id) in ObjectTracker, under the same rule as ever: min_object_voxels cells, one at
// core_probability, which one frame never reaches.

#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "semmap/core/class_registry.h"
#include "semmap/core/result.h"
#include "semmap/core/types.h"
#include "semmap/geometry/camera.h"
#include "semmap/segmentation/frame.h"

namespace semmap {

/// Parameters of one session's map.
struct FusionOptions {
  double voxel_m = 0.05;  ///< cell edge, in [0.005, 1] m
  double k = 0.85;        ///< K of equation 5, in [0, 1): the weight of the previous value
  /// Minimum top-class probability for a cell to join an object (and to be exported). Low,
  /// because pose uncertainty spreads an observation over the cells the N poses reach.
  double min_probability = 0.15;
  /// A group of cells is an object only when its most likely cell reaches this probability:
  /// the weak fringe a few wrong frames leave behind never does.
  double core_probability = 0.3;
  double prune_below = 0.02;  ///< cells with every probability below this are dropped
  /// Depth noise (m) allowed when the measured depth is compared with where the ray through a
  /// cell's centre enters and leaves the cell's cube: about 3 sigma of a Kinect at 3 m.
  double surface_band_m = 0.03;
  double max_view_depth_m = 6.0;  ///< cells farther from the camera are not judged seen
  bool decay = true;              ///< whether seen cells without an observation decay
  int min_object_voxels = 3;      ///< smaller connected groups are not objects
};

/// Ok when every field is in its range; the message names the field.
Status validate(const FusionOptions& options);

/// Index of a class inside one map.
using ClassId = std::uint16_t;
inline constexpr ClassId kNoClass = 0xFFFF;

/// Owner ids from here on are candidate instances, not (yet) objects; ids below are objects'.
inline constexpr std::uint32_t kFirstCandidateId = 0x80000000u;
/// The share of a detection's pose hits in an instance's cells that associates it with it.
inline constexpr float kInstanceOverlap = 0.3f;
/// The evidence a cell's owner can hold: the frames another instance needs to take the cell.
inline constexpr std::uint8_t kMaxEvidence = 15;

/// One cell: up to kSlots classes with their probabilities. When a cell would hold more, the
/// least likely class is dropped.
struct MapCell {
  static constexpr int kSlots = 4;
  std::array<ClassId, kSlots> classes{kNoClass, kNoClass, kNoClass, kNoClass};
  std::array<float, kSlots> p{};
  /// The instance it belongs to: 0 = none, an object's id, or from kFirstCandidateId on a
  /// candidate's.
  std::uint32_t object = 0;
  std::uint32_t last_observed = 0;  ///< sequence number of the last frame that observed it
  std::uint16_t observations = 0;   ///< frames that observed it (saturates at 65535)
  std::uint8_t evidence = 0;        ///< the owner's net claims, in [0, kMaxEvidence]

  /// Slot of the most likely class, or -1 when the cell holds none.
  int topSlot() const;
  ClassId topClass() const { return topSlot() < 0 ? kNoClass : classes[topSlot()]; }
  float topProbability() const { return topSlot() < 0 ? 0.0f : p[topSlot()]; }
  float probabilityOf(ClassId c) const;
};

/// One detection of a frame as fusion takes it: its class, score and its cells O_t (sensor
/// frame): the centres of its segmentation voxels, each moved through the N poses. Any points
/// will do, as long as they are no farther apart than a map voxel.
struct ObservedDetection {
  std::string class_name;
  float score = 1.0f;
  std::vector<Eigen::Vector3f> points_S;
};

/// Everything fusion needs from one frame.
struct FrameUpdate {
  std::uint32_t sequence = 0;  ///< > 0, increasing within a session
  double stamp = 0.0;          ///< seconds
  Eigen::Isometry3d T_map_sensor = Eigen::Isometry3d::Identity();  ///< the mean pose
  /// The N noisy poses of equation 4; empty means the mean pose alone.
  std::vector<Eigen::Isometry3d> samples_map_sensor;
  std::vector<ObservedDetection> detections;
  /// The frame's depth, for the visibility rule: the organized cloud and the intrinsics it was
  /// made with. Without intrinsics no cell decays.
  const OrganizedCloud* cloud = nullptr;
  std::optional<PinholeIntrinsics> intrinsics;
};

/// What one integrate() call did.
struct FusionStats {
  std::size_t observation_points = 0;  ///< detection points moved, times N
  std::size_t observed_cells = 0;      ///< cells that got an observation
  std::size_t decayed_cells = 0;       ///< seen cells without one
  std::size_t pruned_cells = 0;
  std::size_t cells = 0;  ///< cells in the map afterwards
};

/// The cells a map changed since they were last taken: each packed key with the object id the
/// cell had before the change; `all` when too many changed to list (regroup everything).
struct MapChanges {
  bool all = false;
  std::vector<std::pair<std::uint64_t, std::uint32_t>> cells;
};

/// The semantic voxel map of one session. Not thread-safe: one writer, or readers under a lock.
class SemanticMap {
 public:
  explicit SemanticMap(FusionOptions options = {}, ClassRegistry classes = {});

  const FusionOptions& options() const { return options_; }
  const ClassRegistry& registry() const { return registry_; }
  ClassRegistry& registry() { return registry_; }

  /// Fuses one frame. Fails, changing nothing, on a sequence number not above the last one, a
  /// non-finite pose or point, a pose beyond 2^19 cells of the origin or points that it would
  /// move beyond the packed keys' 2^20, more than 1000 noisy poses, a score outside [0, 1], or a
  /// cloud that does not fit the intrinsics.
  Result<FusionStats> integrate(const FrameUpdate& frame);

  /// The id of class `name` in this map, adding it when new (kNoClass past 65534 classes).
  ClassId classId(std::string_view name);
  /// The id of `name`, or kNoClass when the map has never seen it.
  ClassId findClass(std::string_view name) const;
  /// The name of class `id`.
  const std::string& className(ClassId id) const { return class_names_[id]; }
  const std::vector<std::string>& classNames() const { return class_names_; }
  Rgb classColour(ClassId id) const { return registry_.colourOf(class_names_[id]); }

  std::size_t size() const { return entries_.size(); }
  std::uint32_t lastSequence() const { return last_sequence_; }

  /// The cell at `key`, or nullptr.
  const MapCell* find(const VoxelKey& key) const;
  /// Whether p is finite and within the map's 2^20 cells of the origin on every axis.
  bool inRange(const Eigen::Vector3f& p_map) const;
  /// The cell holding map point p, or nullptr (also when p is not inRange).
  const MapCell* at(const Eigen::Vector3f& p_map) const {
    return inRange(p_map) ? find(keyOf(p_map)) : nullptr;
  }
  VoxelKey keyOf(const Eigen::Vector3f& p_map) const {
    return voxelKeyOf(p_map, static_cast<float>(options_.voxel_m));
  }
  Eigen::Vector3f centreOf(const VoxelKey& key) const {
    return voxelCentre(key, static_cast<float>(options_.voxel_m));
  }

  /// The object a cell is part of: its owner when that is an object (not a candidate) and the
  /// cell's most likely class reaches min_probability; else 0. The cells below it only carry
  /// their owner's claim for the next frames.
  std::uint32_t objectOf(const MapCell& cell) const {
    return cell.object < kFirstCandidateId &&
                   cell.topProbability() >= static_cast<float>(options_.min_probability)
               ? cell.object
               : 0;
  }

  /// Calls f(key, cell) for every cell, in storage order.
  void forEach(const std::function<void(const VoxelKey&, const MapCell&)>& f) const;

  /// Sets class `c`'s probability in the cell at `key` (creating it), e.g. when importing; p is
  /// clamped to [0, 1]. Does nothing for a class the map does not have or a NaN p.
  void setProbability(const VoxelKey& key, ClassId c, float p);
  /// Sets the owner of an existing cell (objects are kept by ObjectTracker), keeping its
  /// evidence, or setting it to 1 when the cell had no owner.
  void setObject(const VoxelKey& key, std::uint32_t object);
  /// Removes every cell.
  void clear();

  /// The cells changed (updated, decayed, removed, or set) since the last call, so that objects
  /// are regrouped only around them; clears the list.
  MapChanges takeChanges();

  /// Packed keys of every cell changed (updated, decayed, removed, set, object id changed) since
  /// the last call, for a store that writes only what a frame changed; duplicates possible.
  /// `all` is set after clear() or restore: everything must be rewritten.
  struct Touched {
    bool all = false;
    std::vector<std::uint64_t> keys;
  };
  Touched takeTouched();

  /// Puts back a cell saved earlier, exactly (class ids are this map's, see classNames()); no
  /// change is noted for the objects, whose tracker regroups after a restore anyway.
  void restoreCell(const VoxelKey& key, const MapCell& cell);
  /// Sets the sequence number of the last fused frame, when a saved map is restored.
  void restoreSequence(std::uint32_t sequence) { last_sequence_ = sequence; }

  /// Bytes held by the cells, the hash index and the block index.
  std::size_t memoryBytes() const;

  /// Whether the visibility rule judges only the cells of the 8 x 8 x 8 blocks that may lie in
  /// the camera's view (the default) or every cell of the map, as it once did: the same cells
  /// decay either way, in the same order; tests compare the two.
  void setBlockVisibility(bool on) { block_visibility_ = on; }

 private:
  struct Entry {
    std::uint64_t key;
    MapCell cell;
  };
  std::int64_t findIndex(std::uint64_t key) const;
  std::uint32_t findOrInsert(std::uint64_t key);
  void eraseAt(std::uint32_t index);
  void rehash(std::size_t capacity);
  void noteChange(std::uint64_t key, std::uint32_t object);
  std::size_t slotOf(std::uint64_t key) const;
  void noteBlockCell(std::uint64_t key, bool present);
  void viewCandidates(const Eigen::Isometry3d& T_map_sensor, const PinholeIntrinsics& K,
                      std::vector<std::uint32_t>& out) const;

  FusionOptions options_;
  ClassRegistry registry_;
  std::vector<std::string> class_names_;
  std::vector<Entry> entries_;        // dense cells
  std::vector<std::uint32_t> index_;  // open addressing: slot -> entries_ index, or kEmptySlot
  int shift_ = 60;
  std::uint32_t last_sequence_ = 0;
  std::vector<std::pair<std::uint64_t, std::uint32_t>> changes_;
  bool all_changed_ = true;  // a new map: nothing has been grouped yet
  std::vector<std::uint64_t> touched_;
  bool all_touched_ = false;
  // Which cells each 8 x 8 x 8 block of the map holds, so that the visibility rule passes over
  // the blocks out of view without touching their cells.
  struct Block {
    std::uint64_t key;                  // the packed key with every field divided by 8
    std::array<std::uint64_t, 8> bits;  // bit (x % 8) * 64 + (y % 8) * 8 + z % 8
  };
  std::vector<Block> blocks_;
  std::unordered_map<std::uint64_t, std::uint32_t> block_index_;  // block key -> blocks_ index
  bool block_visibility_ = true;
};

}  // namespace semmap
