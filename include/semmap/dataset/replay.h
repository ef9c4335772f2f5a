#pragma once
// Recordings (recording/recording.h) fed to a MappingSession in-process: each frame decoded
// as the server decodes a posted one, for the evaluations and the library-level tests.

#include <cstddef>
#include <string>

#include "semmap/core/result.h"
#include "semmap/mapping/session.h"
#include "semmap/recording/recording.h"

namespace semmap::dataset {

/// The frame decoded as MappingSession::ingest takes it (sensor-frame cloud, mask, edges).
Result<FrameInput> frameInput(const recording::RecordedFrame& frame,
                              const recording::DeclaredNoise& noise = {});

/// What replayRecording() did.
struct ReplaySummary {
  recording::RecordingFormat format = recording::RecordingFormat::kTum;
  std::size_t ingested = 0;
  std::size_t skipped_no_pose = 0;
  std::size_t skipped_no_depth = 0;
  std::size_t skipped_every = 0;
};

/// Opens the recording at `path`, checks it, and ingests every frame into `session` in order
/// (the library-level `semmap replay`); the session's frame names must be info().frame_names.
Result<ReplaySummary> replayRecording(const std::string& path,
                                      const recording::RecordingOptions& options,
                                      MappingSession& session,
                                      const recording::DeclaredNoise& noise = {});

}  // namespace semmap::dataset
