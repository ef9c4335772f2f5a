#include "semmap/segmentation/frame.h"

#include <algorithm>

namespace semmap {

std::vector<Detection2D> splitDetections(const InstanceMask& mask) {
  std::vector<Detection2D> out(mask.instances.size());
  // Slot of each id: a table, not a hash, since this runs once per pixel.
  std::uint32_t max_id = 0;
  for (const auto& inst : mask.instances) max_id = std::max(max_id, inst.id);
  std::vector<std::int32_t> slot(static_cast<std::size_t>(max_id) + 1, -1);
  for (std::size_t i = 0; i < mask.instances.size(); ++i) {
    out[i].instance = mask.instances[i];
    slot[mask.instances[i].id] = static_cast<std::int32_t>(i);
  }
  const std::size_t n = mask.ids.size();
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t id = mask.ids[i];
    if (id == 0 || id > max_id || slot[id] < 0) continue;
    Detection2D& d = out[static_cast<std::size_t>(slot[id])];
    const int u = static_cast<int>(i % static_cast<std::size_t>(mask.width));
    const int v = static_cast<int>(i / static_cast<std::size_t>(mask.width));
    if (d.pixels.empty()) d.box = PixelBox{u, v, u, v};
    d.box.u_min = std::min(d.box.u_min, u);
    d.box.u_max = std::max(d.box.u_max, u);
    d.box.v_min = std::min(d.box.v_min, v);
    d.box.v_max = std::max(d.box.v_max, v);
    d.pixels.push_back(static_cast<std::int32_t>(i));
  }
  for (std::size_t k = 0; k < mask.instances.size(); ++k) {
    if (!mask.instances[k].box) continue;
    Detection2D& d = out[k];
    const PixelBox& b = *mask.instances[k].box;
    d.box = PixelBox{std::max(b.u_min, 0), std::max(b.v_min, 0), std::min(b.u_max, mask.width - 1),
                     std::min(b.v_max, mask.height - 1)};
    d.box_only = true;
    d.pixels.clear();
    if (d.box.empty()) continue;
    d.pixels.reserve(static_cast<std::size_t>(d.box.u_max - d.box.u_min + 1) *
                     static_cast<std::size_t>(d.box.v_max - d.box.v_min + 1));
    for (int v = d.box.v_min; v <= d.box.v_max; ++v) {
      for (int u = d.box.u_min; u <= d.box.u_max; ++u) d.pixels.push_back(v * mask.width + u);
    }
  }
  return out;
}

}  // namespace semmap
