#pragma once
// What the geometry tests share.

#include <string>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

namespace semmap::test {

/// Expects two transforms to agree entry by entry within `tol`.
inline void expectNear(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, double tol = 1e-12) {
  EXPECT_LE((a.matrix() - b.matrix()).cwiseAbs().maxCoeff(), tol) << "a =\n"
                                                                  << a.matrix() << "\nb =\n"
                                                                  << b.matrix();
}

/// Whether `text` (an error message) contains `part`.
inline bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

}  // namespace semmap::test
