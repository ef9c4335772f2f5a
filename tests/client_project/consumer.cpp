// What a robot integrator writes first: create a session, give it the camera's mounting, read it
// back, list the sessions. Exits 0 when every answer is as sent.
#include <cstdio>
#include <string>

#include "semmap/client/client.h"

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
  spec.voxel_m = 0.04;
  auto created = client->createSession(spec);
  if (!created.ok()) {
    std::fprintf(stderr, "create: %s\n", created.error().message.c_str());
    return 1;
  }
  semmap::FrameEdge mount;
  mount.parent = "base_link";
  mount.child = "camera_optical_frame";
  mount.T_parent_child.translation() = Eigen::Vector3d(0.1, 0.0, 1.2);
  if (auto put = client->putTransforms(created->id, {mount}); !put.ok()) {
    std::fprintf(stderr, "transforms: %s\n", put.error().message.c_str());
    return 1;
  }
  auto edges = client->transforms(created->id);
  auto sessions = client->listSessions();
  if (!edges.ok() || !sessions.ok() || edges->size() != 1 ||
      !edges->front().T_parent_child.isApprox(mount.T_parent_child) || sessions->empty() ||
      !created->spec.voxel_m || *created->spec.voxel_m != 0.04) {
    std::fprintf(stderr, "unexpected answers\n");
    return 1;
  }
  std::printf("session %s with %zu transform(s); %zu session(s) on the server\n",
              created->id.c_str(), edges->size(), sessions->size());
  return 0;
}
