#pragma once
// The stores' own encodings of a pose and of a region's polygon, the same in every backend.
// Internal to server/store.

#include <cstring>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "semmap/core/result.h"

namespace semmap::server::store {

// A pose as stored: the 3 x 4 matrix, row-major, as 12 native doubles, so that it comes back bit
// for bit.
inline std::string poseBytes(const Eigen::Isometry3d& T) {
  double m[12];
  for (int i = 0; i < 12; ++i) m[i] = T.matrix()(i / 4, i % 4);
  return std::string(reinterpret_cast<const char*>(m), sizeof m);
}

inline Result<Eigen::Isometry3d> poseOf(const std::string& bytes) {
  if (bytes.size() != 12 * sizeof(double)) {
    return makeError(ErrorCode::kIo, "a stored pose is corrupt");
  }
  double m[12];
  std::memcpy(m, bytes.data(), sizeof m);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 12; ++i) T.matrix()(i / 4, i % 4) = m[i];
  return T;
}

// A polygon as stored: x, y of each vertex in order, as native doubles.
inline std::string polygonBytes(const std::vector<Eigen::Vector2d>& polygon) {
  std::string out(polygon.size() * 2 * sizeof(double), '\0');
  for (std::size_t i = 0; i < polygon.size(); ++i) {
    const double xy[2] = {polygon[i].x(), polygon[i].y()};
    std::memcpy(out.data() + i * sizeof xy, xy, sizeof xy);
  }
  return out;
}

inline Result<std::vector<Eigen::Vector2d>> polygonOf(const std::string& bytes) {
  if (bytes.size() % (2 * sizeof(double)) != 0) {
    return makeError(ErrorCode::kIo, "a stored region is corrupt");
  }
  std::vector<Eigen::Vector2d> out(bytes.size() / (2 * sizeof(double)));
  for (std::size_t i = 0; i < out.size(); ++i) {
    double xy[2];
    std::memcpy(xy, bytes.data() + i * sizeof xy, sizeof xy);
    out[i] = Eigen::Vector2d(xy[0], xy[1]);
  }
  return out;
}

}  // namespace semmap::server::store
