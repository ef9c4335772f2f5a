#pragma once
// Factories of the segmentation methods, private to the segmentation module.

#include <memory>

#include "semmap/segmentation/segmenter.h"

namespace semmap {

std::unique_ptr<Segmenter> makeErosionSegmenter(const SegmenterOptions& options);
std::unique_ptr<Segmenter> makeExpansionReferenceSegmenter(const SegmenterOptions& options);
std::unique_ptr<Segmenter> makeExpansionSegmenter(const SegmenterOptions& options);

/// Appends the pixels that `filter` allows, with their points, to `out`.
void keepPixels(const OrganizedCloud& cloud, const std::vector<std::int32_t>& pixels,
                const PointFilter& filter, Detection3D& out);

}  // namespace semmap
