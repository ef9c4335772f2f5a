// The ONNX 2D segmenter on real ONNX files, written at the start of the run by
// tests/models/make_test_models.py with weights whose instances are known exactly, and loaded
// through createOnnxSegmenter as the server loads its models.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "semmap/segmentation/image_segmenter.h"
#include "test_util.h"

namespace semmap {
namespace {

class OnnxSegmenterTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::filesystem::path(test::uniqueTempDir("semmap-onnx-models"));
    const std::string cmd =
        std::string(SEMMAP_PYTHON3) + " " + SEMMAP_MODEL_SCRIPT + " " + dir_->string() + " 2>&1";
    built_ = std::system(cmd.c_str()) == 0;
  }
  static void TearDownTestSuite() {
    std::filesystem::remove_all(*dir_);
    delete dir_;
    dir_ = nullptr;
  }
  void SetUp() override {
    ASSERT_TRUE(built_) << "the test models could not be written: " << SEMMAP_PYTHON3
                        << " needs Debian's python3-onnx and python3-numpy "
                           "(scripts/install-deps.sh installs them)";
  }
  static std::string model(const std::string& name) { return (*dir_ / name).string(); }

  static OnnxSegmenterOptions yoloOptions(const std::string& file, OnnxLayout layout) {
    OnnxSegmenterOptions o;
    o.model_path = model(file);
    o.layout = layout;
    o.input_width = 64;
    o.input_height = 64;
    o.classes = {"cup", "bottle", "chair"};
    return o;
  }
  static OnnxSegmenterOptions semanticOptions() {
    OnnxSegmenterOptions o;
    o.model_path = model("semantic.onnx");
    o.layout = OnnxLayout::kSemantic;
    o.input_width = 12;
    o.input_height = 8;
    o.classes = {"background", "cup", "bottle"};
    return o;
  }

  static std::filesystem::path* dir_;
  static bool built_;
};

std::filesystem::path* OnnxSegmenterTest::dir_ = nullptr;
bool OnnxSegmenterTest::built_ = false;

ColourImage blackImage(int w, int h) {
  return ColourImage{w, h, std::vector<Rgb>(static_cast<std::size_t>(w) * h)};
}

void fill(ColourImage& img, int u0, int v0, int u1, int v1, Rgb c) {
  for (int v = v0; v <= v1; ++v) {
    for (int u = u0; u <= u1; ++u) img.pixels[static_cast<std::size_t>(v) * img.width + u] = c;
  }
}

void expectBox(const PixelBox& b, int u_min, int v_min, int u_max, int v_max) {
  EXPECT_EQ(b.u_min, u_min);
  EXPECT_EQ(b.v_min, v_min);
  EXPECT_EQ(b.u_max, u_max);
  EXPECT_EQ(b.v_max, v_max);
}

// Rows [first, last] of the box are inside the mask, the others outside.
void expectMaskRows(const ImageInstance& inst, int first, int last) {
  const int bw = inst.box.u_max - inst.box.u_min + 1;
  ASSERT_EQ(inst.mask.size(), static_cast<std::size_t>(bw) * (inst.box.v_max - inst.box.v_min + 1));
  for (int v = inst.box.v_min; v <= inst.box.v_max; ++v) {
    for (int u = inst.box.u_min; u <= inst.box.u_max; ++u) {
      const bool inside = v >= first && v <= last;
      ASSERT_EQ(inst.mask[static_cast<std::size_t>(v - inst.box.v_min) * bw + (u - inst.box.u_min)],
                inside ? 1 : 0)
          << inst.class_name << " at " << u << "," << v;
    }
  }
}

