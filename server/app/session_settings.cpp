#include "session_settings.h"

namespace semmap::server {

namespace {

template <typename T, typename U>
void take(const std::optional<T>& from, U& to) {
  if (from) to = static_cast<U>(*from);
}

}  // namespace

Result<SessionSettings> settingsOf(const proto::SessionSpec& spec) {
  SessionSettings s;
  s.name = spec.name;
  SessionConfig& c = s.config;
  take(spec.voxel_m, c.fusion.voxel_m);
  const proto::SegmentationSpec& g = spec.segmentation;
  SegmenterOptions& o = c.segmenter;
  take(g.method, c.method);
  take(g.voxel_m, o.voxel_m);
  take(g.erosion_kernel_px, o.erosion.kernel_px);
  take(g.floor_distance_m, o.support_plane.distance_m);
  take(g.contact_voxels, o.expansion.contact_voxels);
  take(g.min_points_per_voxel, o.expansion.min_points_per_voxel);
  if (g.floor) {
    // The wire form accepts only these three names.
    o.support_plane.mode = *g.floor == "frame_tree" ? SupportPlaneOptions::Mode::kGiven
                           : *g.floor == "ransac"   ? SupportPlaneOptions::Mode::kRansac
                                                    : SupportPlaneOptions::Mode::kOff;
  }
  if (g.seed) {
    o.expansion.seed = *g.seed == "largest_component" ? ExpansionOptions::Seed::kLargestComponent
                                                      : ExpansionOptions::Seed::kCentrePixel;
  }
  const proto::FusionSpec& u = spec.fusion;
  FusionOptions& f = c.fusion;
  take(u.k, f.k);
  take(u.samples, c.samples);
  take(u.min_probability, f.min_probability);
  take(u.core_probability, f.core_probability);
  take(u.prune_below, f.prune_below);
  take(u.surface_band_m, f.surface_band_m);
  take(u.max_view_depth_m, f.max_view_depth_m);
  take(u.decay, f.decay);
  take(u.min_object_voxels, f.min_object_voxels);
  take(u.seed, c.seed);
  if (u.noise_model) {
    c.noise_model = *u.noise_model == "full" ? NoiseModel::kFull : NoiseModel::kDiagonal;
  }
  if (u.noise_at)
    c.noise_at = *u.noise_at == "robot_pose" ? NoiseAt::kRobotPose : NoiseAt::kOdomFrame;
  take(spec.frames.map, c.frames.map);
  take(spec.frames.odom, c.frames.odom);
  take(spec.frames.base_footprint, c.frames.base_footprint);
  take(spec.frames.base_link, c.frames.base_link);
  take(spec.frames.sensor, c.frames.sensor);
  take(spec.navigation.robot_radius_m, s.nav.robot_radius_m);
  take(spec.navigation.standoff_m, s.nav.standoff_m);
  take(spec.navigation.unknown_is_free, s.nav.unknown_is_free);
  if (Status st = validate(s.nav); !st.ok()) {
    return makeError(ErrorCode::kInvalidArgument, "navigation: " + st.error().message);
  }
  if (Status st = validate(c); !st.ok()) return st.error();
  s.colours = spec.classes;
  s.keep_raw_frames = spec.keep_raw_frames;
  s.segmenter_2d = spec.segmenter_2d;
  return s;
}

proto::SessionSpec specOf(const SessionSettings& s) {
  const SessionConfig& c = s.config;
  const SegmenterOptions& o = c.segmenter;
  const FusionOptions& f = c.fusion;
  proto::SessionSpec spec;
  spec.name = s.name;
  spec.voxel_m = f.voxel_m;
  spec.segmentation = {c.method,
                       o.voxel_m,
                       o.erosion.kernel_px,
                       o.support_plane.mode == SupportPlaneOptions::Mode::kGiven    ? "frame_tree"
                       : o.support_plane.mode == SupportPlaneOptions::Mode::kRansac ? "ransac"
                                                                                    : "off",
                       o.support_plane.distance_m,
                       o.expansion.contact_voxels,
                       o.expansion.min_points_per_voxel,
                       o.expansion.seed == ExpansionOptions::Seed::kLargestComponent
                           ? "largest_component"
                           : "centre_pixel"};
  spec.fusion = {f.k,
                 c.samples,
                 f.min_probability,
                 f.core_probability,
                 f.prune_below,
                 f.surface_band_m,
                 f.max_view_depth_m,
                 f.decay,
                 f.min_object_voxels,
                 std::string(c.noise_model == NoiseModel::kFull ? "full" : "diagonal"),
                 std::string(c.noise_at == NoiseAt::kRobotPose ? "robot_pose" : "odom"),
                 c.seed};
  spec.frames = {c.frames.map, c.frames.odom, c.frames.base_footprint, c.frames.base_link,
                 c.frames.sensor};
  spec.classes = s.colours;
  spec.navigation = {s.nav.robot_radius_m, s.nav.standoff_m, s.nav.unknown_is_free};
  spec.keep_raw_frames = s.keep_raw_frames;
  spec.segmenter_2d = s.segmenter_2d;
  return spec;
}

ClassRegistry registryOf(const SessionSettings& settings) {
  ClassRegistry r;
  for (const auto& [name, colour] : settings.colours) {
    // The names were checked non-empty when the spec was parsed; setColour fails only on empty.
    (void)r.setColour(name, colour);
  }
  return r;
}

}  // namespace semmap::server
