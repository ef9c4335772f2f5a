#include "semmap/geometry/camera.h"

#include <cmath>

namespace semmap {

Status PinholeIntrinsics::validate() const {
  if (width <= 0 || height <= 0) {
    return makeError(ErrorCode::kInvalidArgument, "intrinsics: width and height must be > 0");
  }
  if (!(std::isfinite(fx) && std::isfinite(fy) && fx > 0.0 && fy > 0.0)) {
    return makeError(ErrorCode::kInvalidArgument, "intrinsics: fx and fy must be finite and > 0");
  }
  if (!(std::isfinite(cx) && std::isfinite(cy))) {
    return makeError(ErrorCode::kInvalidArgument, "intrinsics: cx and cy must be finite");
  }
  return {};
}

}  // namespace semmap
