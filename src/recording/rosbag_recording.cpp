// ROS 1 bags through Debian's rosbag_storage, sensor_msgs and tf2: colour and depth images
// (raw or compressed), the camera info, and poses from /tf and /tf_static looked up with tf2's
// BufferCore at each image's stamp (or from a TUM-format ground-truth file). The first pass reads
// the bag's index, the camera info and the transforms; the images are read one frame at a time.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <set>

#include <geometry_msgs/TransformStamped.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <tf2/buffer_core.h>
#include <tf2/exceptions.h>
#include <tf2_msgs/TFMessage.h>

#include "recording_impl.h"
#include "semmap/geometry/transform.h"

namespace semmap::recording::detail {

namespace {

std::string stripSlash(std::string name) {
  while (!name.empty() && name.front() == '/') name.erase(name.begin());
  return name;
}

std::string stampText(const ros::Time& t) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6f", t.toSec());
  return buf;
}

Eigen::Isometry3d toIsometry(const geometry_msgs::Transform& t) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(t.rotation.w, t.rotation.x, t.rotation.y, t.rotation.z)
                   .normalized()
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(t.translation.x, t.translation.y, t.translation.z);
  return T;
}

// A decoded image message: raw (sensor_msgs/Image) or compressed (its bytes as sent).
struct ImageMessage {
  std::string frame_id;
  ros::Time stamp;
  int width = 0;              ///< of a raw image
  int height = 0;             ///< of a raw image
  Image8 colour;              ///< rgb8, bgr8 (as RGB) or mono8
  Image16 depth;              ///< 16UC1 or mono16
  std::vector<float> metres;  ///< 32FC1, row by row
  std::string compressed;     ///< JPEG or PNG bytes
};

Result<ImageMessage> readImage(const rosbag::MessageInstance& m) {
  ImageMessage out;
  const std::string where = m.getTopic() + " at " + stampText(m.getTime());
  if (auto c = m.instantiate<sensor_msgs::CompressedImage>()) {
    out.frame_id = stripSlash(c->header.frame_id);
    out.stamp = c->header.stamp;
    if (c->format.find("compressedDepth") != std::string::npos) {
      return makeError(ErrorCode::kUnsupported,
                       where + ": compressedDepth images are not read (only JPEG and PNG)");
    }
    if (c->format.find("jpeg") == std::string::npos && c->format.find("png") == std::string::npos &&
        c->format.find("jpg") == std::string::npos) {
      return makeError(ErrorCode::kUnsupported,
                       where + ": compressed format \"" + c->format + "\" is neither JPEG nor PNG");
    }
    out.compressed.assign(c->data.begin(), c->data.end());
    return out;
  }
  auto img = m.instantiate<sensor_msgs::Image>();
  if (!img) {
    return makeError(ErrorCode::kInvalidArgument,
                     where + ": a " + m.getDataType() +
                         ", not a sensor_msgs/Image or sensor_msgs/CompressedImage");
  }
  out.frame_id = stripSlash(img->header.frame_id);
  out.stamp = img->header.stamp;
  const int w = static_cast<int>(img->width);
  const int h = static_cast<int>(img->height);
  std::size_t bytes_per_pixel = 0;
  const std::string& e = img->encoding;
  if (e == "rgb8" || e == "bgr8") {
    bytes_per_pixel = 3;
  } else if (e == "mono8") {
    bytes_per_pixel = 1;
  } else if (e == "16UC1" || e == "mono16") {
    bytes_per_pixel = 2;
  } else if (e == "32FC1") {
    bytes_per_pixel = 4;
  } else {
    return makeError(
        ErrorCode::kUnsupported,
        where + ": encoding \"" + e + "\" (rgb8, bgr8, mono8, 16UC1 or 32FC1 are read)");
  }
  if (w < 1 || h < 1 || w > 4096 || h > 4096 || img->step < w * bytes_per_pixel ||
      img->data.size() < static_cast<std::size_t>(img->step) * static_cast<std::size_t>(h)) {
    return makeError(ErrorCode::kInvalidArgument, where + ": its size, step and data disagree");
  }
  if (img->is_bigendian && bytes_per_pixel > 1) {
    return makeError(ErrorCode::kUnsupported, where + ": big-endian images are not read");
  }
  out.width = w;
  out.height = h;
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  auto row = [&](int v) { return img->data.data() + static_cast<std::size_t>(v) * img->step; };
  if (bytes_per_pixel == 2) {
    out.depth = Image16{w, h, std::vector<std::uint16_t>(n)};
    for (int v = 0; v < h; ++v) {
      std::memcpy(out.depth.data.data() + static_cast<std::size_t>(v) * w, row(v),
                  static_cast<std::size_t>(w) * 2);
    }
  } else if (bytes_per_pixel == 4) {
    out.metres.resize(n);
    for (int v = 0; v < h; ++v) {
      std::memcpy(out.metres.data() + static_cast<std::size_t>(v) * w, row(v),
                  static_cast<std::size_t>(w) * 4);
    }
  } else {
    const int channels = static_cast<int>(bytes_per_pixel);
    out.colour = Image8{w, h, channels, std::vector<std::uint8_t>(n * bytes_per_pixel)};
    for (int v = 0; v < h; ++v) {
      std::uint8_t* to = out.colour.data.data() + static_cast<std::size_t>(v) * w * channels;
      std::memcpy(to, row(v), static_cast<std::size_t>(w) * channels);
      if (e == "bgr8") {
        for (int u = 0; u < w; ++u) std::swap(to[3 * u], to[3 * u + 2]);
      }
    }
  }
  return out;
}

