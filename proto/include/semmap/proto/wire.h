#pragma once
// The JSON forms of the API (proto/openapi.yaml): session specifications, transforms, objects,
// frame results. The server writes what it reads, so a spec or an object read back from the
// store or a response is exactly the one written.

#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "semmap/core/result.h"
#include "semmap/geometry/frame_tree.h"
#include "semmap/mapping/objects.h"
#include "semmap/mapping/session.h"
#include "semmap/nav/planner.h"

namespace semmap::proto {

using nlohmann::json;

/// The parts of POST .../frames (FrameMeta in proto/openapi.yaml): meta is JSON; colour and
/// depth (or cloud) are image bytes as on disk; masks is an instance-id PNG or empty.
struct FrameParts {
  std::string meta;
  std::string colour;
  std::string depth;
  std::string cloud;
  std::string masks;
};

/// What a client asks for when it creates a session.
struct SessionSpec {
  std::string name;
  SessionConfig config;
  std::vector<std::pair<std::string, Rgb>> colours;  ///< configured class colours
  NavOptions nav;
  bool keep_raw_frames = false;  ///< store the posted parts of every frame with the frame log
  /// The server's 2D segmenter (a name from its configuration) that segments frames posted
  /// without instances; empty for none.
  std::string segmenter_2d;
};

/// Parses a session specification; missing fields take their defaults, unknown ones are errors.
Result<SessionSpec> parseSessionSpec(const json& j);
/// The full specification, every default written out.
json toJson(const SessionSpec& spec);
/// The session's class registry: the defaults with the spec's colours.
ClassRegistry registryOf(const SessionSpec& spec);

/// {"translation": [x, y, z], "rotation": [x, y, z, w]}; fails on NaN, a zero quaternion, or
/// missing fields (the quaternion is normalized when its norm is within 1e-3 of 1).
Result<Eigen::Isometry3d> parseTransform(const json& j, const std::string& where);
json toJson(const Eigen::Isometry3d& T);
/// The 3 x 4 matrix, row-major: how the store keeps poses, so that they come back bit for bit.
json matrixJson(const Eigen::Isometry3d& T);
Result<Eigen::Isometry3d> parseMatrix(const json& j);
/// {"parent", "child", "translation", "rotation"}.
Result<FrameEdge> parseEdge(const json& j, const std::string& where);
json toJson(const FrameEdge& e);

json toJson(const Eigen::Vector3f& v);
json toJson(const Aabb& box);
json toJson(const SemanticObject& o);
Result<SemanticObject> parseObject(const json& j);
json toJson(const DetectionResult& d);
json toJson(const FrameResult& r);

/// Parses JSON from a request, refusing nesting deeper than 64 levels (copies and dumps of
/// deeper values recurse and could exhaust a thread's stack). Discarded on any error.
json parseRequestJson(std::string_view text);
/// dump() that never throws: invalid UTF-8 from a request (a path, a query parameter) is
/// replaced, so that an error message quoting it can always be sent.
std::string dumpSafe(const json& j);
/// A class name from a request: normalized, 1 to 64 characters of valid UTF-8.
Result<std::string> checkClassName(const std::string& name, const std::string& where);

/// {"width", "height", "fx", "fy", "cx", "cy"}; `where` names the field in messages.
Result<PinholeIntrinsics> parseIntrinsics(const json& j, const std::string& where);

/// "x,y,z" (a query parameter) as a point.
Result<Eigen::Vector3f> parsePoint(const std::string& text, const std::string& name);
/// "minx,miny,minz,maxx,maxy,maxz" as a box.
Result<Aabb> parseBox(const std::string& text, const std::string& name);

}  // namespace semmap::proto
