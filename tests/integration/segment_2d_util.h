#pragma once
// Helpers of the tests of the server's 2D segmentation: the ONNX test models, written once per
// test program by tests/models/make_test_models.py, and frames as a camera alone sends them.

#include <cstdlib>
#include <map>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "semmap/segmentation/decode.h"
#include "semmap/segmentation/image_segmenter.h"
#include "server_fixture.h"

namespace semmap::test {

using nlohmann::json;

// The test models, written once per test program.
inline const std::filesystem::path& modelsDir() {
  struct Folder {
    std::filesystem::path path = uniqueTempDir("semmap-server-models");
    bool built = std::system((std::string(SEMMAP_PYTHON3) + " " + SEMMAP_MODEL_SCRIPT + " " +
                              path.string() + " 2>&1")
                                 .c_str()) == 0;
    ~Folder() { std::filesystem::remove_all(path); }
  };
  static const Folder folder;
  EXPECT_TRUE(folder.built) << "the test models could not be written with " << SEMMAP_PYTHON3;
  return folder.path;
}

// The semantic test model (red pixels are "cup", green "bottle") for 320 x 240 frames.
inline OnnxSegmenterOptions paintModel() {
  OnnxSegmenterOptions o;
  o.model_path = (modelsDir() / "semantic_320x240.onnx").string();
  o.layout = OnnxLayout::kSemantic;
  o.input_width = 320;
  o.input_height = 240;
  o.classes = {"background", "cup", "bottle"};
  o.min_area_px = 20;
  return o;
}

inline server::ServiceOptions withPaintModel() {
  server::ServiceOptions s;
  s.segmenters_2d["paint"] = paintModel();
  return s;
}

// Frame `m` as a camera alone sends it: no instances, no masks, and a colour image in which the
// largest instance of its mask is painted red on black, so that the paint model finds it.
inline dataset::FrameMessage paintedFrame(const dataset::FrameMessage& m,
                                          std::size_t* painted = nullptr) {
  json meta = json::parse(m.meta);
  const int w = meta["intrinsics"]["width"];
  const int h = meta["intrinsics"]["height"];
  auto list = parseInstanceList(meta["instances"].dump());
  EXPECT_TRUE(list.ok());
  auto mask = decodeInstanceMask(m.masks, *list, w, h);
  EXPECT_TRUE(mask.ok()) << mask.error().message;
  std::map<std::uint32_t, std::size_t> count;
  for (std::uint32_t id : mask->ids) {
    if (id != 0) ++count[id];
  }
  std::uint32_t largest = 0;
  for (const auto& [id, n] : count) {
    if (largest == 0 || n > count[largest]) largest = id;
  }
  cv::Mat bgr(h, w, CV_8UC3, cv::Scalar(0, 0, 0));
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      if (mask->ids[static_cast<std::size_t>(v) * w + u] == largest) {
        bgr.at<cv::Vec3b>(v, u) = cv::Vec3b(0, 0, 255);
      }
    }
  }
  if (painted != nullptr) *painted = count[largest];
  std::vector<std::uint8_t> png;
  cv::imencode(".png", bgr, png);
  dataset::FrameMessage out = m;
  out.colour.assign(png.begin(), png.end());
  out.masks.clear();
  meta.erase("instances");
  out.meta = meta.dump();
  return out;
}

}  // namespace semmap::test
