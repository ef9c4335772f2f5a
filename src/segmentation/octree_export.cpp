// O_t as an OctoMap ColorOcTree: the one place that writes a frame's detections with OctoMap.
#include <algorithm>
#include <sstream>

#include <octomap/ColorOcTree.h>

#include "semmap/segmentation/segmenter.h"

namespace semmap {

std::string writeColorOcTree(const FrameSegmentation& frame) {
  octomap::ColorOcTree tree(frame.voxel_m);
  for (const Detection3D& det : frame.detections) {
    const float log_odds = octomap::logodds(std::clamp(det.instance.score, 0.01f, 0.99f));
    for (const VoxelKey& k : det.voxels) {
      const Eigen::Vector3f c = voxelCentre(k, static_cast<float>(frame.voxel_m));
      octomap::ColorOcTreeNode* node =
          tree.updateNode(octomap::point3d(c.x(), c.y(), c.z()), log_odds);
      if (node != nullptr) node->setColor(det.colour.r, det.colour.g, det.colour.b);
    }
  }
  tree.updateInnerOccupancy();
  std::ostringstream out;
  tree.write(out);
  return out.str();
}

}  // namespace semmap