// Nearest-neighbour resampling of an 8-bit image onto a width x height grid.
Image8 resample(const Image8& image, int width, int height) {
  if (image.width == width && image.height == height) return image;
  Image8 out{width, height, image.channels,
             std::vector<std::uint8_t>(static_cast<std::size_t>(width) * height * image.channels)};
  for (int v = 0; v < height; ++v) {
    const int vi = std::min(image.height - 1, (2 * v + 1) * image.height / (2 * height));
    for (int u = 0; u < width; ++u) {
      const int ui = std::min(image.width - 1, (2 * u + 1) * image.width / (2 * width));
      const auto from = image.data.begin() +
                        (static_cast<std::ptrdiff_t>(vi) * image.width + ui) * image.channels;
      std::copy(from, from + image.channels,
                out.data.begin() + (static_cast<std::ptrdiff_t>(v) * width + u) * image.channels);
    }
  }
  return out;
}

struct BagFrame {
  ros::Time colour_time;  ///< the messages' times in the bag's index
  ros::Time depth_time;
  std::size_t position = 0;
};

class RosbagRecording : public ListedRecording {
 public:
  RosbagRecording(std::unique_ptr<rosbag::Bag> bag, std::unique_ptr<tf2::BufferCore> tf,
                  std::map<std::string, std::string> parents, std::vector<StampedPose> trajectory,
                  std::vector<BagFrame> frames, PinholeIntrinsics K, std::string map_frame,
                  std::string camera_frame, RecordingOptions options, RecordingInfo info)
      : ListedRecording(std::move(info)),
        bag_(std::move(bag)),
        tf_(std::move(tf)),
        parents_(std::move(parents)),
        trajectory_(std::move(trajectory)),
        frames_(std::move(frames)),
        K_(K),
        map_frame_(std::move(map_frame)),
        camera_frame_(std::move(camera_frame)),
        options_(std::move(options)) {}

  /// Sets the frames the first pass found.
  void setFrames(std::vector<BagFrame> frames, RecordingInfo info) {
    frames_ = std::move(frames);
    info_ = std::move(info);
  }

  /// The dynamic edges from the map frame to `frame` at `stamp`, the bag's frame names kept,
  /// with base_footprint put under the map frame when the chain has none.
  Result<std::vector<FrameEdge>> edgesAt(const std::string& frame, const ros::Time& stamp) const {
    std::vector<FrameEdge> chain;
    if (!trajectory_.empty()) {
      auto pose = poseAt(trajectory_, stamp.toSec(), options_.max_stamp_gap_s);
      if (!pose) {
        return makeError(ErrorCode::kNotFound, "no ground-truth pose within " +
                                                   std::to_string(options_.max_stamp_gap_s) +
                                                   " s of " + stampText(stamp));
      }
      return cameraPoseEdges(*pose, info_.frame_names);
    }
    std::string child = frame;
    while (child != map_frame_) {
      const auto parent = parents_.find(child);
      if (parent == parents_.end() || chain.size() > 60) {
        return makeError(ErrorCode::kNotFound, "/tf has no chain from " + map_frame_ + " to " +
                                                   frame + " (it stops at " + child + ")");
      }
      try {
        const auto t = tf_->lookupTransform(parent->second, child, stamp);
        chain.push_back(FrameEdge{parent->second, child, toIsometry(t.transform), false});
      } catch (const tf2::TransformException& e) {
        return makeError(ErrorCode::kNotFound, "/tf " + parent->second + " -> " + child + " at " +
                                                   stampText(stamp) + ": " + e.what());
      }
      child = parent->second;
    }
    std::reverse(chain.begin(), chain.end());
    const bool has_base = std::any_of(chain.begin(), chain.end(), [&](const FrameEdge& e) {
      return e.child == info_.frame_names.base_footprint;
    });
    if (has_base || chain.empty()) return chain;
    // The session places the floor at base_footprint: under the camera, heading as it does.
    Eigen::Isometry3d T_map_sensor = Eigen::Isometry3d::Identity();
    for (const FrameEdge& e : chain) T_map_sensor = T_map_sensor * e.T_parent_child;
    const Eigen::Isometry3d T_map_base = splitCameraPose(T_map_sensor).first;
    FrameEdge base{map_frame_, info_.frame_names.base_footprint, T_map_base, false};
    chain.front().parent = info_.frame_names.base_footprint;
    chain.front().T_parent_child = T_map_base.inverse() * chain.front().T_parent_child;
    chain.insert(chain.begin(), base);
    return chain;
  }

