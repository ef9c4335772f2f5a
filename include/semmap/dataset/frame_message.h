#pragma once
// A recorded frame as the API takes it: the parts of POST /v1/sessions/{id}/frames (see
// proto/openapi.yaml), built from a sequence in the TUM layout. The images are sent as they are
// on disk; the ground-truth camera pose becomes the transforms map -> base_footprint ->
// camera_optical_frame (splitCameraPose).

#include <cstddef>
#include <string>

#include "semmap/core/result.h"
#include "semmap/dataset/tum_sequence.h"

namespace semmap::dataset {

struct FrameMessage {
  std::string meta;  ///< JSON
  std::string colour;
  std::string depth;
  std::string masks;  ///< empty when the frame has no mask
};

/// Pose uncertainty declared with every frame: a diagonal covariance.
struct DeclaredNoise {
  double sigma_m = 0.0;
  double sigma_rad = 0.0;
};

/// Frame i of the sequence; its stamp is frame_period_s * i. Fails when the frame has no
/// ground-truth pose or a file cannot be read.
Result<FrameMessage> frameMessage(const Sequence& sequence, std::size_t i,
                                  const DeclaredNoise& noise = {}, double frame_period_s = 1.0);

}  // namespace semmap::dataset
