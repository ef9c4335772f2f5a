#pragma once
// One RGB-D frame and its 2D instance segmentation, as the segmentation stage consumes them.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "semmap/core/types.h"

namespace semmap {

/// A registered (organized) point cloud in the camera's optical frame: point i belongs to
/// pixel (i % width, i / width). Pixels without depth hold NaN coordinates.
struct OrganizedCloud {
  int width = 0;
  int height = 0;
  std::vector<Eigen::Vector3f> points_C;  ///< metres, optical frame; NaN where no depth
  std::vector<Rgb> colours;               ///< empty or one per point

  std::size_t size() const { return points_C.size(); }
  bool validAt(std::size_t i) const { return std::isfinite(points_C[i].z()); }
};

/// Pixel box [u_min, u_max] x [v_min, v_max], inclusive.
struct PixelBox {
  int u_min = 0;
  int v_min = 0;
  int u_max = -1;
  int v_max = -1;
  bool empty() const { return u_max < u_min || v_max < v_min; }
};

/// One instance reported by the 2D segmenter.
struct InstanceInfo {
  std::uint32_t id = 0;    ///< value of the instance in the id mask (> 0)
  std::string class_name;  ///< normalized class name
  float score = 1.0f;      ///< detector confidence in [0, 1]
  /// Set for a box-only instance (a box detector's output, no mask): its pixels are the whole
  /// box, in image pixels, and the id mask never holds its id.
  std::optional<PixelBox> box = std::nullopt;
};

/// Per-pixel instance ids (0 = no instance) with the list of instances present.
struct InstanceMask {
  int width = 0;
  int height = 0;
  std::vector<std::uint32_t> ids;  ///< row-major, width * height values
  std::vector<InstanceInfo> instances;
};

/// The pixels of one instance, as the 3D segmentation methods take them.
struct Detection2D {
  InstanceInfo instance;
  std::vector<std::int32_t> pixels;  ///< row-major pixel indices of the mask, ascending
  PixelBox box;                      ///< bounding box of the mask's pixels
  /// The instance came as a box without a mask: `pixels` are every pixel of the box, so the
  /// 3D segmentation must tell the object from the background inside it.
  bool box_only = false;
};

/// Splits an instance mask into one Detection2D per listed instance, in list order. Instances
/// without any pixel yield a detection with no pixels; box-only instances get the pixels of
/// their box (clipped to the image).
std::vector<Detection2D> splitDetections(const InstanceMask& mask);

}  // namespace semmap