// The model's anchors (make_test_models.py, input 64 x 64) on a 128 x 64 image: scale 0.5 and
// 16 rows of letterbox above. Kept: cup 0.90 on input x 8..24, y 20..28 (image 16..48, 8..24);
// cup 0.85 on 36..44, 20..28 (72..88, 8..24); bottle 0.70 on 9..25, 20..28 (18..50, 8..24),
// whose mask is the prototype positive above input y 24, i.e. above image row 15.5; chair 0.60
// on 44..52, 36..44 (88..104, 40..56). Suppressed: cup 0.80 (IoU 0.88 with the first cup).
// Dropped: chair 0.20, below the score threshold.
TEST_F(OnnxSegmenterTest, YoloSegDecodesBoxesMasksAndSuppressesPerClass) {
  auto s = createOnnxSegmenter(yoloOptions("yolo_seg.onnx", OnnxLayout::kYoloSeg));
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_EQ((*s)->classes().size(), 3u);
  auto seg = (*s)->segment(blackImage(128, 64));
  ASSERT_TRUE(seg.ok()) << seg.error().message;
  EXPECT_EQ(seg->width, 128);
  EXPECT_EQ(seg->height, 64);
  ASSERT_EQ(seg->instances.size(), 4u);
  const auto& in = seg->instances;
  EXPECT_EQ(in[0].class_name, "cup");
  EXPECT_EQ(in[0].class_index, 0);
  EXPECT_FLOAT_EQ(in[0].score, 0.90f);
  expectBox(in[0].box, 16, 8, 47, 23);
  expectMaskRows(in[0], 8, 23);
  EXPECT_EQ(in[0].area(), 32u * 16u);

  EXPECT_EQ(in[1].class_name, "cup");
  EXPECT_FLOAT_EQ(in[1].score, 0.85f);
  expectBox(in[1].box, 72, 8, 87, 23);
  expectMaskRows(in[1], 8, 23);

  EXPECT_EQ(in[2].class_name, "bottle");
  EXPECT_EQ(in[2].class_index, 1);
  EXPECT_FLOAT_EQ(in[2].score, 0.70f);
  expectBox(in[2].box, 18, 8, 49, 23);
  expectMaskRows(in[2], 8, 15);
  EXPECT_EQ(in[2].area(), 32u * 8u);

  EXPECT_EQ(in[3].class_name, "chair");
  EXPECT_FLOAT_EQ(in[3].score, 0.60f);
  expectBox(in[3].box, 88, 40, 103, 55);
  expectMaskRows(in[3], 40, 55);
}

TEST_F(OnnxSegmenterTest, YoloThresholdsComeFromTheOptions) {
  OnnxSegmenterOptions o = yoloOptions("yolo_seg.onnx", OnnxLayout::kYoloSeg);
  o.score_threshold = 0.75f;  // drops the bottle and the chair
  o.nms_threshold = 0.9f;     // keeps the second cup (IoU 0.88)
  auto s = createOnnxSegmenter(o);
  ASSERT_TRUE(s.ok()) << s.error().message;
  auto seg = (*s)->segment(blackImage(128, 64));
  ASSERT_TRUE(seg.ok());
  ASSERT_EQ(seg->instances.size(), 3u);
  EXPECT_FLOAT_EQ(seg->instances[0].score, 0.90f);
  EXPECT_FLOAT_EQ(seg->instances[1].score, 0.85f);
  EXPECT_FLOAT_EQ(seg->instances[2].score, 0.80f);
  // Input x 9..25 of the suppressed cup: image 18..50.
  expectBox(seg->instances[2].box, 18, 8, 49, 23);
  o.max_instances = 1;
  auto one = createOnnxSegmenter(o);
  ASSERT_TRUE(one.ok());
  auto seg1 = (*one)->segment(blackImage(128, 64));
  ASSERT_TRUE(seg1.ok());
  ASSERT_EQ(seg1->instances.size(), 1u);
  EXPECT_FLOAT_EQ(seg1->instances[0].score, 0.90f);
}

TEST_F(OnnxSegmenterTest, YoloDetectGivesBoxOnlyInstances) {
  auto s = createOnnxSegmenter(yoloOptions("yolo_det.onnx", OnnxLayout::kYoloDetect));
  ASSERT_TRUE(s.ok()) << s.error().message;
  auto seg = (*s)->segment(blackImage(128, 64));
  ASSERT_TRUE(seg.ok()) << seg.error().message;
  ASSERT_EQ(seg->instances.size(), 4u);
  for (const ImageInstance& i : seg->instances) EXPECT_TRUE(i.mask.empty());
  expectBox(seg->instances[2].box, 18, 8, 49, 23);
  EXPECT_EQ(seg->instances[2].area(), 32u * 16u);

  // Box-only instances travel as boxes: the id mask stays empty, the detections hold the boxes.
  const InstanceMask mask = toInstanceMask(*seg);
  for (std::uint32_t id : mask.ids) EXPECT_EQ(id, 0u);
  ASSERT_EQ(mask.instances.size(), 4u);
  ASSERT_TRUE(mask.instances[0].box.has_value());
  const std::vector<Detection2D> dets = splitDetections(mask);
  ASSERT_EQ(dets.size(), 4u);
  EXPECT_TRUE(dets[0].box_only);
  EXPECT_EQ(dets[0].pixels.size(), 32u * 16u);
  EXPECT_EQ(dets[0].pixels.front(), 8 * 128 + 16);
  EXPECT_EQ(dets[0].pixels.back(), 23 * 128 + 47);
  expectBox(dets[3].box, 88, 40, 103, 55);
}

