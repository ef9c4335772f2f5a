// The ONNX backend of the 2D segmentation, on OpenCV's DNN module: YOLOv8/YOLO11 instance
// segmentation and detection, and semantic segmentation by per-pixel logits.
//
// YOLO: the image is letterboxed into the input (scaled to fit, centred, grey 114 padding, as
// ultralytics does), boxes are decoded and suppressed per class, and each mask is the
// combination of the prototypes by the box's coefficients, sampled bilinearly at every pixel
// centre of the box in the original image (the letterbox undone in the same step) and
// thresholded; ultralytics interpolates these logits the same way before thresholding at 0.
// Semantic: the image is resized to the input, the arg-max labels are taken at the model's
// resolution and brought back by nearest neighbour, and each 8-connected component of a class is
// an instance scored by its mean soft-max probability.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <mutex>
#include <numeric>
#include <sstream>

#include <opencv2/core.hpp>
#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>

#include "semmap/segmentation/image_segmenter.h"

#include "semmap/core/names.h"

namespace semmap {

namespace {

// ColourImage's pixels are wrapped as an OpenCV image without a copy.
static_assert(sizeof(Rgb) == 3, "Rgb must be three packed bytes");

Error bad(const std::string& m) { return makeError(ErrorCode::kInvalidArgument, m); }

std::string shapeOf(const cv::Mat& m) {
  std::string s;
  for (int d = 0; d < m.dims; ++d) s += (d ? "x" : "") + std::to_string(m.size[d]);
  return s;
}

// How the image was placed in the model's input: input = image * scale + offset, per axis.
struct Placement {
  double scale_x = 1.0, scale_y = 1.0;
  double offset_x = 0.0, offset_y = 0.0;
};

// One YOLO box before suppression, in input pixels.
struct Candidate {
  int anchor = 0;
  int class_index = 0;
  float score = 0.0f;
  float x1 = 0, y1 = 0, x2 = 0, y2 = 0;
};

float iou(const Candidate& a, const Candidate& b) {
  const float iw = std::min(a.x2, b.x2) - std::max(a.x1, b.x1);
  const float ih = std::min(a.y2, b.y2) - std::max(a.y1, b.y1);
  if (iw <= 0.0f || ih <= 0.0f) return 0.0f;
  const float inter = iw * ih;
  const float uni = (a.x2 - a.x1) * (a.y2 - a.y1) + (b.x2 - b.x1) * (b.y2 - b.y1) - inter;
  return uni > 0.0f ? inter / uni : 0.0f;
}

// Pixels whose centre lies in [lo, hi] (image coordinates), clipped to [0, size - 1].
void pixelRange(double lo, double hi, int size, int& first, int& last) {
  first = std::max(0, static_cast<int>(std::ceil(lo - 0.5)));
  last = std::min(size - 1, static_cast<int>(std::floor(hi - 0.5)));
}

bool instanceBefore(const ImageInstance& a, const ImageInstance& b) {
  if (a.score != b.score) return a.score > b.score;
  if (a.class_index != b.class_index) return a.class_index < b.class_index;
  if (a.box.v_min != b.box.v_min) return a.box.v_min < b.box.v_min;
  return a.box.u_min < b.box.u_min;
}

class OnnxSegmenter final : public ImageSegmenter {
 public:
  OnnxSegmenter(OnnxSegmenterOptions o, cv::dnn::Net net) : o_(std::move(o)), net_(std::move(net)) {
    out_names_ = net_.getUnconnectedOutLayersNames();
  }

  std::string describe() const override {
    return std::string("onnx ") + onnxLayoutName(o_.layout) + " " +
           std::filesystem::path(o_.model_path).filename().string() + " (" +
           std::to_string(o_.classes.size()) + " classes, " + std::to_string(o_.input_width) + "x" +
           std::to_string(o_.input_height) + ")";
  }
  const std::vector<std::string>& classes() const override { return o_.classes; }

