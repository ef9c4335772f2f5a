#pragma once
// 3D segmentation of 2D detections (paper section 3.1): cut each detection out of the organized
// cloud. Methods are selected by name through createSegmenter(); all share one options struct.

#include <cmath>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "semmap/core/class_registry.h"
#include "semmap/core/result.h"
#include "semmap/core/types.h"
#include "semmap/geometry/transform.h"
#include "semmap/segmentation/frame.h"

namespace semmap {

/// Default voxel edge kr (m): the paper's 2 cm.
inline constexpr double kDefaultVoxelM = 0.02;

/// The names createSegmenter() accepts.
inline constexpr const char* kSegmenterNames[] = {"direct", "erosion", "expansion-reference",
                                                  "expansion"};

/// `erosion`: the mask is eroded before its pixels are mapped to 3D.
struct ErosionOptions {
  int kernel_px = 9;  ///< side of the square structuring element, odd, in [3, 101]
};

/// `expansion`: growth through occupied voxels of edge voxel_m.
struct ExpansionOptions {
  /// Where the growth starts.
  enum class Seed {
    kLargestComponent,  ///< the 26-connected voxel component holding most of the mask's points
    kCentrePixel,       ///< the component of the box-centre pixel (the paper), else the largest
  };
  Seed seed = Seed::kLargestComponent;
  /// Which voxels exist and when one is occupied.
  enum class Lattice {
    kOrigin,  ///< the map's grid (cell (0,0,0) at the origin); occupied when it holds a point
    /// Algorithm 1 exactly: cells centred on the box-centre pixel's point, occupied when a point
    /// lies within kr/2 of the centre; kept points are those within kr/2. Needs kCentrePixel;
    /// the detection is dropped when that pixel has no depth. Gives expansion-reference's result.
    kPaper,
  };
  Lattice lattice = Lattice::kOrigin;
  /// A voxel conducts the growth only when it holds at least this many of the detection's
  /// points; 1 reproduces the paper. Larger values stop growth along isolated depth outliers.
  int min_points_per_voxel = 1;
  /// Voxels with points on the support plane join the object when within this many voxels of
  /// it (Chebyshev distance): the object's contact with the floor.
  int contact_voxels = 2;
};

/// Removal of the surface the objects stand on. `direct`, `erosion` and `expansion-reference`
/// drop the plane's points; `expansion` lets them stop the growth but keeps those in voxels that
/// touch the object, so the object's contact with the floor is not cut away.
struct SupportPlaneOptions {
  enum class Mode {
    kOff,     ///< keep every point
    kGiven,   ///< remove points near or below `plane_C`
    kRansac,  ///< find the plane by RANSAC in the frame, then as kGiven
  };
  Mode mode = Mode::kOff;
  Plane plane_C;  ///< kGiven: the plane in the camera frame, normal pointing up
  /// Points at most this far above the plane (or below it) belong to it. 5 mm is about the
  /// Kinect's depth noise at 1.5 m; with contact_voxels = 2 it keeps recall of the object's base
  /// at 0.99 on the cabinet data (see README).
  double distance_m = 0.005;
  /// kRansac: only planes whose normal is within max_tilt_deg of up_C are floor candidates.
  Eigen::Vector3d up_C = Eigen::Vector3d(0.0, -1.0, 0.0);
  double max_tilt_deg = 50.0;
  double ransac_inlier_m = 0.015;  ///< inlier band of the RANSAC fit
  int ransac_iterations = 300;
};

/// Options of every method; each method reads the parts it needs.
struct SegmenterOptions {
  double voxel_m = kDefaultVoxelM;  ///< kr, in [0.001, 1] m
  ErosionOptions erosion;
  ExpansionOptions expansion;
  SupportPlaneOptions support_plane;
};

/// Checks ranges of every field; the message names the offending field.
Status validate(const SegmenterOptions& options);

/// One detection in 3D, in the camera's optical frame.
struct Detection3D {
  InstanceInfo instance;
  Rgb colour;                             ///< the class colour
  std::vector<std::int32_t> pixels;       ///< kept pixel indices, ascending
  std::vector<Eigen::Vector3f> points_C;  ///< the kept points, same order as pixels
  Aabb box_C;                             ///< box of the kept points
  Eigen::Vector3f centroid_C = Eigen::Vector3f::Zero();
  std::vector<VoxelKey> voxels;  ///< occupied voxels of edge voxel_m, sorted
  std::string dropped_reason;    ///< why nothing was kept, when nothing was

