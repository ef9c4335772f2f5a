#include "segment.h"

#include "frame_decoder.h"

#include <cmath>
#include <optional>

#include <nlohmann/json.hpp>

#include "semmap/proto/json.h"
#include "semmap/segmentation/decode.h"
#include "semmap/segmentation/segmenter.h"
#include "semmap/sim/scene.h"

namespace semmap::server {

using namespace proto;  // the API's JSON forms

using nlohmann::json;

namespace {

Error bad(const std::string& message) { return makeError(ErrorCode::kInvalidArgument, message); }

Result<PinholeIntrinsics> parseIntrinsicsPart(const std::string& text) {
  const json j = json::parse(text, nullptr, false);
  if (j.is_discarded()) return bad("intrinsics must be a JSON object");
  return parseIntrinsics(j, "intrinsics");
}

struct ParsedOptions {
  std::string method = "expansion";
  double depth_scale = 5000.0;
  SegmenterOptions segmenter;
};

Result<ParsedOptions> parseOptions(const std::string& text) {
  ParsedOptions o;
  if (text.empty()) return o;
  const json j = json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return bad("options must be a JSON object");
  if (j.contains("method")) {
    if (!j["method"].is_string()) return bad("options.method must be a string");
    o.method = j["method"].get<std::string>();
  }
  auto number = [&](const char* key, double& out) -> Status {
    if (!j.contains(key)) return {};
    if (!j[key].is_number()) return bad(std::string("options.") + key + " must be a number");
    out = j[key].get<double>();
    return {};
  };
  if (Status s = number("voxel_m", o.segmenter.voxel_m); !s) return s.error();
  if (Status s = number("depth_scale", o.depth_scale); !s) return s.error();
  if (j.contains("erosion_kernel_px")) {
    if (!j["erosion_kernel_px"].is_number_integer())
      return bad("options.erosion_kernel_px must be an integer");
    o.segmenter.erosion.kernel_px = j["erosion_kernel_px"].get<int>();
  }
  if (j.contains("floor")) {
    const json& f = j["floor"];
    if (f.is_string() && f.get<std::string>() == "ransac") {
      o.segmenter.support_plane.mode = SupportPlaneOptions::Mode::kRansac;
    } else if (f.is_object() && f.contains("normal") && f["normal"].is_array() &&
               f["normal"].size() == 3 && f.contains("d") && f["d"].is_number()) {
      o.segmenter.support_plane.mode = SupportPlaneOptions::Mode::kGiven;
      for (int i = 0; i < 3; ++i) {
        if (!f["normal"][i].is_number()) return bad("options.floor.normal must hold three numbers");
        o.segmenter.support_plane.plane_C.normal[i] = f["normal"][i].get<double>();
      }
      o.segmenter.support_plane.plane_C.d = f["d"].get<double>();
    } else {
      return bad(
          "options.floor must be \"ransac\" or {\"normal\": [x, y, z], \"d\": d} in the camera "
          "frame");
    }
  }
  return o;
}

}  // namespace

Result<proto::Segmentation> segment(const SegmentRequest& req, const FrameLimits& limits) {
  if (req.depth.empty()) return bad("the \"depth\" part is required");
  if (req.intrinsics.empty()) return bad("the \"intrinsics\" part is required");
  auto K = parseIntrinsicsPart(req.intrinsics);
  if (!K) return K.error();
  auto opts = parseOptions(req.options);
  if (!opts) return opts.error();
  auto segmenter = createSegmenter(opts->method, opts->segmenter);
  if (!segmenter) return segmenter.error();
  // The frame decoder of POST .../frames, with the server's limits.
  auto cloud = decodeCloud({req.colour, req.depth, "", req.mask}, *K, opts->depth_scale, limits);
  if (!cloud) return cloud.error();
  if (req.rle_instances.empty() && req.mask.empty()) {
    return bad("a \"mask\" with \"instances\", or \"rle_instances\", is required");
  }
  const std::string& list = req.rle_instances.empty() ? req.instances : req.rle_instances;
  const json instances = parseRequestJson(list.empty() ? "[]" : list);
  if (instances.is_discarded()) return bad("the instances are not valid JSON");
  auto mask = decodeInstances(instances, req.rle_instances.empty() ? req.mask : "", K->width,
                              K->height, limits);
  if (!mask) return mask.error();
  const ClassRegistry classes;
  auto frame = segmentFrame(**segmenter, *cloud, *mask, classes);
  if (!frame) return frame.error();
  return segmentationAnswer(*frame);
}

proto::Segmentation segmentationAnswer(const FrameSegmentation& frame) {
  proto::Segmentation out;
  out.method = frame.method;
  out.voxel_m = frame.voxel_m;
  out.frame_id = "camera optical frame (x right, y down, z forward)";
  for (const Detection3D& d : frame.detections) {
    proto::SegmentDetection w;
    w.id = d.instance.id;
    w.class_name = d.instance.class_name;
    w.score = d.instance.score;
    w.colour = toHexColour(d.colour);
    w.points = d.points_C.size();
    for (const VoxelKey& k : d.voxels) w.voxels.emplace_back(k.x, k.y, k.z);
    w.dropped = d.dropped() ? d.dropped_reason : std::string();
    w.centroid_C = d.centroid_C;
    w.box_C = d.box_C;
    out.detections.push_back(std::move(w));
  }
  if (frame.support_plane_C) {
    const Plane& p = *frame.support_plane_C;
    out.support_plane = Eigen::Vector4d(p.normal.x(), p.normal.y(), p.normal.z(), p.d);
  }
  return out;
}

Result<proto::Segmentation> demoSegmentation(int frame_index, const std::string& method) {
  if (frame_index < 0 || frame_index >= kDemoFrames) {
    return makeError(ErrorCode::kNotFound,
                     "the demo has frames 0 to " + std::to_string(kDemoFrames - 1));
  }
  const auto poses = sim::demoTrajectory(kDemoFrames);
  const auto& T_W_C = poses[static_cast<std::size_t>(frame_index)];
  // The demo knows its floor exactly: z = 0 of the world, seen through the frame's pose.
  SegmenterOptions o;
  o.support_plane.mode = SupportPlaneOptions::Mode::kGiven;
  auto s = createSegmenter(method, o);  // before rendering: a bad name costs nothing
  if (!s) return s.error();
  const sim::Scene scene = sim::demoScene();
  const sim::RenderOptions render;
  const sim::RenderedFrame f =
      sim::renderFrame(scene, T_W_C, render, static_cast<std::uint64_t>(frame_index) + 1);
  auto cloud = makeOrganizedCloud(f.depth, &f.colour, render.intrinsics);
  if (!cloud) return cloud.error();
  InstanceMask mask{
      render.intrinsics.width,
      render.intrinsics.height,
      sim::degradeMask(f.gt_ids, render.intrinsics.width, render.intrinsics.height,
                       sim::MaskDegradation{}, static_cast<std::uint64_t>(frame_index)),
      {}};
  for (const auto& obj : scene.objects) mask.instances.push_back({obj.id, obj.class_name, 0.9f});
  auto frame = segmentFrame(**s, *cloud, mask, ClassRegistry{}, floorPlaneInCamera(T_W_C));
  if (!frame) return frame.error();
  return segmentationAnswer(*frame);
}

}  // namespace semmap::server
