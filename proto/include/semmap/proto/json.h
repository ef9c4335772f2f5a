#pragma once
// JSON helpers every wire form uses: parsing request bodies with a depth bound, dumping without
// throwing, numbers in their shortest form, and the geometric values of the API (points, boxes,
// transforms, frame-tree edges, intrinsics) in one shape each.

#include <string>
#include <string_view>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "semmap/core/result.h"
#include "semmap/core/types.h"
#include "semmap/geometry/camera.h"
#include "semmap/geometry/frame_tree.h"

namespace semmap::proto {

using nlohmann::json;

/// Parses JSON from a request, refusing nesting deeper than 64 levels (copies and dumps of
/// deeper values recurse and could exhaust a thread's stack). Discarded on any error.
json parseRequestJson(std::string_view text);
/// dump() that never throws: invalid UTF-8 (from a path, a query parameter) is replaced, so
/// that an error message quoting it can always be sent.
std::string dumpSafe(const json& j);

/// A float as the shortest decimal that reads back as the same float (0.6, not
/// 0.5999999642372131), held as a double so that every JSON reader sees that decimal.
json number(float v);

/// [x, y, z], each in its shortest form.
json toJson(const Eigen::Vector3f& v);
/// {"min": [x, y, z], "max": [x, y, z]}.
json toJson(const Aabb& box);
/// {"translation": [x, y, z], "rotation": [x, y, z, w]}.
json toJson(const Eigen::Isometry3d& T);
/// {"parent", "child", "translation", "rotation"}.
json toJson(const FrameEdge& e);
/// {"width", "height", "fx", "fy", "cx", "cy"}.
json toJson(const PinholeIntrinsics& K);

/// [x, y, z] of finite numbers that fit a float; `where` names the field in messages.
Result<Eigen::Vector3f> parseVector3f(const json& j, const std::string& where);
/// {"min", "max"}, min not above max.
Result<Aabb> parseAabb(const json& j, const std::string& where);
/// Fails on NaN, a zero quaternion, or missing fields (the quaternion is normalized when its
/// norm is within 1e-3 of 1).
Result<Eigen::Isometry3d> parseTransform(const json& j, const std::string& where);
Result<FrameEdge> parseEdge(const json& j, const std::string& where);
Result<PinholeIntrinsics> parseIntrinsics(const json& j, const std::string& where);

/// "x,y,z" (a query parameter) as a point.
Result<Eigen::Vector3f> parsePoint(const std::string& text, const std::string& name);
/// "minx,miny,minz,maxx,maxy,maxz" as a box.
Result<Aabb> parseBox(const std::string& text, const std::string& name);
/// The query-parameter forms parsePoint and parseBox read, with every float's shortest digits.
std::string pointParam(const Eigen::Vector3f& p);
std::string boxParam(const Aabb& box);

/// A class name from a request, by the one name rule (core/names.h): normalized, 1 to 64 code
/// points of valid UTF-8 without control characters.
Result<std::string> checkClassName(const std::string& name, const std::string& where);

/// Runs parse(), turning nlohmann's access errors (a missing field, a wrong type) into
/// kInvalidArgument naming `what`: the way every fromJson below reads an answer.
template <typename F>
Status readingJson(const std::string& what, F&& parse) {
  try {
    return parse();
  } catch (const json::exception& e) {
    return makeError(ErrorCode::kInvalidArgument, what + ": " + e.what());
  }
}

}  // namespace semmap::proto
