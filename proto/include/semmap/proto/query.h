#pragma once
// The map's objects and the queries on them, on the wire: objects, nearest, goal, what is at a
// point, the occupancy grid's summary, a map import's answer, and the service's class and
// method lists.

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "semmap/proto/json.h"

namespace semmap::proto {

/// An object of the map (SemanticObject in the mapping library), in the map frame.
struct Object {
  std::uint32_t id = 0;
  std::string class_name;
  Eigen::Vector3f centroid = Eigen::Vector3f::Zero();
  Aabb box;
  float confidence = 0.0f;  ///< mean probability of the class over its cells
  std::uint64_t voxels = 0;
  std::uint32_t observations = 0;
  double first_seen_s = 0.0;  ///< stamp of the frame it became an object in
  double last_seen_s = 0.0;   ///< stamp of the last frame that observed it
};
json toJson(const Object& o);
Status fromJson(const json& j, Object& out);

/// GET .../objects.
struct ObjectList {
  std::uint32_t sequence = 0;  ///< frames fused when the list was taken
  std::vector<Object> objects;
};
json toJson(const ObjectList& l);
Status fromJson(const json& j, ObjectList& out);

/// GET .../nearest.
struct Nearest {
  Eigen::Vector3f from = Eigen::Vector3f::Zero();
  Object object;
  double distance_m = 0.0;  ///< straight line from `from` to the centroid
  std::string metric;       ///< "path" (on the grid) or "euclidean"
  std::optional<double> path_length_m;
};
json toJson(const Nearest& n);
Status fromJson(const json& j, Nearest& out);

/// GET .../goal: a pose next to an object, or inside a region (goal?q=, see language.h).
struct Goal {
  std::optional<Object> object;                        ///< empty for a region's goal
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  ///< map frame, z = 0
  double yaw_rad = 0.0;
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();  ///< the yaw as x, y, z, w
  double path_length_m = 0.0;
  double clearance_m = 0.0;
  bool checked_against_grid = false;
};
json toJson(const Goal& g);
Status fromJson(const json& j, Goal& out);

/// GET .../at: the cell holding a point.
struct PointAnswer {
  Eigen::Vector3f point = Eigen::Vector3f::Zero();
  Eigen::Vector3i key = Eigen::Vector3i::Zero();
  bool occupied = false;
  std::vector<std::pair<std::string, float>> classes;  ///< class and probability
  std::optional<Object> object;
};
json toJson(const PointAnswer& a);
Status fromJson(const json& j, PointAnswer& out);

/// The answer of PUT .../grid.
struct GridInfo {
  int width = 0;
  int height = 0;
  double resolution_m = 0.0;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  ///< x, y, yaw of the lower-left pixel
};
json toJson(const GridInfo& g);
Status fromJson(const json& j, GridInfo& out);

/// The answer of PUT .../map.
struct ImportAnswer {
  std::uint64_t cells = 0;
  std::uint32_t objects = 0;
};
json toJson(const ImportAnswer& a);
Status fromJson(const json& j, ImportAnswer& out);

/// GET /v1/classes: the default class names and colours.
struct ClassInfo {
  std::string name;
  std::string colour;  ///< "#rrggbb"
};
struct ClassList {
  std::vector<ClassInfo> classes;
};
json toJson(const ClassList& l);
Status fromJson(const json& j, ClassList& out);

/// GET /v1/methods: the 3D segmentation methods.
struct MethodList {
  std::vector<std::string> methods;
};
json toJson(const MethodList& l);
Status fromJson(const json& j, MethodList& out);

}  // namespace semmap::proto