  // Runs the model on a blank input and checks its outputs against the layout.
  Status check() {
    ColourImage blank{o_.input_width, o_.input_height,
                      std::vector<Rgb>(static_cast<std::size_t>(o_.input_width) * o_.input_height)};
    std::vector<cv::Mat> outs;
    Placement p;
    if (Status s = run(blank, outs, p); !s.ok()) return s;
    std::string found;
    for (std::size_t i = 0; i < outs.size(); ++i) {
      found += (i ? ", " : "") + out_names_[i] + " " + shapeOf(outs[i]);
    }
    const int nc = static_cast<int>(o_.classes.size());
    const std::string where = "model " + o_.model_path + ": ";
    if (o_.layout == OnnxLayout::kSemantic) {
      semantic_out_ = -1;
      for (std::size_t i = 0; i < outs.size(); ++i) {
        if (outs[i].dims == 4 && (semantic_out_ < 0 || out_names_[i] == "out")) {
          semantic_out_ = static_cast<int>(i);
        }
      }
      if (semantic_out_ < 0 || outs[semantic_out_].size[0] != 1) {
        return bad(where + "layout semantic needs an output of 1 x classes x H x W logits; the " +
                   "model's outputs are " + found);
      }
      const cv::Mat& m = outs[semantic_out_];
      if (m.size[1] != nc) {
        return bad(where + "its output " + out_names_[semantic_out_] + " (" + shapeOf(m) +
                   ") has " + std::to_string(m.size[1]) + " classes, but the configuration names " +
                   std::to_string(nc));
      }
      return {};
    }
    det_out_ = proto_out_ = -1;
    for (std::size_t i = 0; i < outs.size(); ++i) {
      if (outs[i].dims == 3 && outs[i].size[0] == 1 && det_out_ < 0) det_out_ = static_cast<int>(i);
      if (outs[i].dims == 4 && outs[i].size[0] == 1 && proto_out_ < 0) {
        proto_out_ = static_cast<int>(i);
      }
    }
    const bool seg = o_.layout == OnnxLayout::kYoloSeg;
    if (det_out_ < 0 || (seg && proto_out_ < 0)) {
      return bad(where + "layout " + onnxLayoutName(o_.layout) +
                 (seg ? " needs two outputs, 1 x (4 + classes + nm) x N boxes and 1 x nm x mh x "
                        "mw mask prototypes"
                      : " needs an output of 1 x (4 + classes) x N boxes") +
                 "; the model's outputs are " + found);
    }
    const cv::Mat& d = outs[det_out_];
    nm_ = seg ? outs[proto_out_].size[1] : 0;
    const int rows = d.size[1];
    if (rows != 4 + nc + nm_) {
      const int model_nc = rows - 4 - nm_;
      return bad(where + "its output " + out_names_[det_out_] + " (" + shapeOf(d) + ") has " +
                 std::to_string(rows) + " rows" +
                 (seg ? ", with " + std::to_string(nm_) + " mask coefficients" : std::string()) +
                 (model_nc > 0 ? ": " + std::to_string(model_nc) + " classes" : std::string()) +
                 ", but the configuration names " + std::to_string(nc) + " (needs 4 + " +
                 std::to_string(nc) + (seg ? " + " + std::to_string(nm_) : std::string()) + " = " +
                 std::to_string(4 + nc + nm_) + " rows)");
    }
    return {};
  }

  Result<ImageSegmentation> segment(const ColourImage& image) const override {
    if (image.width <= 0 || image.height <= 0 ||
        image.pixels.size() != static_cast<std::size_t>(image.width) * image.height) {
      return bad("the image to segment is empty or its size disagrees with its pixels");
    }
    std::vector<cv::Mat> outs;
    Placement p;
    if (Status s = run(image, outs, p); !s.ok()) return s.error();
    ImageSegmentation out;
    out.width = image.width;
    out.height = image.height;
    if (o_.layout == OnnxLayout::kSemantic) {
      decodeSemantic(outs[static_cast<std::size_t>(semantic_out_)], out);
    } else {
      decodeYolo(outs[static_cast<std::size_t>(det_out_)],
                 proto_out_ >= 0 && o_.layout == OnnxLayout::kYoloSeg
                     ? &outs[static_cast<std::size_t>(proto_out_)]
                     : nullptr,
                 p, out);
    }
    std::sort(out.instances.begin(), out.instances.end(), instanceBefore);
    if (out.instances.size() > static_cast<std::size_t>(o_.max_instances)) {
      out.instances.resize(static_cast<std::size_t>(o_.max_instances));
    }
    return out;
  }

