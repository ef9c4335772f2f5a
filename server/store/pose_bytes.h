#pragma once
// The stores' own encoding of a pose, the same in every backend. Internal to server/store.

#include <cstring>
#include <string>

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

}  // namespace semmap::server::store