TEST_F(OnnxSegmenterTest, MasksBecomeAnIdMaskWhereTheHigherScoreWins) {
  auto s = createOnnxSegmenter(yoloOptions("yolo_seg.onnx", OnnxLayout::kYoloSeg));
  ASSERT_TRUE(s.ok());
  auto seg = (*s)->segment(blackImage(128, 64));
  ASSERT_TRUE(seg.ok());
  const InstanceMask mask = toInstanceMask(*seg);
  ASSERT_EQ(mask.instances.size(), 4u);
  EXPECT_EQ(mask.instances[2].class_name, "bottle");
  EXPECT_FALSE(mask.instances[2].box.has_value());
  std::vector<std::size_t> count(5, 0);
  for (std::uint32_t id : mask.ids) ++count[id];
  EXPECT_EQ(count[1], 32u * 16u);  // the first cup keeps its whole box
  EXPECT_EQ(count[2], 16u * 16u);
  EXPECT_EQ(count[3], 2u * 8u);  // the bottle keeps columns 48..49 of rows 8..15
  EXPECT_EQ(count[4], 16u * 16u);
  EXPECT_EQ(mask.ids[8 * 128 + 48], 3u);
  EXPECT_EQ(mask.ids[8 * 128 + 47], 1u);
}

// The semantic model's logits: background 0.5, cup 3R - 3G - 3B, bottle 2G - 3R - 3B, on a
// 12 x 8 input; the 24 x 16 image is halved exactly (its rectangles lie on even pixels).
TEST_F(OnnxSegmenterTest, SemanticGivesOneInstancePerConnectedComponent) {
  auto s = createOnnxSegmenter(semanticOptions());
  ASSERT_TRUE(s.ok()) << s.error().message;
  ColourImage img = blackImage(24, 16);
  fill(img, 2, 2, 5, 5, Rgb{255, 0, 0});        // cup A
  fill(img, 14, 8, 19, 13, Rgb{255, 0, 0});     // cup B
  fill(img, 8, 10, 11, 13, Rgb{0, 255, 0});     // bottle
  fill(img, 20, 0, 23, 3, Rgb{255, 255, 255});  // white: background
  auto seg = (*s)->segment(img);
  ASSERT_TRUE(seg.ok()) << seg.error().message;
  ASSERT_EQ(seg->instances.size(), 3u);
  const double e = std::exp(1.0);
  const double p_cup = std::pow(e, 3) / (std::pow(e, 0.5) + std::pow(e, 3) + std::pow(e, -3));
  const double p_bottle = std::pow(e, 2) / (std::pow(e, 0.5) + std::pow(e, 2) + std::pow(e, -3));
  const auto& in = seg->instances;
  EXPECT_EQ(in[0].class_name, "cup");
  EXPECT_EQ(in[0].class_index, 1);
  EXPECT_NEAR(in[0].score, p_cup, 1e-6);
  expectBox(in[0].box, 2, 2, 5, 5);
  expectMaskRows(in[0], 2, 5);
  EXPECT_EQ(in[1].class_name, "cup");
  expectBox(in[1].box, 14, 8, 19, 13);
  expectMaskRows(in[1], 8, 13);
  EXPECT_EQ(in[2].class_name, "bottle");
  EXPECT_NEAR(in[2].score, p_bottle, 1e-6);
  expectBox(in[2].box, 8, 10, 11, 13);
  expectMaskRows(in[2], 10, 13);

  // An L-shaped region is one instance whose mask is not its box.
  ColourImage l = blackImage(24, 16);
  fill(l, 2, 2, 3, 11, Rgb{255, 0, 0});
  fill(l, 2, 10, 13, 11, Rgb{255, 0, 0});
  auto seg_l = (*s)->segment(l);
  ASSERT_TRUE(seg_l.ok());
  ASSERT_EQ(seg_l->instances.size(), 1u);
  expectBox(seg_l->instances[0].box, 2, 2, 13, 11);
  EXPECT_EQ(seg_l->instances[0].area(), 2u * 10u + 10u * 2u);

  // min_area_px drops the small components.
  OnnxSegmenterOptions o = semanticOptions();
  o.min_area_px = 17;
  auto big = createOnnxSegmenter(o);
  ASSERT_TRUE(big.ok());
  auto seg_big = (*big)->segment(img);
  ASSERT_TRUE(seg_big.ok());
  ASSERT_EQ(seg_big->instances.size(), 1u);
  expectBox(seg_big->instances[0].box, 14, 8, 19, 13);
}

