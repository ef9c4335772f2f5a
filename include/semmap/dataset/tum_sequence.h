#pragma once
// Recorded sequences in the TUM RGB-D layout that the cabinet data uses (its index is
// recording/tum_layout.h), decoded as the segmentation stage takes them: organized clouds and
// instance masks, for the evaluations and the library-level tests.

#include <cstdint>
#include <string>
#include <vector>

#include "semmap/core/result.h"
#include "semmap/recording/recording.h"
#include "semmap/recording/tum_layout.h"
#include "semmap/segmentation/frame.h"

namespace semmap::dataset {

using recording::BoxDetection;
using recording::GtBox;
using recording::readFile;
using recording::readFrameBoxes;
using recording::SequenceFrame;

/// A sequence's index with its instance list parsed.
struct Sequence : recording::TumLayout {
  std::vector<InstanceInfo> instances;  ///< instances_json, parsed
};

/// Opens the sequence in `dir`, with masks from `masks_dir` (default dir/masks).
Result<Sequence> openSequence(const std::string& dir, const std::string& masks_dir = "");

/// The images of one frame, decoded.
struct LoadedFrame {
  OrganizedCloud cloud;
  InstanceMask mask;
  std::vector<std::uint32_t> gt_ids;  ///< empty without gt_ids/
};

/// Reads and decodes frame `i` of `sequence`.
Result<LoadedFrame> loadFrame(const Sequence& sequence, std::size_t i);

/// Box-only instances (ids first_id, first_id + 1, ...; class `class_name`) of `boxes` as the
/// frame's mask: the ids stay 0, each instance holds its box (clipped to the image).
InstanceMask boxInstances(const std::vector<BoxDetection>& boxes, const std::string& class_name,
                          std::uint32_t first_id, int width, int height);

}  // namespace semmap::dataset
