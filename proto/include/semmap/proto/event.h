#pragma once
// The server-sent events of GET /v1/sessions/{id}/events: each type's data, one struct each.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "semmap/proto/frame.h"
#include "semmap/proto/query.h"

namespace semmap::proto {

/// One event as it arrives: its id (for Last-Event-ID), type and data.
struct Event {
  std::string id;
  std::string type;  ///< frame, map, objects, grid, reset, resync, deleted
  json data;
};

/// "frame": a frame was fused.
struct FrameEvent {
  struct Detection {
    std::string class_name;
    float score = 0.0f;
    Eigen::Vector3f centroid = Eigen::Vector3f::Zero();  ///< map frame
    Aabb box;                                            ///< map frame
  };
  std::uint32_t sequence = 0;
  double stamp_s = 0.0;
  std::optional<Eigen::Isometry3d> robot_pose;
  Eigen::Isometry3d T_map_sensor = Eigen::Isometry3d::Identity();
  std::vector<Detection> detections;  ///< the kept ones
  std::uint64_t cells = 0;
  std::uint32_t objects = 0;
};
json toJson(const FrameEvent& e);
Status fromJson(const json& j, FrameEvent& out);

/// "map": the cells a change touched, as the viewer draws them. Without listeners the server
/// sends only the sequence with omitted = true.
struct MapEvent {
  struct Cell {
    std::int32_t x = 0, y = 0, z = 0;  ///< cell key
    std::string class_name;
    float p = 0.0f;  ///< its most likely class's probability
  };
  std::uint32_t sequence = 0;
  bool omitted = false;
  double voxel_m = 0.0;
  std::vector<Cell> set;  ///< at or above the export threshold
  std::vector<Eigen::Vector3i> removed;
};
json toJson(const MapEvent& e);
Status fromJson(const json& j, MapEvent& out);

/// "objects": the object list after a change.
struct ObjectsEvent {
  std::uint32_t sequence = 0;
  std::vector<Object> objects;
};
json toJson(const ObjectsEvent& e);
Status fromJson(const json& j, ObjectsEvent& out);

/// "reset" (the map was replaced), "resync" (events were missed) and "deleted".
struct NoticeEvent {
  std::string reason;                  ///< reset and resync
  std::optional<std::uint64_t> cells;  ///< reset: cells of the new map
  std::string session;                 ///< deleted: the session's id
};
json toJson(const NoticeEvent& e);
Status fromJson(const json& j, NoticeEvent& out);

}  // namespace semmap::proto
