#pragma once
// Recorded RGB-D sequences in the layouts the field publishes, read through one streaming
// interface: the cabinet folder's own TUM layout, the TUM RGB-D benchmark as published, ScanNet's
// exported scenes and ROS 1 bags. openRecording() checks the whole recording first (its
// indexes, never every image) and reports the first problem with its file or topic and stamp;
// next() then reads one frame at a time as the parts POST /v1/sessions/{id}/frames takes.
// This module reads files and image codecs only (libpng, libjpeg, rosbag_storage), so that a
// client replaying recordings links no PCL, OpenCV or OctoMap; the library-level replay into a
// MappingSession is dataset/replay.h.

#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "semmap/core/result.h"
#include "semmap/geometry/camera.h"
#include "semmap/geometry/frame_tree.h"
#include "semmap/geometry/pose_noise.h"

namespace semmap::recording {

/// The layouts a recording can have.
enum class RecordingFormat {
  kTum,           ///< the cabinet folder's layout (raw_imgs/, TUM3.yaml, truth_cam_poses.txt)
  kTumBenchmark,  ///< rgb/, depth/, rgb.txt, depth.txt, groundtruth.txt as published
  kScanNet,       ///< color/, depth/, pose/, intrinsic/ of an exported ScanNet scene
  kRosbag,        ///< a ROS 1 bag file
};

/// The format's name on the command line: tum, tum-benchmark, scannet, rosbag.
std::string formatName(RecordingFormat format);
/// The format named `name` (see formatName); an unknown name is an error.
Result<RecordingFormat> parseFormat(const std::string& name);
/// The format of the folder or file at `path`, from the files it holds.
Result<RecordingFormat> detectFormat(const std::string& path);

/// How a recording is read; each field applies to the formats named.
struct RecordingOptions {
  std::optional<RecordingFormat> format;  ///< overrides detectFormat()
  std::string masks_dir;                  ///< tum: instance masks, default DIR/masks
  double frame_period_s = 1.0 / 30.0;     ///< tum: frame i has stamp i * frame_period_s
  /// tum-benchmark, rosbag: per frame an id PNG `<stamp>.png` with `<stamp>.json` (instance
  /// list), or `<stamp>.json` alone holding COCO RLE instances; <stamp> is the colour image's.
  std::string instances_dir;
  /// tum-benchmark, rosbag: box files NNNN_*.txt (`x y w h score`), NNNN the frame's position.
  std::string boxes_dir;
  std::string box_class = "object";  ///< the class of box-only instances
  /// tum-benchmark, rosbag: frames without masks are fine (the session has a 2D segmenter, or
  /// an empty map is wanted); otherwise opening refuses them.
  bool allow_empty = false;
  std::string camera_yaml;        ///< tum-benchmark: intrinsics (TUM3.yaml keys) over the folder's
  std::string association_file;   ///< tum-benchmark: `stamp rgb/.. stamp depth/..` lines
  double max_stamp_gap_s = 0.02;  ///< tum-benchmark, rosbag: colour-depth and pose matching
  std::size_t every = 1;          ///< scannet (and all): keep every N-th frame
  /// scannet: label-filt/ holds NYU40 ids (the tsv's nyu40id, named by nyu40class) instead of
  /// ScanNet ids (its id, named by category).
  bool nyu40_labels = false;
  std::string colour_topic = "/camera/rgb/image_color";       ///< rosbag
  std::string depth_topic = "/camera/depth/image";            ///< rosbag
  std::string camera_info_topic = "/camera/rgb/camera_info";  ///< rosbag
  std::string map_frame;          ///< rosbag: root of the pose chain; empty: `world` or `map`
  std::string ground_truth_file;  ///< rosbag: TUM-format poses instead of /tf
};

/// The format `options` name, else the one detectFormat() finds at `path`.
Result<RecordingFormat> formatOf(const std::string& path, const RecordingOptions& options);

/// What the first pass found.
struct RecordingInfo {
  RecordingFormat format = RecordingFormat::kTum;
  std::string path;
  std::size_t frames = 0;            ///< frames next() yields
  std::vector<double> stamps_s;      ///< their stamps (s), in order
  std::size_t skipped_no_pose = 0;   ///< no pose: no ground truth near, -inf, no tf chain
  std::size_t skipped_no_depth = 0;  ///< colour images without a depth image near in time
  std::size_t skipped_every = 0;     ///< left out by `every`
  bool has_masks = false;            ///< whether frames carry instances
  /// The frame names a session needs for these frames (the bag's own for a bag).
  FrameNames frame_names;
};

/// One frame, as the API's frame parts take it.
struct RecordedFrame {
  std::size_t position = 0;  ///< 0, 1, ... in the order next() yields
  double stamp_s = 0.0;
  std::string source;                 ///< the colour file, or topic and stamp
  PinholeIntrinsics intrinsics;       ///< of the depth grid, which the colour and masks share
  double depth_scale = 5000.0;        ///< depth PNG units per metre
  std::vector<FrameEdge> transforms;  ///< dynamic edges from the map to the sensor
  /// The frame's instances as the API's "instances" list takes them, a JSON array of objects
  /// with id, class and score, and a "box" ([x, y, w, h] pixels) or a COCO "rle" where the
  /// recording has one; passed on as recorded, and parsed where the frame is decoded.
  std::string instances_json = "[]";
  std::string colour;  ///< PNG or JPEG bytes
  std::string depth;   ///< 16-bit PNG bytes
  std::string masks;   ///< instance-id PNG bytes; empty without a mask
};

/// A recording opened and checked; yields its frames one at a time.
class Recording {
 public:
  virtual ~Recording() = default;
  /// What the first pass found.
  virtual const RecordingInfo& info() const = 0;
  /// The next frame, or nullopt after the last; fails on a file or message that cannot be read.
  virtual Result<std::optional<RecordedFrame>> next() = 0;
  /// Passes over the next frame without reading its images; false after the last.
  virtual Result<bool> skip() = 0;
};

/// Opens and checks the recording at `path` (a folder, or a .bag file).
Result<std::unique_ptr<Recording>> openRecording(const std::string& path,
                                                 const RecordingOptions& options = {});

/// A frame as the parts of POST /v1/sessions/{id}/frames (see proto/openapi.yaml).
struct FrameMessage {
  std::string meta;  ///< JSON
  std::string colour;
  std::string depth;
  std::string masks;  ///< empty when the frame has no mask
};

/// Pose uncertainty declared with every frame: a diagonal covariance.
struct DeclaredNoise {
  double sigma_m = 0.0;
  double sigma_rad = 0.0;
};

/// The covariance `noise` declares: sigma_m^2 on the translation, sigma_rad^2 on the rotation.
Covariance6d declaredCovariance(const DeclaredNoise& noise);

/// The frame's parts for POST /v1/sessions/{id}/frames, its pose declared with `noise`.
Result<FrameMessage> frameMessage(const RecordedFrame& frame, const DeclaredNoise& noise = {});

/// Reads the whole of a file.
Result<std::string> readFile(const std::string& path);

}  // namespace semmap::recording
