#include "semmap/dataset/frame_message.h"

#include "semmap/geometry/frame_tree.h"

namespace semmap::dataset {

Result<FrameMessage> frameMessage(const Sequence& sequence, std::size_t i,
                                  const DeclaredNoise& noise, double frame_period_s) {
  auto frame =
      recording::recordedFrame(sequence, i, frame_period_s * static_cast<double>(i), FrameNames{});
  if (!frame) return frame.error();
  return recording::frameMessage(*frame, noise);
}

}  // namespace semmap::dataset