 protected:
  Result<RecordedFrame> read(std::size_t position) override {
    try {
      return readBagFrame(frames_[position], info_.stamps_s[position]);
    } catch (const std::exception& e) {
      return makeError(ErrorCode::kIo, info_.path + ": " + e.what());
    }
  }

 private:
  Result<ImageMessage> messageAt(const std::string& topic, const ros::Time& t) {
    rosbag::View view(*bag_, rosbag::TopicQuery(topic), t, t);
    for (const rosbag::MessageInstance& m : view) return readImage(m);
    return makeError(ErrorCode::kNotFound, topic + " has no message at " + stampText(t));
  }

  Result<RecordedFrame> readBagFrame(const BagFrame& f, double stamp_s) {
    auto colour = messageAt(options_.colour_topic, f.colour_time);
    if (!colour) return colour.error();
    auto depth = messageAt(options_.depth_topic, f.depth_time);
    if (!depth) return depth.error();
    const std::string where = options_.depth_topic + " at " + stampText(f.depth_time);
    RecordedFrame out;
    // The stamp the first pass listed (the bag's record time of the colour image), so that
    // --resume finds the frames of a log among info().stamps_s; tf is looked up at the
    // image's own header stamp.
    out.stamp_s = stamp_s;
    out.source = options_.colour_topic + " at " + stampText(colour->stamp);
    out.intrinsics = K_;

    // Depth: a 16-bit PNG, millimetres for 16UC1, 1/5000 m for 32FC1 metres.
    Image16 units = std::move(depth->depth);
    out.depth_scale = 1000.0;
    if (!depth->compressed.empty()) {
      auto decoded = decodeGrey(depth->compressed);
      if (!decoded || decoded->bits != 16) {
        return makeError(ErrorCode::kInvalidArgument, where + ": not a 16-bit PNG");
      }
      units = std::move(*decoded);
    } else if (!depth->metres.empty()) {
      out.depth_scale = 5000.0;
      units =
          Image16{depth->width, depth->height, std::vector<std::uint16_t>(depth->metres.size())};
      for (std::size_t k = 0; k < depth->metres.size(); ++k) {
        const float z = depth->metres[k];
        const double d = std::isfinite(z) && z > 0.0f ? std::round(z * 5000.0) : 0.0;
        units.data[k] = d < 65536.0 ? static_cast<std::uint16_t>(d) : 0;
      }
    } else if (units.data.empty()) {
      return makeError(ErrorCode::kInvalidArgument, where + ": not a depth image (16UC1 or 32FC1)");
    }
    if (units.width != K_.width || units.height != K_.height) {
      return makeError(ErrorCode::kInvalidArgument,
                       where + ": " + std::to_string(units.width) + "x" +
                           std::to_string(units.height) + ", but the camera info says " +
                           std::to_string(K_.width) + "x" + std::to_string(K_.height));
    }
    auto depth_png = encodePng(units);
    if (!depth_png) return depth_png.error();
    out.depth = std::move(*depth_png);

    // Colour on the depth grid: as sent when the sizes agree, else by nearest neighbour.
    Image8 colour_image = std::move(colour->colour);
    if (!colour->compressed.empty()) {
      auto decoded = decodeColour(colour->compressed);
      if (!decoded) {
        return makeError(ErrorCode::kInvalidArgument,
                         out.source + ": cannot decode the compressed image");
      }
      if (decoded->width == K_.width && decoded->height == K_.height) {
        out.colour = std::move(colour->compressed);
      }
      colour_image = std::move(*decoded);
    }
    if (out.colour.empty()) {
      if (colour_image.data.empty()) {
        return makeError(ErrorCode::kInvalidArgument, out.source + ": not a colour image");
      }
      auto png = encodePng(resample(colour_image, K_.width, K_.height));
      if (!png) return png.error();
      out.colour = std::move(*png);
    }
    if (!colour->frame_id.empty() && colour->frame_id != camera_frame_ && trajectory_.empty()) {
      return makeError(ErrorCode::kInvalidArgument, out.source + ": frame_id " + colour->frame_id +
                                                        ", but the camera info's is " +
                                                        camera_frame_);
    }
    auto edges = edgesAt(camera_frame_, colour->stamp);
    if (!edges) return makeError(edges.error().code, out.source + ": " + edges.error().message);
    out.transforms = std::move(*edges);
    if (Status s = attachInstances(options_, stampText(colour->stamp), f.position, out); !s.ok()) {
      return s.error();
    }
    return out;
  }