  bool dropped() const { return !dropped_reason.empty(); }
};

/// All detections of one frame (O_t of the paper, before it is written as an octree).
struct FrameSegmentation {
  std::string method;
  double voxel_m = kDefaultVoxelM;
  std::optional<Plane> support_plane_C;  ///< the plane that was removed, if any
  std::vector<Detection3D> detections;
};

/// Tells which pixels a method may use: valid depth, and off the support plane when one is set.
class PointFilter {
 public:
  /// `max_range_m` bounds each coordinate: farther points count as having no depth. With
  /// `band_only`, only points within distance_m of the plane (on either side) are support;
  /// otherwise everything below the plane is too.
  PointFilter(const OrganizedCloud& cloud, std::optional<Plane> plane_C, double distance_m,
              double max_range_m, bool band_only = false);
  /// The pixel has depth and lies off the support plane.
  bool usable(std::int32_t pixel) const { return hasDepth(pixel) && !onSupport(pixel); }
  /// The pixel has a finite point within max_range_m on every axis.
  bool hasDepth(std::int32_t pixel) const {
    const Eigen::Vector3f& p = cloud_.points_C[static_cast<std::size_t>(pixel)];
    // NaN fails every comparison, so this also rejects pixels without depth.
    return std::fabs(p.x()) < max_range_m_ && std::fabs(p.y()) < max_range_m_ &&
           std::fabs(p.z()) < max_range_m_;
  }
  /// The pixel (with depth) lies within distance_m above the support plane, or below it.
  bool onSupport(std::int32_t pixel) const {
    if (!has_plane_) return false;
    const float h = normal_.dot(cloud_.points_C[static_cast<std::size_t>(pixel)]) + d_;
    return h <= distance_m_ && (!band_only_ || h >= -distance_m_);
  }

 private:
  const OrganizedCloud& cloud_;
  bool has_plane_ = false;
  bool band_only_ = false;
  Eigen::Vector3f normal_;
  float d_ = 0.0f;
  float distance_m_ = 0.0f;
  float max_range_m_ = 0.0f;
};

/// Farthest coordinate (m) a method uses at voxel edge voxel_m: 30 000 voxels (600 m at 2 cm),
/// inside both the packed voxel keys (2^20 voxels) and OctoMap's trees (2^15 voxels).
inline double maxRangeM(double voxel_m) { return 30000.0 * voxel_m; }

/// A 3D segmentation method.
class Segmenter {
 public:
  virtual ~Segmenter() = default;
  /// The name it was created by.
  virtual std::string_view name() const = 0;
  /// The options it runs with.
  virtual const SegmenterOptions& options() const = 0;
  /// Segments one detection; kept points are taken from those `filter` allows.
  virtual Detection3D segment(const OrganizedCloud& cloud, const Detection2D& detection,
                              const PointFilter& filter) const = 0;
};

/// Creates the method `name` (one of kSegmenterNames); fails on an unknown name or bad options.
Result<std::unique_ptr<Segmenter>> createSegmenter(std::string_view name,
                                                   const SegmenterOptions& options);

/// Segments every detection of a frame. The mask must match the cloud's size. The support plane
/// is found once for the frame (kRansac) or, for kGiven, is `support_plane_C` when given (the
/// floor of this frame, e.g. from its pose), else the options' plane_C.
Result<FrameSegmentation> segmentFrame(const Segmenter& segmenter, const OrganizedCloud& cloud,
                                       const InstanceMask& mask, const ClassRegistry& classes,
                                       const std::optional<Plane>& support_plane_C = std::nullopt);

/// Fits the support plane by RANSAC over the frame's points, keeping only planes whose normal is
/// within options.max_tilt_deg of options.up_C; the normal is returned pointing along up_C.
/// Fails when no such plane has enough inliers.
Result<Plane> fitSupportPlane(const OrganizedCloud& cloud, const SupportPlaneOptions& options);

/// Fills box, centroid and voxels of `detection` from its points.
void finishDetection(Detection3D& detection, double voxel_m);

}  // namespace semmap
