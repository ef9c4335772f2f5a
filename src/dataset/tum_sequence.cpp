#include "semmap/dataset/tum_sequence.h"

#include <cmath>

#include "semmap/segmentation/decode.h"

namespace semmap::dataset {

InstanceMask boxInstances(const std::vector<BoxDetection>& boxes, const std::string& class_name,
                          std::uint32_t first_id, int width, int height) {
  InstanceMask m;
  m.width = width;
  m.height = height;
  m.ids.assign(static_cast<std::size_t>(width) * static_cast<std::size_t>(height), 0);
  for (std::size_t k = 0; k < boxes.size(); ++k) {
    const BoxDetection& b = boxes[k];
    // The pixels whose centres lie in the box, as the API reads a posted box.
    InstanceInfo info{first_id + static_cast<std::uint32_t>(k), class_name, b.score};
    info.box =
        PixelBox{static_cast<int>(std::ceil(b.x - 0.5)), static_cast<int>(std::ceil(b.y - 0.5)),
                 static_cast<int>(std::floor(b.x + b.width - 0.5)),
                 static_cast<int>(std::floor(b.y + b.height - 0.5))};
    m.instances.push_back(std::move(info));
  }
  return m;
}

Result<Sequence> openSequence(const std::string& dir, const std::string& masks_dir) {
  auto layout = recording::readTumLayout(dir, masks_dir);
  if (!layout) return layout.error();
  Sequence seq;
  static_cast<recording::TumLayout&>(seq) = std::move(*layout);
  auto inst = parseInstanceList(seq.instances_json);
  if (!inst) return makeError(inst.error().code, "masks.json: " + inst.error().message);
  seq.instances = std::move(*inst);
  return seq;
}

Result<LoadedFrame> loadFrame(const Sequence& seq, std::size_t i) {
  if (i >= seq.frames.size()) return makeError(ErrorCode::kOutOfRange, "frame index out of range");
  const SequenceFrame& f = seq.frames[i];
  auto colour_bytes = readFile(f.colour_path);
  if (!colour_bytes) return colour_bytes.error();
  auto depth_bytes = readFile(f.depth_path);
  if (!depth_bytes) return depth_bytes.error();
  auto colour = decodeColourImage(*colour_bytes);
  if (!colour) return makeError(colour.error().code, f.colour_path + ": " + colour.error().message);
  auto depth = decodeDepthImage(*depth_bytes, seq.depth_scale);
  if (!depth) return makeError(depth.error().code, f.depth_path + ": " + depth.error().message);
  PinholeIntrinsics K = seq.intrinsics;
  if (K.width == 0) K.width = depth->width;
  if (K.height == 0) K.height = depth->height;
  auto cloud = makeOrganizedCloud(*depth, &*colour, K);
  if (!cloud) return cloud.error();
  LoadedFrame out;
  out.cloud = std::move(*cloud);
  if (f.mask_path.empty()) {
    out.mask = InstanceMask{
        K.width, K.height,
        std::vector<std::uint32_t>(static_cast<std::size_t>(K.width) * K.height, 0), seq.instances};
  } else {
    auto bytes = readFile(f.mask_path);
    if (!bytes) return bytes.error();
    auto mask = decodeInstanceMask(*bytes, seq.instances, K.width, K.height);
    if (!mask) return makeError(mask.error().code, f.mask_path + ": " + mask.error().message);
    out.mask = std::move(*mask);
  }
  if (!f.gt_ids_path.empty()) {
    auto bytes = readFile(f.gt_ids_path);
    if (!bytes) return bytes.error();
    std::vector<InstanceInfo> all;
    for (std::uint32_t id = 1; id < 256; ++id) all.push_back(InstanceInfo{id, "object", 1.0f});
    auto gt = decodeInstanceMask(*bytes, all, K.width, K.height);
    if (!gt) return makeError(gt.error().code, f.gt_ids_path + ": " + gt.error().message);
    out.gt_ids = std::move(gt->ids);
  }
  return out;
}

}  // namespace semmap::dataset
