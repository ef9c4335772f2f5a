// What a robot integrator writes with semmap's installed C++ client: create a session, give it
// the camera's mounting, post frames made from the robot's own arrays (a depth image, a colour
// image and its segmenter's instance mask), then ask for the nearest chair and a goal next to
// it. Exits 0 when every answer is as the scene says.
//
// The scene: a 320 x 240 depth camera 1 m above the floor looks along the map's x axis at a
// wall 3 m away; a 0.64 m square board 2 m ahead is what the segmenter calls a chair.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "semmap/client/client.h"
#include "semmap/client/images.h"

namespace {

constexpr int kWidth = 320, kHeight = 240;
constexpr double kDepthScale = 5000.0;  // depth units per metre

bool onBoard(int x, int y) { return x >= 120 && x < 200 && y >= 80 && y < 160; }

/// One frame's parts from arrays, as a camera driver and a segmenter would hand them over.
semmap::Result<semmap::client::FrameParts> frameParts(double stamp) {
  std::vector<std::uint16_t> depth(kWidth * kHeight);
  std::vector<std::uint8_t> colour(kWidth * kHeight * 3, 90), ids(kWidth * kHeight, 0);
  for (int y = 0; y < kHeight; ++y) {
    for (int x = 0; x < kWidth; ++x) {
      const int i = y * kWidth + x;
      depth[i] = static_cast<std::uint16_t>((onBoard(x, y) ? 2.0 : 3.0) * kDepthScale);
      if (onBoard(x, y)) {
        ids[i] = 1;
        colour[3 * i] = 200;
        colour[3 * i + 1] = colour[3 * i + 2] = 40;
      }
    }
  }
  auto depth_png = semmap::client::encodePng16(depth.data(), kWidth, kHeight);
  auto colour_png = semmap::client::encodePng8(colour.data(), kWidth, kHeight, 3);
  auto ids_png = semmap::client::encodePng8(ids.data(), kWidth, kHeight, 1);
  if (!depth_png.ok()) return depth_png.error();
  if (!colour_png.ok()) return colour_png.error();
  if (!ids_png.ok()) return ids_png.error();
  // The robot's pose in the map, from its localization: here, the origin.
  const nlohmann::json meta = {{"stamp", stamp},
                               {"intrinsics",
                                {{"width", kWidth},
                                 {"height", kHeight},
                                 {"fx", 250.0},
                                 {"fy", 250.0},
                                 {"cx", 159.5},
                                 {"cy", 119.5}}},
                               {"depth_scale", kDepthScale},
                               {"transforms",
                                {{{"parent", "map"},
                                  {"child", "base_footprint"},
                                  {"translation", {0.0, 0.0, 0.0}},
                                  {"rotation", {0.0, 0.0, 0.0, 1.0}}}}},
                               {"instances", {{{"id", 1}, {"class", "chair"}, {"score", 0.9}}}}};
  semmap::client::FrameParts parts;
  parts.meta = meta.dump();
  parts.depth = std::move(*depth_png);
  parts.colour = std::move(*colour_png);
  parts.masks = std::move(*ids_png);
  return parts;
}

int fail(const char* what, const semmap::client::ApiError& e) {
  std::fprintf(stderr, "%s: %d %s: %s\n", what, e.status, e.code.c_str(), e.message.c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2 && argc != 3) {
    std::fprintf(stderr, "usage: consumer http://host:port [SESSION_NAME]\n");
    return 2;
  }
  semmap::client::Options options;
  options.server = argv[1];
  auto client = semmap::client::Client::connect(options);
  if (!client.ok()) {
    std::fprintf(stderr, "%s\n", client.error().message.c_str());
    return 1;
  }
  semmap::proto::SessionSpec spec;
  spec.name = argc == 3 ? argv[2] : "consumer";
  spec.voxel_m = 0.05;
  auto created = client->createSession(spec);
  if (!created.ok()) return fail("create", created.error());

  // The camera's mounting: its optical frame (x right, y down, z forward) 1 m above
  // base_footprint, looking along the robot's x axis.
  semmap::FrameEdge mount;
  mount.parent = "base_footprint";
  mount.child = "camera_optical_frame";
  mount.T_parent_child.translation() = Eigen::Vector3d(0.0, 0.0, 1.0);
  mount.T_parent_child.linear() = Eigen::Quaterniond(0.5, -0.5, 0.5, -0.5).toRotationMatrix();
  if (auto put = client->putTransforms(created->id, {mount}); !put.ok()) {
    return fail("transforms", put.error());
  }
  auto edges = client->transforms(created->id);
  if (!edges.ok() || edges->size() != 1 ||
      !edges->front().T_parent_child.isApprox(mount.T_parent_child, 1e-6)) {
    std::fprintf(stderr, "the mounting does not read back as set\n");
    return 1;
  }

  for (int k = 0; k < 5; ++k) {
    auto parts = frameParts(0.1 * k);
    if (!parts.ok()) {
      std::fprintf(stderr, "frame: %s\n", parts.error().message.c_str());
      return 1;
    }
    auto ack = client->postFrame(created->id, *parts);
    if (!ack.ok()) return fail("frame", ack.error());
    std::printf("frame %u: %u kept, %u objects\n", ack->sequence, ack->kept(), ack->objects);
  }

  auto nearest = client->nearest(created->id, "chair", Eigen::Vector3f(0, 0, 0));
  if (!nearest.ok()) return fail("nearest", nearest.error());
  semmap::client::GoalQuery query;
  query.class_name = "chair";
  auto goal = client->goal(created->id, query);
  if (!goal.ok()) return fail("goal", goal.error());
  const Eigen::Vector3f& c = nearest->object.centroid;
  std::printf("nearest chair: object %u at (%.2f, %.2f, %.2f), %.2f m\n", nearest->object.id, c.x(),
              c.y(), c.z(), nearest->distance_m);
  std::printf("goal (%.2f, %.2f) yaw %.2f\n", goal->position.x(), goal->position.y(),
              goal->yaw_rad);
  // The board's face is 2 m ahead at 1 m height; the goal stands off in front, facing it.
  if ((c - Eigen::Vector3f(2.0f, 0.0f, 1.0f)).norm() > 0.1f || !goal->object ||
      goal->object->id != nearest->object.id || goal->position.x() > 1.9 ||
      std::abs(goal->position.y()) > 0.1 || std::abs(goal->yaw_rad) > 0.2) {
    std::fprintf(stderr, "unexpected answers\n");
    return 1;
  }
  auto sessions = client->listSessions();
  if (!sessions.ok()) return fail("sessions", sessions.error());
  if (sessions->empty()) {
    std::fprintf(stderr, "no session listed\n");
    return 1;
  }
  return 0;
}
