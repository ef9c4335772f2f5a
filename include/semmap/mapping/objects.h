#pragma once
// Object instances of a session map. Fusion gives every cell an owner (see semantic_map.h: a
// detection is associated with the instance its cells overlap, or starts a candidate); an object
// is a 26-connected group of one owner's cells whose most likely class is the owner's and reaches
// min_probability, with min_object_voxels cells and one at core_probability. So two objects of
// one class that touch stay two, as long as they were seen as two detections.
//  - An object keeps its id on its largest such group; another group of it that qualifies splits
//    off under a new id. A candidate whose group qualifies becomes an object under a new id,
//    with every cell it owned. Ids come from one counter and are never reused.
//  - Cells with no owner (set by hand, imported, or stored before cells had owners) are grouped
//    as before instances: a 26-connected group of one class joins the owner of its class it
//    touches most (the smaller id on a tie); one that touches none is a new object when it
//    qualifies.

#include <cstdint>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>

#include "semmap/core/types.h"
#include "semmap/mapping/semantic_map.h"

namespace semmap {

struct SemanticObject {
  std::uint32_t id = 0;
  std::string class_name;
  Eigen::Vector3f centroid = Eigen::Vector3f::Zero();  ///< probability-weighted, map frame
  /// Map frame, in whole cells: per axis, the cells between the 1 % and 99 % quantiles of the
  /// object's probability mass, so that the fringe pose noise spreads does not set it.
  Aabb box;
  float confidence = 0.0f;  ///< mean probability of the class over the object's cells
  std::size_t voxels = 0;
  /// Frames in which an observation reached the object; before it was an object, those of its
  /// most observed cell.
  std::uint32_t observations = 0;
  double first_seen = 0.0;  ///< stamp (s) of the frame it became an object in
  double last_seen = 0.0;   ///< stamp of the last frame that observed it
};

/// Keeps the objects of one map up to date.
class ObjectTracker {
 public:
  /// Regroups the map's cells into objects after frame (`sequence`, `stamp`) was fused, writes
  /// each cell's object id back into the map, and returns the objects, sorted by id. Only the
  /// objects the frame's changed cells touch are regrouped (the first update, one after
  /// restore() and one after a change of more than half the map regroup everything), so the
  /// cost follows what the frame changed, not the map's size. One tracker per map.
  const std::vector<SemanticObject>& update(SemanticMap& map, std::uint32_t sequence, double stamp);

  const std::vector<SemanticObject>& objects() const { return objects_; }
  /// The object with id `id`, or nullptr.
  const SemanticObject* find(std::uint32_t id) const;

  /// Restores objects saved earlier (ids, observation counts and times): the next update keeps
  /// them where their cells still are.
  void restore(std::vector<SemanticObject> objects, std::uint32_t next_id);
  std::uint32_t nextId() const { return next_id_; }

 private:
  std::vector<SemanticObject> objects_;
  std::unordered_map<std::uint32_t, std::vector<std::uint64_t>> members_;  // id -> packed keys
  std::uint32_t next_id_ = 1;
  bool synced_ = false;
};

/// Filters of an object query; unset fields match everything.
struct ObjectFilter {
  std::optional<std::string> class_name;
  std::optional<Aabb> region;  ///< objects whose box intersects it
  float min_confidence = 0.0f;
};

/// The objects matching `filter`, in the given order.
std::vector<SemanticObject> filterObjects(const std::vector<SemanticObject>& objects,
                                          const ObjectFilter& filter);

/// The object of class `class_name` (with confidence >= min_confidence) whose centroid is
/// nearest to `from`, and its Euclidean distance; nothing when there is none.
std::optional<std::pair<SemanticObject, double>> nearestObject(
    const std::vector<SemanticObject>& objects, const std::string& class_name,
    const Eigen::Vector3f& from, float min_confidence = 0.0f);

/// What the map holds at a point: the cell's classes with probabilities, most likely first, and
/// its object (0 = none).
struct PointQuery {
  VoxelKey key;
  bool occupied = false;  ///< a cell exists there
  std::vector<std::pair<std::string, float>> classes;
  std::uint32_t object = 0;
};
PointQuery queryPoint(const SemanticMap& map, const Eigen::Vector3f& p_map);

}  // namespace semmap