  std::unique_ptr<rosbag::Bag> bag_;
  std::unique_ptr<tf2::BufferCore> tf_;
  std::map<std::string, std::string> parents_;  ///< child -> parent of /tf and /tf_static
  std::vector<StampedPose> trajectory_;
  std::vector<BagFrame> frames_;
  PinholeIntrinsics K_;
  std::string map_frame_;
  std::string camera_frame_;
  RecordingOptions options_;
};

Result<std::unique_ptr<Recording>> openBag(const std::string& file,
                                           const RecordingOptions& options) {
  if (Status s = checkMaskSource(options, "ROS bag"); !s.ok()) return s.error();
  auto bag = std::make_unique<rosbag::Bag>();
  bag->open(file, rosbag::bagmode::Read);

  // The topics must be there, each of one of the types read.
  std::map<std::string, std::string> types;
  {
    rosbag::View all(*bag);
    for (const rosbag::ConnectionInfo* c : all.getConnections()) types[c->topic] = c->datatype;
  }
  auto need = [&](const std::string& topic, std::set<std::string> allowed,
                  const char* flag) -> Status {
    const auto it = types.find(topic);
    if (it == types.end()) {
      std::string list;
      for (const auto& [t, type] : types)
        list += (list.empty() ? "" : ", ") + t + " (" + type + ")";
      return makeError(ErrorCode::kNotFound, file + " has no topic " + topic + " (" + flag +
                                                 "); it has " + (list.empty() ? "none" : list));
    }
    if (allowed.count(it->second) == 0) {
      return makeError(ErrorCode::kInvalidArgument,
                       file + ": topic " + topic + " holds " + it->second + " messages");
    }
    return Status();
  };
  const std::set<std::string> images = {"sensor_msgs/Image", "sensor_msgs/CompressedImage"};
  if (Status s = need(options.colour_topic, images, "--color"); !s.ok()) return s.error();
  if (Status s = need(options.depth_topic, images, "--depth"); !s.ok()) return s.error();
  if (Status s = need(options.camera_info_topic, {"sensor_msgs/CameraInfo"}, "--camera-info");
      !s.ok()) {
    return s.error();
  }

  // The camera: the first camera info.
  PinholeIntrinsics K;
  std::string camera_frame;
  {
    rosbag::View view(*bag, rosbag::TopicQuery(options.camera_info_topic));
    for (const rosbag::MessageInstance& m : view) {
      auto info = m.instantiate<sensor_msgs::CameraInfo>();
      if (!info) continue;
      K = PinholeIntrinsics{static_cast<int>(info->width),
                            static_cast<int>(info->height),
                            info->K[0],
                            info->K[4],
                            info->K[2],
                            info->K[5]};
      camera_frame = stripSlash(info->header.frame_id);
      if (Status s = K.validate(); !s.ok()) {
        return makeError(
            ErrorCode::kInvalidArgument,
            options.camera_info_topic + " at " + stampText(m.getTime()) + ": " + s.error().message);
      }
      break;
    }
  }
  if (camera_frame.empty() || !validFrameName(camera_frame)) {
    return makeError(ErrorCode::kInvalidArgument, options.camera_info_topic + ": frame_id \"" +
                                                      camera_frame + "\" is no valid frame name");
  }

  // The transforms, into tf2's buffer for the whole bag, and the tree's shape.
  const ros::Time begin = rosbag::View(*bag).getBeginTime();
  const ros::Time end = rosbag::View(*bag).getEndTime();
  auto tf = std::make_unique<tf2::BufferCore>(ros::Duration((end - begin).toSec() + 10.0));
  std::map<std::string, std::string> parents;
  std::vector<StampedPose> trajectory;
  if (!options.ground_truth_file.empty()) {
    auto t = readTrajectory(options.ground_truth_file);
    if (!t) return t.error();
    trajectory = std::move(*t);
  } else {
    rosbag::View view(*bag, rosbag::TopicQuery(std::vector<std::string>{"/tf", "/tf_static"}));
    for (const rosbag::MessageInstance& m : view) {
      auto msg = m.instantiate<tf2_msgs::TFMessage>();
      if (!msg) continue;
      const bool is_static = m.getTopic() == "/tf_static";
      for (geometry_msgs::TransformStamped t : msg->transforms) {
        t.header.frame_id = stripSlash(t.header.frame_id);
        t.child_frame_id = stripSlash(t.child_frame_id);
        if (!validFrameName(t.header.frame_id) || !validFrameName(t.child_frame_id)) {
          return makeError(ErrorCode::kInvalidArgument,
                           m.getTopic() + " at " + stampText(m.getTime()) +
                               ": invalid frame name \"" + t.header.frame_id + "\" or \"" +
                               t.child_frame_id + "\"");
        }
        parents[t.child_frame_id] = t.header.frame_id;
        tf->setTransform(t, "bag", is_static);
      }
    }
  }
  std::string map_frame = options.map_frame;
  if (map_frame.empty()) {
    std::set<std::string> known;
    for (const auto& [c, p] : parents) known.insert({c, p});
    map_frame = known.count("world") || !trajectory.empty() ? "world" : "map";
  }
  map_frame = stripSlash(map_frame);

  // The frames: each colour image with the depth image nearest in the index within the gap.
  std::vector<ros::Time> colour_times;
  std::vector<ros::Time> depth_times;
  {
    rosbag::View view(*bag, rosbag::TopicQuery(options.colour_topic));
    for (const rosbag::MessageInstance& m : view) colour_times.push_back(m.getTime());
  }
  {
    rosbag::View view(*bag, rosbag::TopicQuery(options.depth_topic));
    for (const rosbag::MessageInstance& m : view) depth_times.push_back(m.getTime());
  }
  std::sort(depth_times.begin(), depth_times.end());
  RecordingInfo info;
  info.format = RecordingFormat::kRosbag;
  info.path = file;
  info.has_masks = !options.instances_dir.empty() || !options.boxes_dir.empty();
  info.frame_names.map = map_frame;
  info.frame_names.sensor = camera_frame;
  if (Status s = validate(info.frame_names); !s.ok()) {
    return makeError(ErrorCode::kInvalidArgument, "the bag's frames: " + s.error().message);
  }
  auto recording = std::make_unique<RosbagRecording>(
      std::move(bag), std::move(tf), std::move(parents), std::move(trajectory),
      std::vector<BagFrame>{}, K, map_frame, camera_frame, options, info);
  std::vector<BagFrame> frames;
  std::string first_pose_problem;
  std::size_t with_pose = 0;
  for (std::size_t k = 0; k < colour_times.size(); ++k) {
    const ros::Time t = colour_times[k];
    auto it = std::lower_bound(depth_times.begin(), depth_times.end(), t);
    const ros::Time* best = nullptr;
    for (auto cand : {it, it == depth_times.begin() ? depth_times.end() : it - 1}) {
      if (cand == depth_times.end()) continue;
      if (!best || std::fabs((*cand - t).toSec()) < std::fabs((*best - t).toSec())) best = &*cand;
    }
    if (!best || std::fabs((*best - t).toSec()) > options.max_stamp_gap_s) {
      ++info.skipped_no_depth;
      continue;
    }
    // The pose at the index time; the image's own stamp is used when it is read.
    auto edges = recording->edgesAt(camera_frame, t);
    if (!edges) {
      if (first_pose_problem.empty()) first_pose_problem = edges.error().message;
      ++info.skipped_no_pose;
      continue;
    }
    if (with_pose++ % options.every != 0) {
      ++info.skipped_every;
      continue;
    }
    frames.push_back(BagFrame{t, *best, k});
    info.stamps_s.push_back(t.toSec());
  }
  if (frames.empty()) {
    return makeError(
        ErrorCode::kInvalidArgument,
        file + ": no frame of " + options.colour_topic + " has a depth image within " +
            std::to_string(options.max_stamp_gap_s) + " s and a pose" +
            (first_pose_problem.empty() ? "" : " (first: " + first_pose_problem + ")"));
  }
  info.frames = frames.size();
  recording->setFrames(std::move(frames), std::move(info));
  return std::unique_ptr<Recording>(recording.release());
}

}  // namespace

Result<std::unique_ptr<Recording>> openRosbag(const std::string& file,
                                              const RecordingOptions& options) {
  try {
    return openBag(file, options);
  } catch (const std::exception& e) {
    return makeError(ErrorCode::kInvalidArgument, file + ": " + e.what());
  }
}

}  // namespace semmap::recording::detail
