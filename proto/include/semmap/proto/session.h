#pragma once
// Sessions on the wire: the specification a client sends to create one (SessionSpecRequest in
// proto/openapi.yaml), the summaries of GET /v1/sessions and the details of GET
// /v1/sessions/{id}.
//
// The specification's parameters are optional here: a field the client leaves out takes the
// server's default, and the server answers with every field set. What each parameter means,
// its range and its default are the server's (and the OpenAPI document's) business, so this
// leaf knows none of the mapping library's types.

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "semmap/proto/json.h"
#include "semmap/proto/language.h"

namespace semmap::proto {

struct SegmentationSpec {
  std::optional<std::string> method;  ///< direct, erosion, expansion, expansion-reference
  std::optional<double> voxel_m;
  std::optional<int> erosion_kernel_px;
  std::optional<std::string> floor;  ///< frame_tree, ransac or off
  std::optional<double> floor_distance_m;
  std::optional<int> contact_voxels;
  std::optional<int> min_points_per_voxel;
  std::optional<std::string> seed;  ///< largest_component or centre_pixel
};

struct FusionSpec {
  std::optional<double> k;
  std::optional<int> samples;
  std::optional<double> min_probability;
  std::optional<double> core_probability;
  std::optional<double> prune_below;
  std::optional<double> surface_band_m;
  std::optional<double> max_view_depth_m;
  std::optional<bool> decay;
  std::optional<int> min_object_voxels;
  std::optional<std::string> noise_model;  ///< full or diagonal
  std::optional<std::string> noise_at;     ///< robot_pose or odom
  std::optional<std::uint64_t> seed;
};

/// The names of the frame tree's frames.
struct FrameNamesSpec {
  std::optional<std::string> map, odom, base_footprint, base_link, sensor;
};

struct NavigationSpec {
  std::optional<double> robot_radius_m;
  std::optional<double> standoff_m;
  std::optional<bool> unknown_is_free;
};

struct SessionSpec {
  std::string name;               ///< 1 to 128 characters, no control characters
  std::optional<double> voxel_m;  ///< the map's cell edge
  SegmentationSpec segmentation;
  FusionSpec fusion;
  FrameNamesSpec frames;
  std::vector<std::pair<std::string, Rgb>> classes;  ///< configured class colours, in order
  NavigationSpec navigation;
  bool keep_raw_frames = false;  ///< store the posted parts of every frame with the frame log
  /// The server's 2D segmenter (a name from its configuration) that segments frames posted
  /// without instances; empty for none.
  std::string segmenter_2d;
};

/// Parses a specification; unknown fields, wrong types and unknown names of a choice (floor,
/// seed, noise model) are errors that name the field.
Status fromJson(const json& j, SessionSpec& out);
/// Every field that is set, and no other.
json toJson(const SessionSpec& spec);

/// A session in the list of GET /v1/sessions.
struct SessionSummary {
  std::string id;
  std::string name;
  double created_s = 0.0;  ///< Unix time
  std::uint32_t frames = 0;
  std::uint64_t cells = 0;
  std::uint32_t objects = 0;
  double last_stamp_s = 0.0;  ///< stamp of the last frame fused, 0 before the first
  /// Only from a replica of a fleet: the replica holding the session.
  std::optional<std::string> owner;
};

/// A class of the session's legend: cells whose most likely class it is, and objects.
struct ClassCount {
  std::string name;
  std::string colour;  ///< "#rrggbb"
  std::uint64_t voxels = 0;
  std::uint32_t objects = 0;
};

/// GET /v1/sessions/{id} (also the answer of creating one).
struct SessionDetails : SessionSummary {
  SessionSpec spec;  ///< every field set
  bool grid = false;
  std::optional<Eigen::Isometry3d> robot_pose;  ///< base_footprint in the map
  std::vector<ClassCount> classes;
  std::vector<Region> regions;  ///< PUT .../regions
  /// Set on the answer of POST .../replay: the session replayed and its frames fused.
  std::optional<std::string> replayed_from;
  std::optional<std::uint32_t> replayed_frames;
};

json toJson(const SessionSummary& s);
Status fromJson(const json& j, SessionSummary& out);
json toJson(const SessionDetails& d);
Status fromJson(const json& j, SessionDetails& out);

struct SessionList {
  std::vector<SessionSummary> sessions;
};
json toJson(const SessionList& l);
Status fromJson(const json& j, SessionList& out);

/// PUT and GET /v1/sessions/{id}/transforms.
struct Transforms {
  std::vector<FrameEdge> transforms;
};
json toJson(const Transforms& t);
/// At most 64 edges, each checked by parseEdge.
Status fromJson(const json& j, Transforms& out);

}  // namespace semmap::proto
