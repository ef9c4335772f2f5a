#include "semmap/dataset/frame_message.h"

#include <nlohmann/json.hpp>

#include "semmap/core/image_size.h"
#include "semmap/geometry/frame_tree.h"
#include "semmap/geometry/transform.h"

namespace semmap::dataset {

namespace {

using nlohmann::json;

json edge(const std::string& parent, const std::string& child, const Eigen::Isometry3d& T) {
  const Eigen::Quaterniond q(T.rotation());
  const Eigen::Vector3d t = T.translation();
  return {{"parent", parent},
          {"child", child},
          {"translation", {t.x(), t.y(), t.z()}},
          {"rotation", {q.x(), q.y(), q.z(), q.w()}}};
}

}  // namespace

Result<FrameMessage> frameMessage(const Sequence& sequence, std::size_t i,
                                  const DeclaredNoise& noise, double frame_period_s) {
  if (i >= sequence.frames.size()) {
    return makeError(ErrorCode::kOutOfRange, "the sequence has " +
                                                 std::to_string(sequence.frames.size()) +
                                                 " frames, not " + std::to_string(i + 1));
  }
  const SequenceFrame& f = sequence.frames[i];
  if (!f.T_world_camera) {
    return makeError(ErrorCode::kNotFound,
                     "frame " + std::to_string(f.index) + " has no ground-truth pose");
  }
  FrameMessage m;
  auto depth = readFile(f.depth_path);
  if (!depth.ok()) return depth.error();
  m.depth = std::move(*depth);
  auto colour = readFile(f.colour_path);
  if (!colour.ok()) return colour.error();
  m.colour = std::move(*colour);
  json instances = json::array();
  if (!f.mask_path.empty()) {
    auto masks = readFile(f.mask_path);
    if (!masks.ok()) return masks.error();
    m.masks = std::move(*masks);
    for (const InstanceInfo& inst : sequence.instances) {
      instances.push_back({{"id", inst.id}, {"class", inst.class_name}, {"score", inst.score}});
    }
  }
  const FrameNames names;
  const auto [T_map_base, T_base_sensor] = splitCameraPose(*f.T_world_camera);
  json cov = json::array();
  for (int r = 0; r < 6; ++r) {
    for (int c = 0; c < 6; ++c) {
      const double s = r < 3 ? noise.sigma_m : noise.sigma_rad;
      cov.push_back(r == c ? s * s : 0.0);
    }
  }
  PinholeIntrinsics K = sequence.intrinsics;
  if (K.width == 0 || K.height == 0) {
    // The sequence's file does not say; the depth image does.
    std::uint64_t w = 0;
    std::uint64_t h = 0;
    if (!peekImageSize(m.depth, w, h)) {
      return makeError(ErrorCode::kInvalidArgument, f.depth_path + " is not a PNG or PNM image");
    }
    K.width = static_cast<int>(w);
    K.height = static_cast<int>(h);
  }
  json meta = {{"stamp", frame_period_s * static_cast<double>(i)},
               {"intrinsics",
                {{"width", K.width},
                 {"height", K.height},
                 {"fx", K.fx},
                 {"fy", K.fy},
                 {"cx", K.cx},
                 {"cy", K.cy}}},
               {"depth_scale", sequence.depth_scale},
               {"transforms",
                {edge(names.map, names.base_footprint, T_map_base),
                 edge(names.base_footprint, names.sensor, T_base_sensor)}},
               {"covariance", cov},
               {"instances", instances}};
  m.meta = meta.dump();
  return m;
}

}  // namespace semmap::dataset
