#pragma once
// What the frame pipeline's files share (frames.cpp, relocalize.cpp): one frame on its way
// through the stages, and the pipeline's small helpers. Internal to server/app.

#include <atomic>
#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "frame_decoder.h"
#include "semmap/localization/localize.h"
#include "semmap/proto/event.h"
#include "service.h"
#include "session.h"

namespace semmap::server {

namespace pipeline {

using Clock = std::chrono::steady_clock;

inline double msSince(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

/// Decrements a counter on scope exit.
struct InFlight {
  std::atomic<int>& n;
  ~InFlight() { --n; }
};

/// The edges of the pose the robot believes (from the map or odom frame): what localization
/// seeks, so neither it nor a frame fused at its answer uses them. The mounting stays.
void dropBeliefEdges(std::vector<FrameEdge>& edges, const FrameNames& names);

/// The event of a localization from `source` ("frame" or "localize"): its answer, or why it was
/// refused.
proto::LocalizedEvent localizedEvent(const std::string& source, double stamp_s,
                                     const LocalizeAnswer* a, const std::string& refused);

}  // namespace pipeline

/// One frame on its way through the stages.
struct Service::FrameJob {
  Session& session;
  const proto::FrameParts& parts;
  pipeline::Clock::time_point start = pipeline::Clock::now();
  std::unique_ptr<Turn> turn;
  DecodedFrame decoded;
  std::optional<ImageSegmentation> segmented_2d;
  FrameResult result;
  SemanticMap::Touched touched;
  proto::FrameAnswer answer;
  /// "pose": "localize": the localization the frame is fused at.
  std::optional<LocalizeAnswer> localization;
};

}  // namespace semmap::server
