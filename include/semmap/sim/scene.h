#pragma once
// Synthetic RGB-D scenes with exact ground truth: objects made of boxes and vertical cylinders
// standing on a floor (z = 0) inside a room of walls, in a world frame with z up (REP 103),
// rendered by ray casting through a pinhole camera. Also the degradations a 2D segmenter's
// masks suffer: dilation over the border, misregistration shift, holes.

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "semmap/geometry/camera.h"
#include "semmap/nav/occupancy_grid.h"
#include "semmap/segmentation/decode.h"

namespace semmap::sim {

/// A solid part of an object, in the object's frame (origin at the object's centre).
struct Part {
  enum class Shape { kBox, kCylinder };
  Shape shape = Shape::kBox;
  Eigen::Vector3d offset_m = Eigen::Vector3d::Zero();
  /// Box: half-extents along x, y, z. Cylinder (axis z): radius = x, half height = z.
  Eigen::Vector3d half_extents_m = Eigen::Vector3d::Constant(0.1);
};

/// One object instance of the scene.
struct SceneObject {
  std::uint32_t id = 0;  ///< instance id in masks and ground truth (1..255)
  std::string class_name;
  Eigen::Vector3d centre_W = Eigen::Vector3d::Zero();  ///< m, world frame
  double yaw_rad = 0.0;                                ///< about world z
  std::vector<Part> parts;
  Eigen::Vector3d half_extents_m = Eigen::Vector3d::Zero();  ///< bounding box, object frame
  Eigen::Vector3d box_centre_m = Eigen::Vector3d::Zero();    ///< its centre, object frame
};

/// A room: floor z = 0, walls at x = +-half_x_m and y = +-half_y_m.
struct Scene {
  double half_x_m = 3.0;
  double half_y_m = 3.0;
  std::vector<SceneObject> objects;
};

/// The built-in demo scene: ten objects of the paper's and COCO's classes (cups and bottles as
/// cylinders, an oven, a tv, a chair with a gap under its seat, a cabinet, a picture frame
/// whose middle is a hole), on a floor in front of walls.
Scene demoScene();

/// The scene of instances: objects of one class that touch or nearly touch, which grouping by
/// class alone would merge. Four chairs side by side in a touching row (ids 1-4), two bottles
/// 2 cm apart (5, 6), a dining table (7) with a cup on it (8), a tv against the far wall (9).
Scene instancesScene();

/// Recomputes each object's bounding half-extents from its parts.
void updateBounds(SceneObject& object);

/// How frames are rendered.
struct RenderOptions {
  PinholeIntrinsics intrinsics{640, 480, 535.4, 539.2, 320.1, 247.6};
  double max_depth_m = 8.0;         ///< farther surfaces read as no depth
  bool depth_noise = true;          ///< Kinect-like axial noise growing with the square of depth
  double flying_pixel_share = 0.3;  ///< share of depth-edge pixels given a mixed depth
  double depth_scale = 5000.0;      ///< depth PNG units per metre (quantization)
};

/// One rendered frame with its per-pixel ground truth.
struct RenderedFrame {
  ColourImage colour;
  DepthImage depth;                   ///< quantized to 1/depth_scale, NaN = no reading
  std::vector<std::uint32_t> gt_ids;  ///< object id per pixel, 0 = floor, walls, nothing
};

/// Renders the scene from camera pose T_world_camera (optical frame: x right, y down, z forward).
/// `noise_seed` makes the noise reproducible.
RenderedFrame renderFrame(const Scene& scene, const Eigen::Isometry3d& T_world_camera,
                          const RenderOptions& options, std::uint64_t noise_seed);

/// A camera pose at `eye_W` looking at `target_W`, with the image's up towards world +z.
Eigen::Isometry3d lookAt(const Eigen::Vector3d& eye_W, const Eigen::Vector3d& target_W);

/// `n` poses on a horizontal arc of `radius_m` around `centre_W` at `height_m`, from angle
/// `start_rad` to `end_rad` (about world z), all looking at `centre_W`.
std::vector<Eigen::Isometry3d> orbit(const Eigen::Vector3d& centre_W, double radius_m,
                                     double height_m, double start_rad, double end_rad, int n);

/// The demo's camera path: `n` poses on an arc 3 m from the middle of demoScene(), 1.3 m above
/// the floor, spanning one radian in front of the objects.
std::vector<Eigen::Isometry3d> demoTrajectory(int n);

/// The camera path of instancesScene(): `n` poses on an arc 3.2 m from its middle, 1.6 m above
/// the floor, spanning 1.2 radians in front of the objects.
std::vector<Eigen::Isometry3d> instancesTrajectory(int n);

/// How masks are degraded, in the order applied: shift, dilation, holes.
struct MaskDegradation {
  int shift_u_px = 0;  ///< misregistration, pixels to the right
  int shift_v_px = 0;  ///< misregistration, pixels down
  int dilate_px = 4;   ///< growth over the border into the background (other instances win)
  int holes = 0;       ///< discs cut out of each instance
  int hole_radius_px = 6;
};

/// Applies `degradation` to an instance-id image; `seed` places the holes.
std::vector<std::uint32_t> degradeMask(const std::vector<std::uint32_t>& ids, int width, int height,
                                       const MaskDegradation& degradation, std::uint64_t seed);

/// The scene's floor plan as a 2D occupancy grid: free floor inside the walls, the walls and
/// every object's footprint (its bounding box seen from above) occupied, a margin of one
/// resolution outside the walls.
OccupancyGrid floorPlan(const Scene& scene, double resolution_m = 0.05);

/// Writes a recorded sequence in the TUM layout of the cabinet data: raw_imgs/, depth_imgs/,
/// rgb.txt, depth.txt, TUM3.yaml, truth_cam_poses.txt, truth_objects.txt, masks/ (degraded
/// instance-id PNGs and masks.json), plus gt_ids/ (exact per-pixel ids), objects.json and the
/// floor plan as grid.yaml + grid.pgm (map_server's format).
Status writeSequence(const std::string& dir, const Scene& scene,
                     const std::vector<Eigen::Isometry3d>& T_world_camera,
                     const RenderOptions& render, const MaskDegradation& degradation,
                     std::uint64_t seed);

/// Writes a degraded copy of a mask folder (NNNN_mask.png + masks.json) into `out_dir`.
Status degradeMaskFolder(const std::string& in_dir, const std::string& out_dir,
                         const MaskDegradation& degradation, std::uint64_t seed);

}  // namespace semmap::sim
