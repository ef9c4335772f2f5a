#include <cmath>

#include "semmap/recording/tum_layout.h"

namespace semmap::recording {

bool GtBox::contains(const Eigen::Vector3d& p_W, double margin_m) const {
  const Eigen::Vector3d d = p_W - centre_W;
  const double c = std::cos(yaw_rad);
  const double s = std::sin(yaw_rad);
  // Rotate into the box's frame: the inverse of a rotation by yaw about z.
  const Eigen::Vector3d q(c * d.x() + s * d.y(), -s * d.x() + c * d.y(), d.z());
  return std::fabs(q.x()) <= half_extents_m.x() + margin_m &&
         std::fabs(q.y()) <= half_extents_m.y() + margin_m &&
         std::fabs(q.z()) <= half_extents_m.z() + margin_m;
}

}  // namespace semmap::recording
