#pragma once
// 2D segmentation: the paper's deep_2d_segment(input_image) (Algorithm 1, line 2). An image
// segmenter turns a colour image into instances (class, score, box, mask), which become the
// InstanceMask the 3D segmentation takes. The ONNX backend (OpenCV's DNN module) is created
// with createOnnxSegmenter(); no OpenCV type appears here.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "semmap/core/result.h"
#include "semmap/segmentation/decode.h"
#include "semmap/segmentation/frame.h"

namespace semmap {

/// One instance found in an image.
struct ImageInstance {
  std::string class_name;  ///< from the model's class list
  int class_index = 0;     ///< position in that list
  float score = 0.0f;      ///< in [0, 1]
  PixelBox box;            ///< in the image's pixels, inclusive, inside the image
  /// Row-major over `box` (box width x box height values, 1 = inside); empty for a box-only
  /// instance (a detector without masks), whose pixels are the whole box.
  std::vector<std::uint8_t> mask;

  /// Pixels inside the mask (the box's area when box-only).
  std::size_t area() const;
};

/// The instances of one image, ordered by falling score (ties: by class, then position).
struct ImageSegmentation {
  int width = 0;
  int height = 0;
  std::vector<ImageInstance> instances;
};

/// A 2D segmenter. segment() may be called from several threads at once.
class ImageSegmenter {
 public:
  virtual ~ImageSegmenter() = default;
  /// What it is, e.g. "onnx yolov8-seg model.onnx (80 classes, 640x640)".
  virtual std::string describe() const = 0;
  /// The class names it reports.
  virtual const std::vector<std::string>& classes() const = 0;
  /// Segments one image; fails on an empty image or an error of the backend.
  virtual Result<ImageSegmentation> segment(const ColourImage& image) const = 0;
};

/// The output layouts the ONNX backend decodes.
enum class OnnxLayout {
  /// YOLOv8/YOLO11 instance segmentation (ultralytics `yolo export format=onnx` of a -seg
  /// model): output 1 x (4 + nc + nm) x N (box cx, cy, w, h in input pixels, nc class scores,
  /// nm mask coefficients) and output 1 x nm x mh x mw (mask prototypes over the input).
  kYoloSeg,
  /// YOLOv8/YOLO11 detection: output 1 x (4 + nc) x N; instances are box-only.
  kYoloDetect,
  /// Semantic segmentation: per-pixel class logits 1 x C x H x W; instances are the connected
  /// components of each class (8-connected) in the arg-max labels.
  kSemantic,
};

/// Parses "yolov8-seg", "yolov8" or "semantic".
Result<OnnxLayout> parseOnnxLayout(const std::string& name);
const char* onnxLayoutName(OnnxLayout layout);

/// Everything the ONNX backend needs; the server reads it from its configuration.
struct OnnxSegmenterOptions {
  std::string model_path;  ///< the .onnx file
  OnnxLayout layout = OnnxLayout::kYoloSeg;
  int input_width = 640;  ///< the model's input, pixels
  int input_height = 640;
  std::vector<std::string> classes;  ///< one name per model class, in the model's order
  float score_threshold = 0.25f;     ///< YOLO: lowest class score kept
  float nms_threshold = 0.45f;       ///< YOLO: IoU above which a box of the same class goes
  float mask_threshold = 0.5f;       ///< YOLO-seg: mask probability a pixel needs
  int max_instances = 100;           ///< kept per image, highest scores first
  int min_area_px = 1;               ///< instances with fewer mask pixels are dropped
  /// Semantic: classes that give no instances (the background).
  std::vector<std::string> ignore_classes{"background", "__background__"};
  /// Input normalization per RGB channel, on values in [0, 1]: (x - mean) / stddev. YOLO wants
  /// 0 and 1 (the defaults); torchvision's models want ImageNet's 0.485, 0.456, 0.406 and
  /// 0.229, 0.224, 0.225.
  float mean[3] = {0.0f, 0.0f, 0.0f};
  float stddev[3] = {1.0f, 1.0f, 1.0f};
};

/// Checks the options' values (not the file); the message names the field.
Status validate(const OnnxSegmenterOptions& options);

/// Loads the model and checks it: the file must be a readable ONNX model that OpenCV's DNN
/// module imports, it is run once on a blank image, and its outputs must have the layout's
/// shapes with as many classes as `options.classes` names. Every failure is an error saying
/// what was expected and what was found; nothing fails later for those reasons.
Result<std::unique_ptr<ImageSegmenter>> createOnnxSegmenter(const OnnxSegmenterOptions& options);

/// Sets the number of threads OpenCV (and so every DNN model) may use for one call; process
/// wide. 0 lets OpenCV choose.
void setImageSegmenterThreads(int threads);

/// The instance mask of an image segmentation, for the 3D segmentation: ids 1, 2, ... in the
/// order of `segmentation.instances`. Masked instances are painted lowest score first, so that
/// where masks overlap the pixel goes to the higher score; box-only instances keep their box.
InstanceMask toInstanceMask(const ImageSegmentation& segmentation);

}  // namespace semmap
