#pragma once
// Frame i of a sequence in the TUM layout as the parts of POST /v1/sessions/{id}/frames (see
// proto/openapi.yaml): the images as they are on disk, the ground-truth camera pose as the
// transforms map -> base_footprint -> camera_optical_frame (splitCameraPose).

#include <cstddef>

#include "semmap/core/result.h"
#include "semmap/dataset/tum_sequence.h"
#include "semmap/recording/recording.h"

namespace semmap::dataset {

using recording::DeclaredNoise;
using recording::FrameMessage;

/// Frame i of the sequence; its stamp is frame_period_s * i. Fails when the frame has no
/// ground-truth pose or a file cannot be read.
Result<FrameMessage> frameMessage(const Sequence& sequence, std::size_t i,
                                  const DeclaredNoise& noise = {}, double frame_period_s = 1.0);

}  // namespace semmap::dataset
