#include "segment_api.h"

#include <cmath>
#include <optional>

#include <nlohmann/json.hpp>

#include "semmap/proto/wire.h"
#include "semmap/segmentation/decode.h"
#include "semmap/segmentation/segmenter.h"
#include "semmap/sim/scene.h"

namespace semmap::server {

using namespace proto;  // the API's JSON forms

using nlohmann::json;

int httpStatus(ErrorCode code) {
  switch (code) {
    case ErrorCode::kInvalidArgument:
    case ErrorCode::kOutOfRange:
      return 400;
    case ErrorCode::kNotFound:
      return 404;
    case ErrorCode::kUnsupported:
      return 415;
    case ErrorCode::kConflict:
      return 409;
    case ErrorCode::kTooLarge:
      return 413;
    case ErrorCode::kUnavailable:
      return 503;
    case ErrorCode::kUnprocessable:
      return 422;
    case ErrorCode::kIo:
    case ErrorCode::kInternal:
      return 500;
  }
  return 500;
}

Reply errorReply(const Error& error) {
  return Reply{
      httpStatus(error.code),
      json{{"error", {{"code", errorCodeName(error.code)}, {"message", error.message}}}}.dump()};
}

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

Reply segment(const SegmentRequest& req) {
  if (req.depth.empty()) return errorReply(bad("the \"depth\" part is required"));
  if (req.intrinsics.empty()) return errorReply(bad("the \"intrinsics\" part is required"));
  auto K = parseIntrinsicsPart(req.intrinsics);
  if (!K) return errorReply(K.error());
  auto opts = parseOptions(req.options);
  if (!opts) return errorReply(opts.error());
  auto segmenter = createSegmenter(opts->method, opts->segmenter);
  if (!segmenter) return errorReply(segmenter.error());
  auto depth = decodeDepthImage(req.depth, opts->depth_scale);
  if (!depth) return errorReply(depth.error());
  std::optional<ColourImage> colour;
  if (!req.colour.empty()) {
    auto c = decodeColourImage(req.colour);
    if (!c) return errorReply(c.error());
    colour = std::move(*c);
  }
  auto cloud = makeOrganizedCloud(*depth, colour ? &*colour : nullptr, *K);
  if (!cloud) return errorReply(cloud.error());
  Result<InstanceMask> mask =
      bad("a \"mask\" with \"instances\", or \"rle_instances\", is required");
  if (!req.rle_instances.empty()) {
    mask = decodeRleInstances(req.rle_instances, K->width, K->height);
  } else if (!req.mask.empty()) {
    auto instances = parseInstanceList(req.instances.empty() ? "[]" : req.instances);
    if (!instances) return errorReply(instances.error());
    mask = decodeInstanceMask(req.mask, std::move(*instances), K->width, K->height);
  }
  if (!mask) return errorReply(mask.error());
  const ClassRegistry classes;
  auto frame = segmentFrame(**segmenter, *cloud, *mask, classes);
  if (!frame) return errorReply(frame.error());
  return segmentationReply(*frame);
}

Reply segmentationReply(const FrameSegmentation& frame) {
  json detections = json::array();
  for (const Detection3D& d : frame.detections) {
    json voxels = json::array();
    for (const VoxelKey& k : d.voxels) voxels.push_back({k.x, k.y, k.z});
    json det = {{"id", d.instance.id},         {"class", d.instance.class_name},
                {"score", d.instance.score},   {"colour", toHexColour(d.colour)},
                {"points", d.points_C.size()}, {"voxels", voxels}};
    if (d.dropped()) {
      det["dropped"] = d.dropped_reason;
    } else {
      det["centroid"] = toJson(d.centroid_C);
      det["box"] = {{"min", toJson(d.box_C.min)}, {"max", toJson(d.box_C.max)}};
    }
    detections.push_back(det);
  }
  json body = {{"method", frame.method},
               {"voxel_m", frame.voxel_m},
               {"frame_id", "camera optical frame (x right, y down, z forward)"},
               {"detections", detections}};
  if (frame.support_plane_C) {
    const Plane& p = *frame.support_plane_C;
    body["support_plane"] = {{"normal", {p.normal.x(), p.normal.y(), p.normal.z()}}, {"d", p.d}};
  }
  return Reply{200, body.dump()};
}

Reply demoSegmentation(int frame_index, const std::string& method) {
  if (frame_index < 0 || frame_index >= kDemoFrames) {
    return errorReply(makeError(ErrorCode::kNotFound,
                                "the demo has frames 0 to " + std::to_string(kDemoFrames - 1)));
  }
  const auto poses = sim::demoTrajectory(kDemoFrames);
  const auto& T_W_C = poses[static_cast<std::size_t>(frame_index)];
  // The demo knows its floor exactly: z = 0 of the world, seen through the frame's pose.
  SegmenterOptions o;
  o.support_plane.mode = SupportPlaneOptions::Mode::kGiven;
  auto s = createSegmenter(method, o);  // before rendering: a bad name costs nothing
  if (!s) return errorReply(s.error());
  const sim::Scene scene = sim::demoScene();
  const sim::RenderOptions render;
  const sim::RenderedFrame f =
      sim::renderFrame(scene, T_W_C, render, static_cast<std::uint64_t>(frame_index) + 1);
  auto cloud = makeOrganizedCloud(f.depth, &f.colour, render.intrinsics);
  if (!cloud) return errorReply(cloud.error());
  InstanceMask mask{
      render.intrinsics.width,
      render.intrinsics.height,
      sim::degradeMask(f.gt_ids, render.intrinsics.width, render.intrinsics.height,
                       sim::MaskDegradation{}, static_cast<std::uint64_t>(frame_index)),
      {}};
  for (const auto& obj : scene.objects) mask.instances.push_back({obj.id, obj.class_name, 0.9f});
  auto frame = segmentFrame(**s, *cloud, mask, ClassRegistry{}, floorPlaneInCamera(T_W_C));
  if (!frame) return errorReply(frame.error());
  return segmentationReply(*frame);
}

}  // namespace semmap::server