 private:
  // Places the image in the input, runs the model and copies its outputs out.
  Status run(const ColourImage& image, std::vector<cv::Mat>& outs, Placement& p) const {
    const int W = o_.input_width;
    const int H = o_.input_height;
    // ColourImage is tightly packed RGB, which is what the models take.
    const cv::Mat rgb(image.height, image.width, CV_8UC3,
                      const_cast<Rgb*>(image.pixels.data()));  // read only
    cv::Mat placed;
    try {
      if (o_.layout == OnnxLayout::kSemantic) {
        p.scale_x = static_cast<double>(W) / image.width;
        p.scale_y = static_cast<double>(H) / image.height;
        if (W == image.width && H == image.height) {
          placed = rgb;
        } else {
          cv::resize(rgb, placed, cv::Size(W, H), 0, 0, cv::INTER_LINEAR);
        }
      } else {
        const double r =
            std::min(static_cast<double>(W) / image.width, static_cast<double>(H) / image.height);
        const int nw = std::max(1, static_cast<int>(std::lround(image.width * r)));
        const int nh = std::max(1, static_cast<int>(std::lround(image.height * r)));
        const int left = (W - nw) / 2;
        const int top = (H - nh) / 2;
        p.scale_x = static_cast<double>(nw) / image.width;
        p.scale_y = static_cast<double>(nh) / image.height;
        p.offset_x = left;
        p.offset_y = top;
        cv::Mat scaled = rgb;
        if (nw != image.width || nh != image.height) {
          cv::resize(rgb, scaled, cv::Size(nw, nh), 0, 0, cv::INTER_LINEAR);
        }
        cv::copyMakeBorder(scaled, placed, top, H - nh - top, left, W - nw - left,
                           cv::BORDER_CONSTANT, cv::Scalar(114, 114, 114));
      }
      // NCHW float blob, (x / 255 - mean) / stddev per channel.
      const int sizes[4] = {1, 3, H, W};
      cv::Mat blob(4, sizes, CV_32F);
      float* planes[3];
      for (int c = 0; c < 3; ++c) planes[c] = blob.ptr<float>(0, c);
      float gain[3], shift[3];
      for (int c = 0; c < 3; ++c) {
        gain[c] = 1.0f / (255.0f * o_.stddev[c]);
        shift[c] = -o_.mean[c] / o_.stddev[c];
      }
      for (int y = 0; y < H; ++y) {
        const std::uint8_t* row = placed.ptr<std::uint8_t>(y);
        for (int x = 0; x < W; ++x) {
          const std::size_t i = static_cast<std::size_t>(y) * W + x;
          for (int c = 0; c < 3; ++c) planes[c][i] = row[3 * x + c] * gain[c] + shift[c];
        }
      }
      // One forward at a time: an OpenCV Net is not safe to run from several threads.
      std::lock_guard lock(mutex_);
      net_.setInput(blob);
      std::vector<cv::Mat> raw;
      net_.forward(raw, out_names_);
      outs.clear();
      for (const cv::Mat& m : raw) outs.push_back(m.clone());
    } catch (const cv::Exception& e) {
      return makeError(ErrorCode::kInternal, "model " + o_.model_path + " failed on a " +
                                                 std::to_string(W) + "x" + std::to_string(H) +
                                                 " input: " + e.what());
    }
    return {};
  }

