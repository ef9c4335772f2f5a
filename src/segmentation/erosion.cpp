// The paper's second baseline: erode the 2D mask, then map the remaining pixels directly.
#include <opencv2/imgproc.hpp>

#include "segmentation/methods.h"

namespace semmap {

namespace {

class ErosionSegmenter final : public Segmenter {
 public:
  explicit ErosionSegmenter(const SegmenterOptions& o) : options_(o) {}
  std::string_view name() const override { return "erosion"; }
  const SegmenterOptions& options() const override { return options_; }

  Detection3D segment(const OrganizedCloud& cloud, const Detection2D& det,
                      const PointFilter& filter) const override {
    Detection3D out;
    out.instance = det.instance;
    if (!det.pixels.empty()) {
      // Erode only the detection's box, padded so that the image border does not erode it.
      const int pad = options_.erosion.kernel_px;
      const int u0 = det.box.u_min - pad;
      const int v0 = det.box.v_min - pad;
      const int w = det.box.u_max - det.box.u_min + 1 + 2 * pad;
      const int h = det.box.v_max - det.box.v_min + 1 + 2 * pad;
      cv::Mat local = cv::Mat::zeros(h, w, CV_8UC1);
      for (std::int32_t i : det.pixels) {
        const int u = i % cloud.width;
        const int v = i / cloud.width;
        local.at<std::uint8_t>(v - v0, u - u0) = 255;
      }
      const int k = options_.erosion.kernel_px;
      cv::Mat eroded;
      cv::erode(local, eroded, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(k, k)),
                cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(0));
      std::vector<std::int32_t> kept;
      for (std::int32_t i : det.pixels) {
        const int u = i % cloud.width;
        const int v = i / cloud.width;
        if (eroded.at<std::uint8_t>(v - v0, u - u0) != 0) kept.push_back(i);
      }
      keepPixels(cloud, kept, filter, out);
    }
    finishDetection(out, options_.voxel_m);
    return out;
  }

 private:
  SegmenterOptions options_;
};

}  // namespace

std::unique_ptr<Segmenter> makeErosionSegmenter(const SegmenterOptions& options) {
  return std::make_unique<ErosionSegmenter>(options);
}

}  // namespace semmap
