#pragma once
// Reading answers: values that parse into the API's types, or throw, so that a fromJson reads
// a whole answer in one try block (`reading`) and any missing or malformed field becomes one
// kInvalidArgument error naming the answer.

#include <stdexcept>
#include <string>
#include <vector>

#include "semmap/proto/json.h"
#include "semmap/proto/query.h"

namespace semmap::proto::detail {

template <typename T>
T orThrow(Result<T> r) {
  if (!r.ok()) throw std::runtime_error(r.error().message);
  return std::move(*r);
}

inline Eigen::Isometry3d transformAt(const json& j, const char* what) {
  return orThrow(parseTransform(j, what));
}
inline Aabb boxAt(const json& j, const char* what) { return orThrow(parseAabb(j, what)); }
inline Eigen::Vector3f pointAt(const json& j, const char* what) {
  return orThrow(parseVector3f(j, what));
}

/// An object (query.cpp's reader, shared by the answers that hold objects).
Object objectAt(const json& j);

/// The items as a JSON array, each written by its toJson.
template <typename T>
json arrayOf(const std::vector<T>& items) {
  json list = json::array();
  for (const T& x : items) list.push_back(toJson(x));
  return list;
}

/// Reads every element of the array `list` into `out` (cleared first) with its fromJson; the
/// first failure stops.
template <typename T>
Status readEach(const json& list, std::vector<T>& out) {
  out.clear();
  for (const json& x : list) {
    if (Status st = fromJson(x, out.emplace_back()); !st.ok()) return st;
  }
  return {};
}

template <typename F>
Status reading(const std::string& what, F&& parse) {
  try {
    return readingJson(what, parse);
  } catch (const std::runtime_error& e) {
    return makeError(ErrorCode::kInvalidArgument, what + ": " + e.what());
  }
}

}  // namespace semmap::proto::detail