  void decodeYolo(const cv::Mat& det, const cv::Mat* protos, const Placement& p,
                  ImageSegmentation& out) const {
    const int rows = det.size[1];
    const int n = det.size[2];
    const int nc = static_cast<int>(o_.classes.size());
    const float* d = det.ptr<float>();
    auto at = [&](int row, int i) { return d[static_cast<std::size_t>(row) * n + i]; };
    std::vector<Candidate> cands;
    for (int i = 0; i < n; ++i) {
      int best = 0;
      for (int k = 1; k < nc; ++k) {
        if (at(4 + k, i) > at(4 + best, i)) best = k;
      }
      const float s = at(4 + best, i);
      if (!(s >= o_.score_threshold)) continue;  // also drops NaN
      const float cx = at(0, i), cy = at(1, i), w = at(2, i), h = at(3, i);
      if (!(w > 0.0f && h > 0.0f) || !std::isfinite(cx) || !std::isfinite(cy)) continue;
      cands.push_back({i, best, std::min(s, 1.0f), cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2});
    }
    std::stable_sort(cands.begin(), cands.end(),
                     [](const Candidate& a, const Candidate& b) { return a.score > b.score; });
    // Class-aware greedy suppression: a box goes when it overlaps a kept box of its class.
    std::vector<Candidate> kept;
    for (const Candidate& c : cands) {
      bool suppressed = false;
      for (const Candidate& k : kept) {
        if (k.class_index == c.class_index && iou(k, c) > o_.nms_threshold) {
          suppressed = true;
          break;
        }
      }
      if (!suppressed) kept.push_back(c);
      if (kept.size() >= static_cast<std::size_t>(o_.max_instances)) break;
    }
    const float logit_threshold = std::log(o_.mask_threshold / (1.0f - o_.mask_threshold));
    for (const Candidate& c : kept) {
      ImageInstance inst;
      inst.class_index = c.class_index;
      inst.class_name = o_.classes[static_cast<std::size_t>(c.class_index)];
      inst.score = c.score;
      pixelRange((c.x1 - p.offset_x) / p.scale_x, (c.x2 - p.offset_x) / p.scale_x, out.width,
                 inst.box.u_min, inst.box.u_max);
      pixelRange((c.y1 - p.offset_y) / p.scale_y, (c.y2 - p.offset_y) / p.scale_y, out.height,
                 inst.box.v_min, inst.box.v_max);
      if (inst.box.empty()) continue;
      if (protos != nullptr) {
        std::vector<float> coeffs(static_cast<std::size_t>(nm_));
        for (int k = 0; k < nm_; ++k)
          coeffs[static_cast<std::size_t>(k)] = at(rows - nm_ + k, c.anchor);
        maskOf(*protos, coeffs, p, logit_threshold, inst);
      }
      if (inst.area() < static_cast<std::size_t>(o_.min_area_px)) continue;
      out.instances.push_back(std::move(inst));
    }
  }

