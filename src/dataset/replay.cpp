#include "semmap/dataset/replay.h"

#include "semmap/segmentation/decode.h"

namespace semmap::dataset {

Result<FrameInput> frameInput(const recording::RecordedFrame& frame,
                              const recording::DeclaredNoise& noise) {
  auto fail = [&](const Error& e) { return makeError(e.code, frame.source + ": " + e.message); };
  auto colour = decodeColourImage(frame.colour);
  if (!colour) return fail(colour.error());
  auto depth = decodeDepthImage(frame.depth, frame.depth_scale);
  if (!depth) return fail(depth.error());
  const PinholeIntrinsics& K = frame.intrinsics;
  auto cloud = makeOrganizedCloud(*depth, &*colour, K);
  if (!cloud) return fail(cloud.error());
  auto mask = decodeFrameInstances(frame.instances_json, frame.masks, K.width, K.height);
  if (!mask) return fail(mask.error());
  FrameInput in;
  in.stamp = frame.stamp_s;
  in.cloud = std::move(*cloud);
  in.intrinsics = K;
  in.transforms = frame.transforms;
  for (FrameEdge& e : in.transforms) e.is_static = false;
  in.covariance = recording::declaredCovariance(noise);
  in.mask = std::move(*mask);
  return in;
}

Result<ReplaySummary> replayRecording(const std::string& path,
                                      const recording::RecordingOptions& options,
                                      MappingSession& session,
                                      const recording::DeclaredNoise& noise) {
  auto rec = recording::openRecording(path, options);
  if (!rec) return rec.error();
  const recording::RecordingInfo& info = (*rec)->info();
  ReplaySummary summary;
  summary.format = info.format;
  summary.skipped_no_pose = info.skipped_no_pose;
  summary.skipped_no_depth = info.skipped_no_depth;
  summary.skipped_every = info.skipped_every;
  for (;;) {
    auto frame = (*rec)->next();
    if (!frame) return frame.error();
    if (!*frame) break;
    auto input = frameInput(**frame, noise);
    if (!input) return input.error();
    auto result = session.ingest(*input);
    if (!result) {
      return makeError(result.error().code, (*frame)->source + ": " + result.error().message);
    }
    ++summary.ingested;
  }
  return summary;
}

}  // namespace semmap::dataset