TEST_F(OnnxSegmenterTest, MissingUnreadableAndMisfitModelsFailAtLoadWithTheReason) {
  OnnxSegmenterOptions o = yoloOptions("no-such-model.onnx", OnnxLayout::kYoloSeg);
  auto missing = createOnnxSegmenter(o);
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.error().code, ErrorCode::kNotFound);
  EXPECT_NE(missing.error().message.find("no such file"), std::string::npos);

  o.model_path = model("garbage.onnx");
  auto garbage = createOnnxSegmenter(o);
  ASSERT_FALSE(garbage.ok());
  EXPECT_NE(garbage.error().message.find("cannot read it as an ONNX model"), std::string::npos)
      << garbage.error().message;

  o.model_path = (*dir_).string();  // a folder
  EXPECT_FALSE(createOnnxSegmenter(o).ok());

  // A semantic model where a YOLO-seg one is expected.
  o.model_path = model("semantic.onnx");
  o.input_width = 12;
  o.input_height = 8;
  auto semantic_as_yolo = createOnnxSegmenter(o);
  ASSERT_FALSE(semantic_as_yolo.ok());
  EXPECT_NE(semantic_as_yolo.error().message.find("needs two outputs"), std::string::npos)
      << semantic_as_yolo.error().message;

  // A detection model where masks are expected: no prototypes.
  auto det_as_seg = createOnnxSegmenter(yoloOptions("yolo_det.onnx", OnnxLayout::kYoloSeg));
  ASSERT_FALSE(det_as_seg.ok());
  EXPECT_NE(det_as_seg.error().message.find("1 x nm x mh x mw"), std::string::npos);

  // Class lists that do not fit the outputs.
  OnnxSegmenterOptions two = yoloOptions("yolo_seg.onnx", OnnxLayout::kYoloSeg);
  two.classes = {"cup", "bottle"};
  auto wrong_yolo = createOnnxSegmenter(two);
  ASSERT_FALSE(wrong_yolo.ok());
  EXPECT_NE(wrong_yolo.error().message.find("3 classes, but the configuration names 2"),
            std::string::npos)
      << wrong_yolo.error().message;
  OnnxSegmenterOptions four = semanticOptions();
  four.classes.push_back("chair");
  auto wrong_semantic = createOnnxSegmenter(four);
  ASSERT_FALSE(wrong_semantic.ok());
  EXPECT_NE(wrong_semantic.error().message.find("has 3 classes, but the configuration names 4"),
            std::string::npos)
      << wrong_semantic.error().message;

  // The seg model read as a detector: 9 rows are not 4 + 3.
  auto seg_as_det = createOnnxSegmenter(yoloOptions("yolo_seg.onnx", OnnxLayout::kYoloDetect));
  ASSERT_FALSE(seg_as_det.ok());
  EXPECT_NE(seg_as_det.error().message.find("9 rows"), std::string::npos)
      << seg_as_det.error().message;
}

TEST_F(OnnxSegmenterTest, OptionsAreCheckedBeforeTheModelIsRead) {
  OnnxSegmenterOptions o = yoloOptions("yolo_seg.onnx", OnnxLayout::kYoloSeg);
  EXPECT_TRUE(validate(o).ok());
  for (auto change : std::vector<void (*)(OnnxSegmenterOptions&)>{
           [](OnnxSegmenterOptions& x) { x.model_path.clear(); },
           [](OnnxSegmenterOptions& x) { x.classes.clear(); },
           [](OnnxSegmenterOptions& x) { x.classes.push_back(""); },
           [](OnnxSegmenterOptions& x) { x.input_width = 4; },
           [](OnnxSegmenterOptions& x) { x.score_threshold = 1.5f; },
           [](OnnxSegmenterOptions& x) { x.nms_threshold = -0.1f; },
           [](OnnxSegmenterOptions& x) { x.mask_threshold = 1.0f; },
           [](OnnxSegmenterOptions& x) { x.max_instances = 0; },
           [](OnnxSegmenterOptions& x) { x.stddev[1] = 0.0f; },
       }) {
    OnnxSegmenterOptions bad = o;
    change(bad);
    EXPECT_FALSE(validate(bad).ok());
    EXPECT_FALSE(createOnnxSegmenter(bad).ok());
  }
  EXPECT_TRUE(parseOnnxLayout("yolov8-seg").ok());
  EXPECT_EQ(*parseOnnxLayout("semantic"), OnnxLayout::kSemantic);
  EXPECT_FALSE(parseOnnxLayout("yolov5").ok());
}

TEST_F(OnnxSegmenterTest, ABadImageIsAnError) {
  auto s = createOnnxSegmenter(semanticOptions());
  ASSERT_TRUE(s.ok());
  EXPECT_FALSE((*s)->segment(ColourImage{}).ok());
  ColourImage short_image = blackImage(24, 16);
  short_image.pixels.pop_back();
  EXPECT_FALSE((*s)->segment(short_image).ok());
}

}  // namespace
}  // namespace semmap