  // The mask of `inst` inside its box: the prototypes combined by `coeffs`, sampled bilinearly
  // at each pixel centre of the box mapped into the prototypes' grid.
  void maskOf(const cv::Mat& protos, const std::vector<float>& coeffs, const Placement& p,
              float logit_threshold, ImageInstance& inst) const {
    const int mh = protos.size[2];
    const int mw = protos.size[3];
    const double gx = static_cast<double>(mw) / o_.input_width;
    const double gy = static_cast<double>(mh) / o_.input_height;
    auto proto_x = [&](int u) { return ((u + 0.5) * p.scale_x + p.offset_x) * gx - 0.5; };
    auto proto_y = [&](int v) { return ((v + 0.5) * p.scale_y + p.offset_y) * gy - 0.5; };
    // The prototypes' cells the box reaches, with one cell of border for the interpolation.
    const int x0 = std::clamp(static_cast<int>(std::floor(proto_x(inst.box.u_min))), 0, mw - 1);
    const int x1 = std::clamp(static_cast<int>(std::floor(proto_x(inst.box.u_max))) + 1, 0, mw - 1);
    const int y0 = std::clamp(static_cast<int>(std::floor(proto_y(inst.box.v_min))), 0, mh - 1);
    const int y1 = std::clamp(static_cast<int>(std::floor(proto_y(inst.box.v_max))) + 1, 0, mh - 1);
    const int rw = x1 - x0 + 1;
    std::vector<float> logits(static_cast<std::size_t>(rw) * (y1 - y0 + 1), 0.0f);
    for (int k = 0; k < nm_; ++k) {
      const float ck = coeffs[static_cast<std::size_t>(k)];
      if (ck == 0.0f) continue;
      const float* plane = protos.ptr<float>(0, k);
      for (int y = y0; y <= y1; ++y) {
        for (int x = x0; x <= x1; ++x) {
          logits[static_cast<std::size_t>(y - y0) * rw + (x - x0)] +=
              ck * plane[static_cast<std::size_t>(y) * mw + x];
        }
      }
    }
    auto logit = [&](int x, int y) {
      x = std::clamp(x, x0, x1);
      y = std::clamp(y, y0, y1);
      return logits[static_cast<std::size_t>(y - y0) * rw + (x - x0)];
    };
    const int bw = inst.box.u_max - inst.box.u_min + 1;
    const int bh = inst.box.v_max - inst.box.v_min + 1;
    inst.mask.assign(static_cast<std::size_t>(bw) * bh, 0);
    for (int v = inst.box.v_min; v <= inst.box.v_max; ++v) {
      const double py = std::clamp(proto_y(v), 0.0, mh - 1.0);
      const int iy = static_cast<int>(std::floor(py));
      const float fy = static_cast<float>(py - iy);
      for (int u = inst.box.u_min; u <= inst.box.u_max; ++u) {
        const double px = std::clamp(proto_x(u), 0.0, mw - 1.0);
        const int ix = static_cast<int>(std::floor(px));
        const float fx = static_cast<float>(px - ix);
        const float top = logit(ix, iy) * (1 - fx) + logit(ix + 1, iy) * fx;
        const float bottom = logit(ix, iy + 1) * (1 - fx) + logit(ix + 1, iy + 1) * fx;
        if (top * (1 - fy) + bottom * fy > logit_threshold) {
          inst.mask[static_cast<std::size_t>(v - inst.box.v_min) * bw + (u - inst.box.u_min)] = 1;
        }
      }
    }
  }

  void decodeSemantic(const cv::Mat& logits, ImageSegmentation& out) const {
    const int nc = logits.size[1];
    const int mh = logits.size[2];
    const int mw = logits.size[3];
    const std::size_t plane = static_cast<std::size_t>(mh) * mw;
    const float* l = logits.ptr<float>();
    // Arg-max and its soft-max probability at the model's resolution.
    std::vector<std::int32_t> label(plane, 0);
    std::vector<float> prob(plane, 0.0f);
    for (std::size_t i = 0; i < plane; ++i) {
      int best = 0;
      for (int c = 1; c < nc; ++c) {
        if (l[c * plane + i] > l[best * plane + i]) best = c;
      }
      const float top = l[best * plane + i];
      double sum = 0.0;
      for (int c = 0; c < nc; ++c) sum += std::exp(static_cast<double>(l[c * plane + i] - top));
      label[i] = best;
      prob[i] = static_cast<float>(1.0 / sum);
    }
    // Back to the image by nearest neighbour: the model cell holding each pixel's centre.
    std::vector<int> col(static_cast<std::size_t>(out.width));
    std::vector<int> row(static_cast<std::size_t>(out.height));
    for (int u = 0; u < out.width; ++u) {
      col[static_cast<std::size_t>(u)] =
          std::min(mw - 1, static_cast<int>(std::floor((u + 0.5) * mw / out.width)));
    }
    for (int v = 0; v < out.height; ++v) {
      row[static_cast<std::size_t>(v)] =
          std::min(mh - 1, static_cast<int>(std::floor((v + 0.5) * mh / out.height)));
    }
    cv::Mat labels_up(out.height, out.width, CV_32S);
    std::vector<bool> present(static_cast<std::size_t>(nc), false);
    for (int v = 0; v < out.height; ++v) {
      std::int32_t* r = labels_up.ptr<std::int32_t>(v);
      for (int u = 0; u < out.width; ++u) {
        r[u] = label[static_cast<std::size_t>(row[static_cast<std::size_t>(v)]) * mw +
                     col[static_cast<std::size_t>(u)]];
        present[static_cast<std::size_t>(r[u])] = true;
      }
    }
    for (int c = 0; c < nc; ++c) {
      const std::string& name = o_.classes[static_cast<std::size_t>(c)];
      if (!present[static_cast<std::size_t>(c)] ||
          std::find(o_.ignore_classes.begin(), o_.ignore_classes.end(), name) !=
              o_.ignore_classes.end()) {
        continue;
      }
      cv::Mat binary = labels_up == c;
      cv::Mat comp, stats, centroids;
      const int n = cv::connectedComponentsWithStats(binary, comp, stats, centroids, 8, CV_32S);
      std::vector<double> prob_sum(static_cast<std::size_t>(n), 0.0);
      for (int v = 0; v < out.height; ++v) {
        const std::int32_t* r = comp.ptr<std::int32_t>(v);
        for (int u = 0; u < out.width; ++u) {
          if (r[u] > 0) {
            prob_sum[static_cast<std::size_t>(r[u])] +=
                prob[static_cast<std::size_t>(row[static_cast<std::size_t>(v)]) * mw +
                     col[static_cast<std::size_t>(u)]];
          }
        }
      }
      for (int k = 1; k < n; ++k) {
        const int area = stats.at<int>(k, cv::CC_STAT_AREA);
        if (area < o_.min_area_px) continue;
        ImageInstance inst;
        inst.class_index = c;
        inst.class_name = name;
        inst.score = static_cast<float>(prob_sum[static_cast<std::size_t>(k)] / area);
        inst.box.u_min = stats.at<int>(k, cv::CC_STAT_LEFT);
        inst.box.v_min = stats.at<int>(k, cv::CC_STAT_TOP);
        inst.box.u_max = inst.box.u_min + stats.at<int>(k, cv::CC_STAT_WIDTH) - 1;
        inst.box.v_max = inst.box.v_min + stats.at<int>(k, cv::CC_STAT_HEIGHT) - 1;
        const int bw = inst.box.u_max - inst.box.u_min + 1;
        inst.mask.assign(static_cast<std::size_t>(bw) * (inst.box.v_max - inst.box.v_min + 1), 0);
        for (int v = inst.box.v_min; v <= inst.box.v_max; ++v) {
          const std::int32_t* r = comp.ptr<std::int32_t>(v);
          for (int u = inst.box.u_min; u <= inst.box.u_max; ++u) {
            if (r[u] == k) {
              inst.mask[static_cast<std::size_t>(v - inst.box.v_min) * bw + (u - inst.box.u_min)] =
                  1;
            }
          }
        }
        out.instances.push_back(std::move(inst));
      }
    }
  }

  OnnxSegmenterOptions o_;
  mutable std::mutex mutex_;
  mutable cv::dnn::Net net_;
  std::vector<std::string> out_names_;
  int det_out_ = -1;
  int proto_out_ = -1;
  int semantic_out_ = -1;
  int nm_ = 0;
};

}  // namespace

std::size_t ImageInstance::area() const {
  if (mask.empty()) {
    return box.empty() ? 0
                       : static_cast<std::size_t>(box.u_max - box.u_min + 1) *
                             static_cast<std::size_t>(box.v_max - box.v_min + 1);
  }
  return static_cast<std::size_t>(std::count(mask.begin(), mask.end(), std::uint8_t{1}));
}

Result<OnnxLayout> parseOnnxLayout(const std::string& name) {
  if (name == "yolov8-seg") return OnnxLayout::kYoloSeg;
  if (name == "yolov8") return OnnxLayout::kYoloDetect;
  if (name == "semantic") return OnnxLayout::kSemantic;
  return bad("unknown model layout \"" + name + "\" (known: yolov8-seg, yolov8, semantic)");
}

const char* onnxLayoutName(OnnxLayout layout) {
  switch (layout) {
    case OnnxLayout::kYoloSeg:
      return "yolov8-seg";
    case OnnxLayout::kYoloDetect:
      return "yolov8";
    case OnnxLayout::kSemantic:
      return "semantic";
  }
  return "yolov8-seg";
}

Status validate(const OnnxSegmenterOptions& o) {
  if (o.model_path.empty()) return bad("model: the path of the .onnx file is required");
  if (o.input_width < 8 || o.input_width > 4096 || o.input_height < 8 || o.input_height > 4096) {
    return bad("input_width and input_height must be in [8, 4096]");
  }
  if (o.classes.empty() || o.classes.size() > 4096) {
    return bad("classes must name 1 to 4096 classes, in the model's order");
  }
  for (const std::string& c : o.classes) {
    if (auto name = checkName(c, NameKind::kClass, "classes: every name"); !name.ok()) {
      return name.error();
    }
  }
  auto in01 = [](float v) { return std::isfinite(v) && v >= 0.0f && v <= 1.0f; };
  if (!in01(o.score_threshold)) return bad("score_threshold must be in [0, 1]");
  if (!in01(o.nms_threshold)) return bad("nms_threshold must be in [0, 1]");
  if (!(std::isfinite(o.mask_threshold) && o.mask_threshold > 0.0f && o.mask_threshold < 1.0f)) {
    return bad("mask_threshold must be in (0, 1)");
  }
  if (o.max_instances < 1 || o.max_instances > 65535) {
    return bad("max_instances must be in [1, 65535]");
  }
  if (o.min_area_px < 1) return bad("min_area_px must be at least 1");
  for (int c = 0; c < 3; ++c) {
    if (!std::isfinite(o.mean[c]) || !std::isfinite(o.stddev[c]) || !(o.stddev[c] > 0.0f)) {
      return bad("mean must be finite and std positive, per channel");
    }
  }
  return {};
}

Result<std::unique_ptr<ImageSegmenter>> createOnnxSegmenter(const OnnxSegmenterOptions& options) {
  if (Status s = validate(options); !s.ok()) return s.error();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(options.model_path, ec)) {
    return makeError(ErrorCode::kNotFound, "model " + options.model_path + ": no such file");
  }
  cv::dnn::Net net;
  try {
    net = cv::dnn::readNetFromONNX(options.model_path);
  } catch (const cv::Exception& e) {
    return makeError(
        ErrorCode::kInvalidArgument,
        "model " + options.model_path + ": OpenCV cannot read it as an ONNX model (" + e.err + ")");
  }
  if (net.empty()) {
    return makeError(ErrorCode::kInvalidArgument,
                     "model " + options.model_path + ": OpenCV read an empty network");
  }
  net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
  auto segmenter = std::make_unique<OnnxSegmenter>(options, std::move(net));
  if (Status s = segmenter->check(); !s.ok()) return s.error();
  return std::unique_ptr<ImageSegmenter>(std::move(segmenter));
}

void setImageSegmenterThreads(int threads) { cv::setNumThreads(threads > 0 ? threads : -1); }

InstanceMask toInstanceMask(const ImageSegmentation& seg) {
  InstanceMask m;
  m.width = seg.width;
  m.height = seg.height;
  m.ids.assign(static_cast<std::size_t>(seg.width) * seg.height, 0);
  for (std::size_t k = 0; k < seg.instances.size(); ++k) {
    const ImageInstance& inst = seg.instances[k];
    InstanceInfo info{static_cast<std::uint32_t>(k + 1), inst.class_name, inst.score};
    if (inst.mask.empty()) info.box = inst.box;
    m.instances.push_back(std::move(info));
  }
  // Lowest score first, so that the higher score keeps a pixel two masks share.
  for (std::size_t k = seg.instances.size(); k-- > 0;) {
    const ImageInstance& inst = seg.instances[k];
    if (inst.mask.empty()) continue;
    const int bw = inst.box.u_max - inst.box.u_min + 1;
    for (int v = inst.box.v_min; v <= inst.box.v_max; ++v) {
      for (int u = inst.box.u_min; u <= inst.box.u_max; ++u) {
        if (inst.mask[static_cast<std::size_t>(v - inst.box.v_min) * bw + (u - inst.box.u_min)]) {
          m.ids[static_cast<std::size_t>(v) * seg.width + u] = static_cast<std::uint32_t>(k + 1);
        }
      }
    }
  }
  return m;
}

}  // namespace semmap
