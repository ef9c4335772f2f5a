// Recordings of the synthetic demo scene written in each layout the readers take (file names
// and encodings as the datasets publish them; the bag through rosbag's own C++ API), replayed
// through MappingSession and compared with the same scene in the cabinet folder's layout.
#include "semmap/dataset/replay.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <random>
#include <set>
#include <sstream>

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <geometry_msgs/TransformStamped.h>
#include <gtest/gtest.h>
#include <pcl/PolygonMesh.h>
#include <pcl/conversions.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>
#include <rosbag/bag.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <tf2_msgs/TFMessage.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "semmap/eval/exp1.h"
#include "semmap/eval/map_eval.h"
#include "semmap/eval/scannet_truth.h"
#include "semmap/segmentation/decode.h"
#include "semmap/sim/scene.h"
#include "test_util.h"

using namespace semmap;
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr int kFrames = 6;
constexpr double kStart_s = 1305031102.0;  // a stamp of the benchmark's own era
constexpr double kPeriod_s = 0.2;
const Eigen::Vector3d kTarget_W(0.0, 1.2, 0.3);

// The camera on an arc around the scene, at any time: one radian over the recording.
Eigen::Isometry3d cameraAt(double stamp_s) {
  const double a = -M_PI / 2 - 0.5 + (stamp_s - kStart_s) / (kPeriod_s * (kFrames - 1));
  return sim::lookAt(kTarget_W + Eigen::Vector3d(3.0 * std::cos(a), 3.0 * std::sin(a), 1.0),
                     kTarget_W);
}

sim::RenderOptions exactRender(const PinholeIntrinsics& K) {
  sim::RenderOptions r;
  r.intrinsics = K;
  r.depth_noise = false;  // the layouts, not the noise, should differ
  r.flying_pixel_share = 0.0;
  return r;
}

cv::Mat bgrOf(const ColourImage& c) {
  cv::Mat m(c.height, c.width, CV_8UC3);
  for (int v = 0; v < c.height; ++v) {
    for (int u = 0; u < c.width; ++u) {
      const Rgb& p = c.pixels[static_cast<std::size_t>(v) * c.width + u];
      m.at<cv::Vec3b>(v, u) = cv::Vec3b(p.b, p.g, p.r);
    }
  }
  return m;
}

cv::Mat depthUnits(const DepthImage& d, double per_m) {
  cv::Mat m(d.height, d.width, CV_16UC1, cv::Scalar(0));
  for (int k = 0; k < d.width * d.height; ++k) {
    const float z = d.depth_m[static_cast<std::size_t>(k)];
    if (std::isfinite(z) && z > 0) {
      m.at<std::uint16_t>(k / d.width, k % d.width) =
          static_cast<std::uint16_t>(std::lround(z * per_m));
    }
  }
  return m;
}

cv::Mat idsOf(const std::vector<std::uint32_t>& ids, int w, int h, int type) {
  cv::Mat m(h, w, type, cv::Scalar(0));
  for (int k = 0; k < w * h; ++k) {
    const auto id = ids[static_cast<std::size_t>(k)];
    if (type == CV_8UC1) m.at<std::uint8_t>(k / w, k % w) = static_cast<std::uint8_t>(id);
    if (type == CV_16UC1) m.at<std::uint16_t>(k / w, k % w) = static_cast<std::uint16_t>(id);
  }
  return m;
}

std::string stampName(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6f", s);
  return buf;
}

void writeText(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }

std::string poseLine(double stamp, const Eigen::Isometry3d& T) {
  const Eigen::Quaterniond q(T.rotation());
  char buf[256];
  std::snprintf(buf, sizeof buf, "%.6f %.6f %.6f %.6f %.9f %.9f %.9f %.9f\n", stamp,
                T.translation().x(), T.translation().y(), T.translation().z(), q.x(), q.y(), q.z(),
                q.w());
  return buf;
}

std::string instanceList(const sim::Scene& scene) {
  json list = json::array();
  for (const auto& o : scene.objects)
    list.push_back({{"id", o.id}, {"class", o.class_name}, {"score", 0.9}});
  return list.dump();
}

// What a run of the semmap-eval program gave.
struct EvalRun {
  int code = -1;
  std::string out, err;
};

// Runs `semmap-eval args...` to its end, its output into files of a folder of its own.
EvalRun runSemmapEval(const std::vector<std::string>& args) {
  const fs::path dir = test::uniqueTempDir("semmap-eval-run");
  fs::create_directories(dir);
  const pid_t pid = ::fork();
  if (pid == 0) {
    std::vector<std::string> argv = {SEMMAP_EVAL_PATH};
    argv.insert(argv.end(), args.begin(), args.end());
    std::vector<char*> c;
    for (auto& a : argv) c.push_back(a.data());
    c.push_back(nullptr);
    const int out = ::open((dir / "out").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int err = ::open((dir / "err").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(out, 1);
    ::dup2(err, 2);
    ::execv(c[0], c.data());
    ::_exit(127);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  EvalRun r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  auto slurp = [](const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::stringstream text;
    text << in.rdbuf();
    return text.str();
  };
  r.out = slurp(dir / "out");
  r.err = slurp(dir / "err");
  fs::remove_all(dir);
  return r;
}

// The objects of a map: class and centroid.
struct Found {
  std::string class_name;
  Eigen::Vector3f centroid;
};

Result<std::vector<Found>> mapOf(const std::string& path,
                                 const recording::RecordingOptions& options,
                                 dataset::ReplaySummary* summary = nullptr) {
  auto rec = recording::openRecording(path, options);
  if (!rec) return rec.error();
  SessionConfig config;
  config.frames = (*rec)->info().frame_names;
  auto session = MappingSession::create(config);
  if (!session) return session.error();
  auto s = dataset::replayRecording(path, options, **session);
  if (!s) return s.error();
  if (summary) *summary = *s;
  std::vector<Found> out;
  for (const auto& o : (*session)->objects().objects()) out.push_back({o.class_name, o.centroid});
  return out;
}

// Every object of `expected` has one of its class in `actual` within tolerance_m, one to one.
void expectSameObjects(const std::vector<Found>& expected, const std::vector<Found>& actual,
                       double tolerance_m) {
  ASSERT_GE(expected.size(), 5u) << "the reference map is too small to compare";
  EXPECT_EQ(actual.size(), expected.size());
  std::vector<bool> used(actual.size(), false);
  double worst = 0.0;
  for (const Found& e : expected) {
    double best = 1e9;
    std::size_t best_k = actual.size();
    for (std::size_t k = 0; k < actual.size(); ++k) {
      if (used[k] || actual[k].class_name != e.class_name) continue;
      const double d = (actual[k].centroid - e.centroid).norm();
      if (d < best) best = d, best_k = k;
    }
    ASSERT_LT(best_k, actual.size()) << "no " << e.class_name << " near " << e.centroid.transpose();
    used[best_k] = true;
    worst = std::max(worst, best);
    EXPECT_LT(best, tolerance_m) << e.class_name << " at " << e.centroid.transpose();
  }
  std::cout << "  compared " << expected.size() << " objects, largest centroid offset "
            << worst * 1000.0 << " mm\n";
}

// The recordings, written once for the whole suite.
class RecordingTest : public ::testing::Test {
 protected:
  // Each recording is written when a test first needs it: CTest runs every test in a process
  // of its own.
  static void SetUpTestSuite() {
    root_ = new fs::path(test::uniqueTempDir("semmap-recordings"));
    scene_ = new sim::Scene(sim::demoScene());
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> jitter(-0.004, 0.004);
    for (int k = 0; k < kFrames; ++k) {
      colour_stamps_.push_back(kStart_s + kPeriod_s * k + jitter(rng));
      poses_.push_back(cameraAt(colour_stamps_.back()));
    }
    exact_.dilate_px = 0;
  }

  static const PinholeIntrinsics& fr3() {
    static const PinholeIntrinsics K{640, 480, 535.4, 539.2, 320.1, 247.6};
    return K;
  }

  static const std::vector<sim::RenderedFrame>& renders() {
    if (renders_.empty()) {
      for (int k = 0; k < kFrames; ++k) {
        renders_.push_back(sim::renderFrame(*scene_, poses_[k], exactRender(fr3()), 1));
      }
    }
    return renders_;
  }

  static std::string once(const char* name, void (*write)()) {
    const fs::path p = *root_ / name;
    if (!fs::exists(p)) write();
    return p.string();
  }
  static std::string tumDir() {
    return once("tum", [] {
      ASSERT_TRUE(sim::writeSequence((*root_ / "tum").string(), *scene_, poses_, exactRender(fr3()),
                                     exact_, 1)
                      .ok());
    });
  }
  static std::string benchmarkDir() {
    writeInstances();
    return once("rgbd_dataset_freiburg3_synthetic", writeBenchmark);
  }
  static std::string bagPath() {
    writeInstances();
    return once("synthetic.bag", writeBag);
  }
  static std::string scanNetDir() { return once("scene0000_00", writeScanNet); }

  static void TearDownTestSuite() {
    fs::remove_all(*root_);
    delete root_;
    delete scene_;
  }

  // Per frame an id PNG and its instance list, named by the colour stamp.
  static void writeInstances() {
    const fs::path dir = *root_ / "instances";
    if (fs::exists(dir)) return;
    fs::create_directories(dir);
    for (int k = 0; k < kFrames; ++k) {
      const auto& r = renders()[k];
      const std::string stem = stampName(colour_stamps_[k]);
      cv::imwrite((dir / (stem + ".png")).string(),
                  idsOf(r.gt_ids, r.colour.width, r.colour.height, CV_16UC1));
      writeText(dir / (stem + ".json"), instanceList(*scene_));
    }
  }

  // rgb/ and depth/ named by stamp, depth a few ms off the colour, 100 Hz ground truth.
  static void writeBenchmark() {
    const fs::path dir = *root_ / "rgbd_dataset_freiburg3_synthetic";
    fs::create_directories(dir / "rgb");
    fs::create_directories(dir / "depth");
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> jitter(-0.012, 0.012);
    std::string rgb = "# color images\n# file: 'synthetic.bag'\n# timestamp filename\n";
    std::string depth = "# depth maps\n# file: 'synthetic.bag'\n# timestamp filename\n";
    for (int k = 0; k < kFrames; ++k) {
      const std::string c = stampName(colour_stamps_[k]);
      const std::string d = stampName(colour_stamps_[k] + jitter(rng));
      cv::imwrite((dir / "rgb" / (c + ".png")).string(), bgrOf(renders()[k].colour));
      cv::imwrite((dir / "depth" / (d + ".png")).string(), depthUnits(renders()[k].depth, 5000.0));
      rgb += c + " rgb/" + c + ".png\n";
      depth += d + " depth/" + d + ".png\n";
    }
    writeText(dir / "rgb.txt", rgb);
    writeText(dir / "depth.txt", depth);
    std::string gt = "# ground truth trajectory\n# timestamp tx ty tz qx qy qz qw\n";
    std::uniform_real_distribution<double> gt_jitter(-0.001, 0.001);
    for (double t = kStart_s - 0.05; t < colour_stamps_.back() + 0.05; t += 0.01) {
      const double s = t + gt_jitter(rng);
      gt += poseLine(s, cameraAt(s));
    }
    writeText(dir / "groundtruth.txt", gt);
  }

  // The chain world -> kinect (100 Hz on /tf) -> openni_camera (/tf_static) ->
  // openni_rgb_optical_frame (30 Hz on /tf); raw and compressed colour, depth in m and mm.
  static void writeBag() {
    rosbag::Bag bag;
    bag.open((*root_ / "synthetic.bag").string(), rosbag::bagmode::Write);
    Eigen::Isometry3d T_kinect_camera = Eigen::Isometry3d::Identity();
    T_kinect_camera.translate(Eigen::Vector3d(0.05, -0.02, 0.1));
    T_kinect_camera.rotate(Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitZ()));
    Eigen::Isometry3d T_camera_optical = Eigen::Isometry3d::Identity();
    T_camera_optical.linear() << 0, 0, 1, -1, 0, 0, 0, -1, 0;  // REP 103 optical axes
    auto stamped = [](const std::string& parent, const std::string& child,
                      const Eigen::Isometry3d& T, double s) {
      geometry_msgs::TransformStamped t;
      t.header.stamp = ros::Time(s);
      t.header.frame_id = parent;
      t.child_frame_id = child;
      const Eigen::Quaterniond q(T.rotation());
      t.transform.translation.x = T.translation().x();
      t.transform.translation.y = T.translation().y();
      t.transform.translation.z = T.translation().z();
      t.transform.rotation.x = q.x();
      t.transform.rotation.y = q.y();
      t.transform.rotation.z = q.z();
      t.transform.rotation.w = q.w();
      return t;
    };
    tf2_msgs::TFMessage static_tf;
    static_tf.transforms.push_back(
        stamped("/kinect", "/openni_camera", T_kinect_camera, kStart_s - 0.1));
    bag.write("/tf_static", ros::Time(kStart_s - 0.1), static_tf);
    const Eigen::Isometry3d T_kinect_optical = T_kinect_camera * T_camera_optical;
    for (double t = kStart_s - 0.05; t < colour_stamps_.back() + 0.05; t += 0.01) {
      tf2_msgs::TFMessage m;
      m.transforms.push_back(
          stamped("/world", "/kinect", cameraAt(t) * T_kinect_optical.inverse(), t));
      if (std::lround((t - kStart_s) * 100) % 3 == 0) {
        m.transforms.push_back(
            stamped("/openni_camera", "/openni_rgb_optical_frame", T_camera_optical, t));
      }
      bag.write("/tf", ros::Time(t), m);
    }
    std::mt19937 rng(13);
    std::uniform_real_distribution<double> jitter(-0.008, 0.008);
    for (int k = 0; k < kFrames; ++k) {
      const auto& r = renders()[k];
      const double s = colour_stamps_[k];
      const int w = r.colour.width;
      const int h = r.colour.height;
      std_msgs::Header header;
      header.stamp = ros::Time(s);
      header.frame_id = "/openni_rgb_optical_frame";
      sensor_msgs::CameraInfo info;
      info.header = header;
      info.width = static_cast<std::uint32_t>(w);
      info.height = static_cast<std::uint32_t>(h);
      info.K = {535.4, 0, 320.1, 0, 539.2, 247.6, 0, 0, 1};
      bag.write("/camera/rgb/camera_info", header.stamp, info);
      sensor_msgs::Image colour;
      colour.header = header;
      colour.width = info.width;
      colour.height = info.height;
      colour.encoding = "rgb8";
      colour.step = static_cast<std::uint32_t>(3 * w);
      for (const Rgb& p : r.colour.pixels) colour.data.insert(colour.data.end(), {p.r, p.g, p.b});
      bag.write("/camera/rgb/image_color", header.stamp, colour);
      sensor_msgs::CompressedImage png;
      png.header = header;
      png.format = "rgb8; png compressed bgr8";
      cv::imencode(".png", bgrOf(r.colour), png.data);
      bag.write("/camera/rgb/image_color/compressed", header.stamp, png);
      std_msgs::Header depth_header = header;
      depth_header.stamp = ros::Time(s + jitter(rng));
      sensor_msgs::Image metres;
      metres.header = depth_header;
      metres.width = info.width;
      metres.height = info.height;
      metres.encoding = "32FC1";
      metres.step = static_cast<std::uint32_t>(4 * w);
      metres.data.resize(static_cast<std::size_t>(4 * w * h));
      std::vector<float> z(r.depth.depth_m);
      for (float& v : z) v = std::isfinite(v) ? v : std::nanf("");
      std::memcpy(metres.data.data(), z.data(), metres.data.size());
      bag.write("/camera/depth/image", depth_header.stamp, metres);
      sensor_msgs::Image mm;
      mm.header = depth_header;
      mm.width = info.width;
      mm.height = info.height;
      mm.encoding = "16UC1";
      mm.step = static_cast<std::uint32_t>(2 * w);
      const cv::Mat units = depthUnits(r.depth, 1000.0);
      mm.data.assign(units.datastart, units.dataend);
      bag.write("/camera/depth/image_raw", depth_header.stamp, mm);
    }
    bag.close();
  }

  // An exported ScanNet scene: 1296x968 JPEG colour and instance masks at the colour camera's
  // grid, 640x480 depth in mm at the depth camera's, one frame with ScanNet's -inf pose, and the
  // label tsv; beside it the same frames in the cabinet layout at the depth camera's grid.
  static void writeScanNet() {
    const auto& poses = poses_;
    const PinholeIntrinsics K_colour{1296, 968, 1169.6, 1167.1, 647.8, 483.8};
    const PinholeIntrinsics K_depth{640, 480, 577.6, 578.7, 318.9, 238.5};
    ASSERT_TRUE(sim::writeSequence((*root_ / "tum-depth-grid").string(), *scene_, poses,
                                   exactRender(K_depth), exact_, 1)
                    .ok());
    const fs::path dir = *root_ / "scene0000_00";
    for (const char* sub : {"color", "depth", "pose", "intrinsic", "instance-filt", "label-filt"}) {
      fs::create_directories(dir / sub);
    }
    auto matrix = [](const Eigen::Matrix4d& m) {
      std::string out;
      char buf[64];
      for (int r = 0; r < 4; ++r) {
        for (int c = 0; c < 4; ++c) {
          std::snprintf(buf, sizeof buf, c < 3 ? "%.9f " : "%.9f\n", m(r, c));
          out += buf;
        }
      }
      return out;
    };
    auto intrinsic = [&](const PinholeIntrinsics& K) {
      Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
      m(0, 0) = K.fx;
      m(1, 1) = K.fy;
      m(0, 2) = K.cx;
      m(1, 2) = K.cy;
      return matrix(m);
    };
    writeText(dir / "intrinsic" / "intrinsic_color.txt", intrinsic(K_colour));
    writeText(dir / "intrinsic" / "intrinsic_depth.txt", intrinsic(K_depth));
    // ScanNet ids and categories; several are not COCO's names but map to them.
    const std::map<std::string, std::pair<int, std::string>> labels = {
        {"cabinet", {3, "cabinet"}},  {"oven", {20, "stove"}},
        {"tv", {30, "television"}},   {"chair", {2, "chair"}},
        {"cup", {40, "mug"}},         {"bottle", {41, "bottle"}},
        {"box", {26, "box"}},         {"picture frame", {21, "picture frame"}},
        {"suitcase", {50, "luggage"}}};
    std::string tsv = "id\traw_category\tcategory\tcount\tnyu40id\tnyu40class\n";
    for (const auto& [name, label] : labels) {
      tsv += std::to_string(label.first) + "\t" + label.second + "s\t" + label.second + "\t10\t" +
             std::to_string(label.first) + "\totherprop\n";
    }
    tsv += "101\twall\twall\t10\t101\twall\n102\tfloor\tfloor\t10\t102\tfloor\n";
    writeText(dir / "scannetv2-labels.combined.tsv", tsv);
    writeScanNetAnnotation(dir, labels);
    std::map<std::uint32_t, int> label_of;
    for (const auto& o : scene_->objects) label_of[o.id] = labels.at(o.class_name).first;
    int n = 0;
    for (int k = 0; k < kFrames; ++k, ++n) {
      if (n == 3) {
        // Lost tracking: ScanNet writes the pose as -inf; the images are there.
        fs::copy_file(dir / "color" / "2.jpg", dir / "color" / "3.jpg");
        fs::copy_file(dir / "depth" / "2.png", dir / "depth" / "3.png");
        fs::copy_file(dir / "instance-filt" / "2.png", dir / "instance-filt" / "3.png");
        fs::copy_file(dir / "label-filt" / "2.png", dir / "label-filt" / "3.png");
        std::string inf;
        for (int r = 0; r < 4; ++r) inf += "-inf -inf -inf -inf\n";
        writeText(dir / "pose" / "3.txt", inf);
        ++n;
      }
      const std::string name = std::to_string(n);
      const auto colour = sim::renderFrame(*scene_, poses[k], exactRender(K_colour), 1);
      const auto depth = sim::renderFrame(*scene_, poses[k], exactRender(K_depth), 1);
      cv::imwrite((dir / "color" / (name + ".jpg")).string(), bgrOf(colour.colour),
                  {cv::IMWRITE_JPEG_QUALITY, 95});
      cv::imwrite((dir / "depth" / (name + ".png")).string(), depthUnits(depth.depth, 1000.0));
      writeText(dir / "pose" / (name + ".txt"), matrix(poses[k].matrix()));
      cv::imwrite((dir / "instance-filt" / (name + ".png")).string(),
                  idsOf(colour.gt_ids, K_colour.width, K_colour.height, CV_8UC1));
      std::vector<std::uint32_t> label_ids(colour.gt_ids.size(), 0);
      for (std::size_t p = 0; p < label_ids.size(); ++p) {
        if (colour.gt_ids[p] != 0)
          label_ids[p] = static_cast<std::uint32_t>(label_of[colour.gt_ids[p]]);
      }
      cv::imwrite((dir / "label-filt" / (name + ".png")).string(),
                  idsOf(label_ids, K_colour.width, K_colour.height, CV_16UC1));
    }
  }

  // The true axis-aligned box of a scene object: its bounding box's corners in the world.
  static Aabb trueBox(const sim::SceneObject& o) {
    Aabb box;
    const Eigen::Matrix3d R = Eigen::AngleAxisd(o.yaw_rad, Eigen::Vector3d::UnitZ()).matrix();
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3d h((c & 1) ? o.half_extents_m.x() : -o.half_extents_m.x(),
                              (c & 2) ? o.half_extents_m.y() : -o.half_extents_m.y(),
                              (c & 4) ? o.half_extents_m.z() : -o.half_extents_m.z());
      box.extend((o.centre_W + R * (o.box_centre_m + h)).cast<float>());
    }
    return box;
  }

  // ScanNet's annotation of the scene: the mesh <scene>_vh_clean_2.ply (binary, vertices on
  // every object's bounding box and on the floor, triangles between them, written by PCL),
  // its over-segmentation <scene>_vh_clean_2.0.010000.segs.json (a segment per box face, two
  // for the floor, one for an unannotated patch of wall) and <scene>_vh_clean.aggregation.json,
  // whose segGroups name each instance (objectId = the mask id - 1) by its raw label.
  static void writeScanNetAnnotation(
      const fs::path& dir, const std::map<std::string, std::pair<int, std::string>>& labels) {
    const std::string scene = dir.filename().string();
    pcl::PointCloud<pcl::PointXYZRGB> vertices;
    pcl::PolygonMesh mesh;
    std::vector<int> seg_indices;
    constexpr int kGrid = 5;
    // A kGrid x kGrid patch of vertices from `origin` along u and v, its triangles, one segment.
    auto patch = [&](const Eigen::Vector3d& origin, const Eigen::Vector3d& u,
                     const Eigen::Vector3d& v, int segment) {
      const auto first = static_cast<pcl::index_t>(vertices.size());
      for (int j = 0; j < kGrid; ++j) {
        for (int i = 0; i < kGrid; ++i) {
          const Eigen::Vector3d p = origin + u * (i / (kGrid - 1.0)) + v * (j / (kGrid - 1.0));
          pcl::PointXYZRGB q;
          q.x = static_cast<float>(p.x());
          q.y = static_cast<float>(p.y());
          q.z = static_cast<float>(p.z());
          q.r = q.g = q.b = 128;
          vertices.push_back(q);
          seg_indices.push_back(segment);
        }
      }
      for (pcl::index_t j = 0; j + 1 < kGrid; ++j) {
        for (pcl::index_t i = 0; i + 1 < kGrid; ++i) {
          const pcl::index_t a = first + j * kGrid + i;
          pcl::Vertices t1, t2;
          t1.vertices = {a, a + 1, a + kGrid};
          t2.vertices = {a + 1, a + kGrid + 1, a + kGrid};
          mesh.polygons.push_back(t1);
          mesh.polygons.push_back(t2);
        }
      }
    };
    json groups = json::array();
    int group_id = 0;
    for (const sim::SceneObject& o : scene_->objects) {
      const Eigen::Matrix3d R = Eigen::AngleAxisd(o.yaw_rad, Eigen::Vector3d::UnitZ()).matrix();
      const Eigen::Vector3d c = o.centre_W + R * o.box_centre_m;
      const Eigen::Vector3d h = o.half_extents_m;
      json segments = json::array();
      for (int axis = 0; axis < 3; ++axis) {
        const int a1 = (axis + 1) % 3;
        const int a2 = (axis + 2) % 3;
        for (int side : {-1, 1}) {
          const int segment = 1000 * static_cast<int>(o.id) + 2 * axis + (side > 0 ? 1 : 0);
          Eigen::Vector3d n = Eigen::Vector3d::Zero(), u = Eigen::Vector3d::Zero(),
                          v = Eigen::Vector3d::Zero();
          n[axis] = side * h[axis];
          u[a1] = 2 * h[a1];
          v[a2] = 2 * h[a2];
          patch(c + R * (n - 0.5 * u - 0.5 * v), R * u, R * v, segment);
          segments.push_back(segment);
        }
      }
      groups.push_back({{"id", group_id++},
                        {"objectId", o.id - 1},
                        {"segments", segments},
                        {"label", labels.at(o.class_name).second + "s"}});
    }
    // The floor in two segments, and a patch of the wall that nobody annotated.
    const double hx = scene_->half_x_m, hy = scene_->half_y_m;
    patch({-hx, -hy, 0}, {hx, 0, 0}, {0, 2 * hy, 0}, 7);
    patch({0, -hy, 0}, {hx, 0, 0}, {0, 2 * hy, 0}, 3);
    patch({-1, hy, 0}, {2, 0, 0}, {0, 0, 2}, 11);
    groups.push_back({{"id", group_id++},
                      {"objectId", static_cast<int>(scene_->objects.size())},
                      {"segments", {7, 3}},
                      {"label", "floor"}});
    pcl::toPCLPointCloud2(vertices, mesh.cloud);
    ASSERT_EQ(pcl::io::savePLYFileBinary((dir / (scene + "_vh_clean_2.ply")).string(), mesh), 0);
    const json segs = {{"params", {{"kThresh", "0.0001"}, {"segMinVerts", "20"}}},
                       {"sceneId", scene},
                       {"segIndices", seg_indices}};
    writeText(dir / (scene + "_vh_clean_2.0.010000.segs.json"), segs.dump());
    const json aggregation = {
        {"sceneId", "scannet." + scene},
        {"appId", "Aggregator.v2"},
        {"segGroups", groups},
        {"segmentsFile", "scannet." + scene + "_vh_clean_2.0.010000.segs.json"}};
    writeText(dir / (scene + "_vh_clean.aggregation.json"), aggregation.dump());
  }

  static recording::RecordingOptions withInstances() {
    recording::RecordingOptions o;
    o.instances_dir = (*root_ / "instances").string();
    return o;
  }

  static std::vector<Found> reference() {
    static std::vector<Found> found = [] {
      auto m = mapOf(tumDir(), {});
      EXPECT_TRUE(m.ok()) << m.error().message;
      return m.ok() ? *m : std::vector<Found>{};
    }();
    return found;
  }

  static fs::path* root_;
  static sim::Scene* scene_;
  static std::vector<double> colour_stamps_;
  static std::vector<sim::RenderedFrame> renders_;
  static std::vector<Eigen::Isometry3d> poses_;
  static sim::MaskDegradation exact_;
};

fs::path* RecordingTest::root_ = nullptr;
sim::Scene* RecordingTest::scene_ = nullptr;
std::vector<double> RecordingTest::colour_stamps_;
std::vector<sim::RenderedFrame> RecordingTest::renders_;
std::vector<Eigen::Isometry3d> RecordingTest::poses_;
sim::MaskDegradation RecordingTest::exact_;

}  // namespace

TEST_F(RecordingTest, DetectsEachFormat) {
  // The folders' own files decide; the images need not be there.
  const fs::path tum = *root_ / "detect-tum";
  const fs::path bench = *root_ / "detect-bench";
  const fs::path scannet = *root_ / "detect-scannet";
  for (const fs::path& d : {tum, bench / "rgb", bench / "depth", scannet / "color",
                            scannet / "depth", scannet / "pose", scannet / "intrinsic"}) {
    fs::create_directories(d);
  }
  for (const char* f : {"TUM3.yaml", "rgb.txt"}) writeText(tum / f, "");
  for (const char* f : {"rgb.txt", "depth.txt"}) writeText(bench / f, "");
  writeText(*root_ / "detect.bag", "#ROSBAG V2.0\n");
  const std::pair<fs::path, recording::RecordingFormat> cases[] = {
      {tum, recording::RecordingFormat::kTum},
      {bench, recording::RecordingFormat::kTumBenchmark},
      {*root_ / "detect.bag", recording::RecordingFormat::kRosbag},
      {scannet, recording::RecordingFormat::kScanNet}};
  for (const auto& [path, format] : cases) {
    auto f = recording::detectFormat(path.string());
    ASSERT_TRUE(f.ok()) << path << ": " << f.error().message;
    EXPECT_EQ(recording::formatName(*f), recording::formatName(format));
  }
  EXPECT_FALSE(recording::detectFormat((scannet / "pose").string()).ok());
  EXPECT_FALSE(recording::parseFormat("kitti").ok());
  EXPECT_EQ(*recording::parseFormat("tum-benchmark"), recording::RecordingFormat::kTumBenchmark);
}

TEST_F(RecordingTest, TumBenchmarkReplaysIntoTheSameObjects) {
  const std::string dir = benchmarkDir();
  auto rec = recording::openRecording(dir, withInstances());
  ASSERT_TRUE(rec.ok()) << rec.error().message;
  const auto& info = (*rec)->info();
  EXPECT_EQ(info.format, recording::RecordingFormat::kTumBenchmark);
  ASSERT_EQ(info.frames, static_cast<std::size_t>(kFrames));
  for (int k = 0; k < kFrames; ++k)
    EXPECT_DOUBLE_EQ(info.stamps_s[k], std::stod(stampName(colour_stamps_[k])));
  // The interpolated ground truth is the camera's pose at the colour stamp.
  auto first = (*rec)->next();
  ASSERT_TRUE(first.ok() && first->has_value());
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (const FrameEdge& e : (*first)->transforms) T = T * e.T_parent_child;
  EXPECT_LT((T.translation() - cameraAt(info.stamps_s[0]).translation()).norm(), 1e-4);
  EXPECT_DOUBLE_EQ((*first)->intrinsics.fx, 535.4);  // freiburg3, from the folder's name

  auto found = mapOf(dir, withInstances());
  ASSERT_TRUE(found.ok()) << found.error().message;
  expectSameObjects(reference(), *found, 0.01);
}

TEST_F(RecordingTest, TumBenchmarkTakesAnAssociationFileACameraFileBoxesAndRle) {
  const fs::path dir = benchmarkDir();
  // associate.py's output: the same pairs, read from the file.
  std::vector<std::string> depth_lines;
  {
    std::ifstream in(dir / "depth.txt");
    for (std::string line; std::getline(in, line);) {
      if (!line.empty() && line[0] != '#') depth_lines.push_back(line);
    }
  }
  ASSERT_EQ(depth_lines.size(), static_cast<std::size_t>(kFrames));
  std::string pairs;
  for (int k = 0; k < kFrames; ++k) {
    const std::string c = stampName(colour_stamps_[k]);
    pairs += c + " rgb/" + c + ".png " + depth_lines[k] + "\n";
  }
  writeText(*root_ / "associations.txt", pairs);
  writeText(*root_ / "camera.yaml",
            "%YAML:1.0\nCamera.fx: 500.0\nCamera.fy: 501.0\nCamera.cx: 320.0\nCamera.cy: "
            "240.0\nDepthMapFactor: 5000.0\n");
  recording::RecordingOptions o = withInstances();
  o.association_file = (*root_ / "associations.txt").string();
  o.camera_yaml = (*root_ / "camera.yaml").string();
  auto rec = recording::openRecording(dir.string(), o);
  ASSERT_TRUE(rec.ok()) << rec.error().message;
  EXPECT_EQ((*rec)->info().frames, static_cast<std::size_t>(kFrames));
  auto frame = (*rec)->next();
  ASSERT_TRUE(frame.ok() && frame->has_value());
  EXPECT_DOUBLE_EQ((*frame)->intrinsics.fx, 500.0);
  EXPECT_DOUBLE_EQ((*frame)->intrinsics.fy, 501.0);
  EXPECT_NE((*frame)->source.find("rgb/" + stampName(colour_stamps_[0]) + ".png"),
            std::string::npos);

  // Box files as the cabinet's bbox_2d_yolov2/: box-only instances, sent as boxes.
  const fs::path boxes = *root_ / "boxes";
  fs::create_directories(boxes);
  writeText(boxes / "0000_yolo.txt", "10 20 30 40 0.5\n");
  recording::RecordingOptions b;
  b.boxes_dir = boxes.string();
  auto boxed = recording::openRecording(dir.string(), b);
  ASSERT_TRUE(boxed.ok()) << boxed.error().message;
  auto first = (*boxed)->next();
  ASSERT_TRUE(first.ok() && first->has_value());
  auto boxed_input = dataset::frameInput(**first);
  ASSERT_TRUE(boxed_input.ok()) << boxed_input.error().message;
  const auto& boxed_instances = boxed_input->mask.instances;
  ASSERT_EQ(boxed_instances.size(), 1u);
  ASSERT_TRUE(boxed_instances[0].box.has_value());
  EXPECT_EQ(boxed_instances[0].box->u_max, 39);
  EXPECT_EQ(boxed_instances[0].box->v_max, 59);
  auto message = recording::frameMessage(**first);
  ASSERT_TRUE(message.ok());
  EXPECT_EQ(json::parse(message->meta)["instances"][0]["box"], json({10, 20, 30, 40}));
  EXPECT_TRUE(message->masks.empty());

  // COCO RLE instances: painted into the frame's id mask.
  const fs::path rle = *root_ / "rle";
  fs::create_directories(rle);
  std::vector<std::uint8_t> bits(640 * 480, 0);
  for (int v = 100; v < 120; ++v) {
    for (int u = 200; u < 250; ++u) bits[static_cast<std::size_t>(v) * 640 + u] = 1;
  }
  auto counts = encodeCocoRle(bits, 640, 480);
  ASSERT_TRUE(counts.ok());
  writeText(rle / (stampName(colour_stamps_[0]) + ".json"),
            json::array({{{"id", 3}, {"class", "cup"}, {"rle", json::parse(*counts)}}}).dump());
  recording::RecordingOptions r;
  r.instances_dir = rle.string();
  auto painted = recording::openRecording(dir.string(), r);
  ASSERT_TRUE(painted.ok()) << painted.error().message;
  auto with_rle = (*painted)->next();
  ASSERT_TRUE(with_rle.ok() && with_rle->has_value());
  auto input = dataset::frameInput(**with_rle);
  ASSERT_TRUE(input.ok()) << input.error().message;
  std::size_t cup = 0;
  for (const auto id : input->mask.ids) cup += id == 3 ? 1 : 0;
  EXPECT_EQ(cup, 20u * 50u);
  EXPECT_EQ(input->mask.instances.at(0).class_name, "cup");
}

TEST_F(RecordingTest, RosbagReplaysIntoTheSameObjectsWithTheBagsFrameNames) {
  const std::string bag = bagPath();
  auto rec = recording::openRecording(bag, withInstances());
  ASSERT_TRUE(rec.ok()) << rec.error().message;
  EXPECT_EQ((*rec)->info().frames, static_cast<std::size_t>(kFrames));
  EXPECT_EQ((*rec)->info().frame_names.map, "world");
  EXPECT_EQ((*rec)->info().frame_names.sensor, "openni_rgb_optical_frame");
  auto first = (*rec)->next();
  ASSERT_TRUE(first.ok() && first->has_value()) << (first.ok() ? "" : first.error().message);
  std::vector<std::string> chain;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (const FrameEdge& e : (*first)->transforms) {
    chain.push_back(e.parent + ">" + e.child);
    T = T * e.T_parent_child;
  }
  const std::vector<std::string> expected_chain = {"world>base_footprint", "base_footprint>kinect",
                                                   "kinect>openni_camera",
                                                   "openni_camera>openni_rgb_optical_frame"};
  EXPECT_EQ(chain, expected_chain);
  EXPECT_NEAR((*first)->stamp_s, colour_stamps_[0], 1e-6);
  EXPECT_DOUBLE_EQ((*first)->stamp_s, (*rec)->info().stamps_s[0]);
  EXPECT_LT((T.translation() - cameraAt(colour_stamps_[0]).translation()).norm(), 1e-3);

  auto raw = mapOf(bag, withInstances());
  ASSERT_TRUE(raw.ok()) << raw.error().message;
  expectSameObjects(reference(), *raw, 0.01);

  recording::RecordingOptions compressed = withInstances();
  compressed.colour_topic = "/camera/rgb/image_color/compressed";
  compressed.depth_topic = "/camera/depth/image_raw";
  auto png = mapOf(bag, compressed);
  ASSERT_TRUE(png.ok()) << png.error().message;
  expectSameObjects(reference(), *png, 0.03);  // millimetre depth
}

TEST_F(RecordingTest, ScanNetReplaysIntoTheSameObjectsAsTheDepthGrid) {
  const std::string dir = scanNetDir();
  auto rec = recording::openRecording(dir);
  ASSERT_TRUE(rec.ok()) << rec.error().message;
  const auto& info = (*rec)->info();
  EXPECT_EQ(info.format, recording::RecordingFormat::kScanNet);
  EXPECT_EQ(info.frames, static_cast<std::size_t>(kFrames));
  EXPECT_EQ(info.skipped_no_pose, 1u);  // the -inf pose
  auto first = (*rec)->next();
  ASSERT_TRUE(first.ok() && first->has_value()) << (first.ok() ? "" : first.error().message);
  EXPECT_EQ((*first)->intrinsics.width, 640);
  EXPECT_DOUBLE_EQ((*first)->intrinsics.fx, 577.6);
  auto input = dataset::frameInput(**first);
  ASSERT_TRUE(input.ok()) << input.error().message;
  EXPECT_EQ(input->mask.width, 640);
  std::set<std::string> classes;
  for (const auto& inst : input->mask.instances) classes.insert(inst.class_name);
  EXPECT_TRUE(classes.count("oven") && classes.count("tv")) << "stove and television, as COCO";

  auto reference = mapOf((*root_ / "tum-depth-grid").string(), {});
  ASSERT_TRUE(reference.ok()) << reference.error().message;
  dataset::ReplaySummary summary;
  auto found = mapOf(dir, {}, &summary);
  ASSERT_TRUE(found.ok()) << found.error().message;
  EXPECT_EQ(summary.ingested, static_cast<std::size_t>(kFrames));
  EXPECT_EQ(summary.skipped_no_pose, 1u);
  // Masks resampled from the colour grid and millimetre depth move the objects a little.
  expectSameObjects(*reference, *found, 0.03);

  // NYU40 ids: the tsv's nyu40id and nyu40class columns (otherprop throughout in this one).
  recording::RecordingOptions nyu40;
  nyu40.nyu40_labels = true;
  auto coarse = recording::openRecording(dir, nyu40);
  ASSERT_TRUE(coarse.ok()) << coarse.error().message;
  auto coarse_first = (*coarse)->next();
  ASSERT_TRUE(coarse_first.ok() && coarse_first->has_value());
  auto coarse_input = dataset::frameInput(**coarse_first);
  ASSERT_TRUE(coarse_input.ok()) << coarse_input.error().message;
  ASSERT_FALSE(coarse_input->mask.instances.empty());
  for (const auto& inst : coarse_input->mask.instances) EXPECT_EQ(inst.class_name, "otherprop");

  recording::RecordingOptions every;
  every.every = 2;
  auto half = recording::openRecording(dir, every);
  ASSERT_TRUE(half.ok());
  EXPECT_EQ((*half)->info().frames, static_cast<std::size_t>(kFrames / 2));
}

// The refusals come from the first pass, before any image is read: these recordings have the
// layouts' index files and empty images.
TEST_F(RecordingTest, RefusalsSayWhatIsWrongAndIngestNothing) {
  auto session = MappingSession::create(SessionConfig{});
  ASSERT_TRUE(session.ok());

  // A bag whose depth topic is not there.
  const std::string bag = (*root_ / "no-depth.bag").string();
  {
    rosbag::Bag b;
    b.open(bag, rosbag::bagmode::Write);
    sensor_msgs::Image colour;
    colour.encoding = "rgb8";
    b.write("/camera/rgb/image_color", ros::Time(kStart_s), colour);
    b.write("/camera/rgb/camera_info", ros::Time(kStart_s), sensor_msgs::CameraInfo());
    b.close();
  }
  recording::RecordingOptions allow;
  allow.allow_empty = true;
  auto r = dataset::replayRecording(bag, allow, **session);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("has no topic /camera/depth/image (--depth)"), std::string::npos)
      << r.error().message;

  // A benchmark folder whose depth stamps are all 5 s after the colour's.
  const fs::path bench = *root_ / "rgbd_dataset_freiburg1_shifted";
  fs::create_directories(bench / "rgb");
  fs::create_directories(bench / "depth");
  std::string rgb, depth;
  for (int k = 0; k < kFrames; ++k) {
    const std::string c = stampName(kStart_s + kPeriod_s * k);
    const std::string d = stampName(kStart_s + kPeriod_s * k + 5.0);
    writeText(bench / "rgb" / (c + ".png"), "");
    writeText(bench / "depth" / (d + ".png"), "");
    rgb += c + " rgb/" + c + ".png\n";
    depth += d + " depth/" + d + ".png\n";
  }
  writeText(bench / "rgb.txt", rgb);
  writeText(bench / "depth.txt", depth);
  writeText(bench / "groundtruth.txt", poseLine(kStart_s, cameraAt(kStart_s)));
  auto never = dataset::replayRecording(bench.string(), allow, **session);
  ASSERT_FALSE(never.ok());
  EXPECT_NE(never.error().message.find("no depth image of depth.txt"), std::string::npos)
      << never.error().message;
  // Without masks and without --allow-empty, nothing would be detected.
  auto no_masks = dataset::replayRecording(bench.string(), {}, **session);
  ASSERT_FALSE(no_masks.ok());
  EXPECT_NE(no_masks.error().message.find("--allow-empty"), std::string::npos);

  // A ScanNet scene whose second frame has no pose file.
  const fs::path scene = *root_ / "scene0001_00";
  for (const char* sub : {"color", "depth", "pose", "intrinsic"})
    fs::create_directories(scene / sub);
  const std::string K = "577.6 0 318.9 0\n0 578.7 238.5 0\n0 0 1 0\n0 0 0 1\n";
  writeText(scene / "intrinsic" / "intrinsic_color.txt", K);
  writeText(scene / "intrinsic" / "intrinsic_depth.txt", K);
  for (const char* n : {"0", "1", "2"}) {
    writeText(scene / "color" / (std::string(n) + ".jpg"), "");
    writeText(scene / "depth" / (std::string(n) + ".png"), "");
    if (std::string(n) != "1") {
      writeText(scene / "pose" / (std::string(n) + ".txt"), "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
    }
  }
  auto no_pose = dataset::replayRecording(scene.string(), allow, **session);
  ASSERT_FALSE(no_pose.ok());
  EXPECT_NE(no_pose.error().message.find("frame 1: no file"), std::string::npos)
      << no_pose.error().message;
  EXPECT_NE(no_pose.error().message.find("pose/1.txt"), std::string::npos);
  EXPECT_EQ((*session)->frames(), 0u);
}

TEST_F(RecordingTest, ScanNetAggregationGivesEachInstanceItsBox) {
  const std::string dir = scanNetDir();
  auto truth = eval::readScanNetTruth(dir);
  ASSERT_TRUE(truth.ok()) << truth.error().message;
  ASSERT_TRUE(truth->has_value());
  const eval::ScanNetTruth& t = **truth;
  EXPECT_NE(t.aggregation_file.find("scene0000_00_vh_clean.aggregation.json"), std::string::npos);
  ASSERT_EQ(t.instances.size(), scene_->objects.size() + 1);  // the objects and the floor
  double worst = 0.0;
  for (const sim::SceneObject& o : scene_->objects) {
    const auto inst = std::find_if(t.instances.begin(), t.instances.end(),
                                   [&](const auto& i) { return i.instance_id == o.id; });
    ASSERT_NE(inst, t.instances.end()) << "no instance " << o.id;
    EXPECT_EQ(inst->object_id + 1, o.id);
    // The raw label (e.g. "stoves") through the tsv's category ("stove") to COCO's "oven".
    EXPECT_EQ(inst->class_name, o.class_name) << inst->label;
    EXPECT_EQ(inst->vertices, 6u * 25u);
    const Aabb want = trueBox(o);
    const double off = std::max((inst->box.min - want.min).cwiseAbs().maxCoeff(),
                                (inst->box.max - want.max).cwiseAbs().maxCoeff());
    worst = std::max(worst, off);
    EXPECT_LT(off, 0.02) << o.class_name << ": within a 2 cm voxel of the true box";
  }
  const auto& floor = t.instances.back();
  EXPECT_EQ(floor.class_name, "floor");
  EXPECT_EQ(floor.vertices, 50u);  // two segments; the wall patch is in no group
  EXPECT_NEAR(floor.box.max.z(), 0.0f, 1e-6f);
  std::cout << "  largest box offset " << worst * 1000.0 << " mm\n";
}

TEST_F(RecordingTest, MapEvalScoresScanNetObjectsAgainstTheAggregatedInstances) {
  const std::string dir = scanNetDir();
  auto truth = eval::readScanNetTruth(dir);
  ASSERT_TRUE(truth.ok() && truth->has_value());
  auto report = eval::runMapEval(dir, {}, eval::MapEvalOptions{});
  ASSERT_TRUE(report.ok()) << report.error().message;
  EXPECT_EQ(report->truth_source, (*truth)->aggregation_file);
  EXPECT_EQ(report->frames, static_cast<std::size_t>(kFrames));
  EXPECT_EQ(report->frames_skipped, 1u);  // the -inf pose
  ASSERT_EQ(report->truth.size(), scene_->objects.size() + 1);
  std::size_t matched = 0;
  double worst = 0.0;
  for (const eval::TruthMatch& m : report->truth) {
    const auto& inst = (*truth)->instances[m.truth_index];
    EXPECT_EQ(m.instance_id, inst.instance_id);
    EXPECT_EQ(m.class_name, inst.class_name);
    if (inst.class_name == "floor") {
      EXPECT_FALSE(m.object.has_value()) << "no object is a floor";
      continue;
    }
    ASSERT_TRUE(m.object.has_value()) << inst.class_name;
    const auto o = std::find_if(report->objects.begin(), report->objects.end(),
                                [&](const SemanticObject& x) { return x.id == *m.object; });
    ASSERT_NE(o, report->objects.end());
    EXPECT_EQ(o->class_name, inst.class_name);
    ++matched;
    worst = std::max(worst, m.centre_error_m);
    // The map sees each object from one side of the arc: its box is the visible part's, in 5 cm
    // cells.
    EXPECT_LT(m.centre_error_m, 0.15) << inst.class_name;
  }
  EXPECT_EQ(matched, scene_->objects.size());
  const auto j = json::parse(eval::toJson(*report));
  EXPECT_EQ(j["truth_source"], (*truth)->aggregation_file);
  EXPECT_TRUE(j["truth"][0].contains("instance"));
  std::cout << "  " << matched << " objects matched, largest box centre error " << worst * 100.0
            << " cm\n";

  // The program says the same.
  const EvalRun run = runSemmapEval({"map", "--data", dir, "--json"});
  ASSERT_EQ(run.code, 0) << run.err;
  const auto out = json::parse(run.out);
  EXPECT_EQ(out["truth_source"], (*truth)->aggregation_file);
  ASSERT_EQ(out["truth"].size(), report->truth.size());
  for (std::size_t k = 0; k < report->truth.size(); ++k) {
    EXPECT_EQ(out["truth"][k]["object"].is_null(), !report->truth[k].object.has_value());
  }
}

TEST_F(RecordingTest, Exp1RunsOnScanNetAgainstTheAggregatedInstances) {
  const std::string dir = scanNetDir();
  eval::Exp1Options o;
  o.methods = {"direct", "erosion", "expansion"};
  auto r = eval::runExp1(dir, {}, o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->format, "scannet");
  EXPECT_EQ(r->truth, "scannet-aggregation");
  EXPECT_NE(r->truth_file.find("_vh_clean.aggregation.json"), std::string::npos);
  EXPECT_NE(eval::toTable(*r).find("truth: scannet-aggregation ("), std::string::npos);
  EXPECT_EQ(r->frames_used, static_cast<std::size_t>(kFrames));
  EXPECT_EQ(r->frames_skipped, 1u);
  ASSERT_EQ(r->methods.size(), 3u);
  EXPECT_FALSE(r->methods[0].recall_gt.has_value());  // boxes, not labels
  // Exact masks resampled from the colour grid: nearly every kept voxel is in its box.
  for (const auto& m : r->methods) EXPECT_GT(m.precision, 0.9) << m.method;
  EXPECT_GT(r->methods[2].recall, 0.9);
  std::cout << eval::toTable(*r);

  // The program names the truth in its table and its JSON.
  const EvalRun table = runSemmapEval({"exp1", "--data", dir, "--methods", "direct"});
  ASSERT_EQ(table.code, 0) << table.err;
  EXPECT_NE(table.out.find("truth: scannet-aggregation (" + r->truth_file + ")"), std::string::npos)
      << table.out;
  const EvalRun run = runSemmapEval({"exp1", "--data", dir, "--methods", "direct", "--json"});
  ASSERT_EQ(run.code, 0) << run.err;
  const auto out = json::parse(run.out);
  EXPECT_EQ(out["truth"], "scannet-aggregation");
  EXPECT_EQ(out["truth_file"], r->truth_file);
  EXPECT_EQ(out["format"], "scannet");
  EXPECT_DOUBLE_EQ(out["methods"]["direct"]["precision"].get<double>(), r->methods[0].precision);
}

TEST_F(RecordingTest, Exp1RunsOnTheBenchmarkAndTheBagAgainstTheirMasksAsTheTumLayoutDoes) {
  eval::Exp1Options o;
  o.methods = {"direct", "erosion", "expansion"};
  auto bench = eval::runExp1(benchmarkDir(), withInstances(), o);
  ASSERT_TRUE(bench.ok()) << bench.error().message;
  EXPECT_EQ(bench->format, "tum-benchmark");
  EXPECT_EQ(bench->truth, "masks");
  EXPECT_EQ(bench->frames_used, static_cast<std::size_t>(kFrames));
  ASSERT_EQ(bench->methods.size(), 3u);
  // The masks are the labels: whatever direct keeps is on its instance's pixels.
  EXPECT_DOUBLE_EQ(bench->methods[0].precision, 1.0);
  ASSERT_TRUE(bench->methods[2].recall_gt.has_value());
  // The same frames in the cabinet layout, whose exact masks are its gt_ids labels: the same
  // scores up to the interpolated poses and the stamps of the associated depth.
  auto tum = eval::runExp1(tumDir(), {}, o);
  ASSERT_TRUE(tum.ok()) << tum.error().message;
  EXPECT_EQ(tum->format, "tum");
  EXPECT_EQ(tum->truth, "labels");
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_NEAR(bench->methods[k].precision, tum->methods[k].precision, 0.01)
        << bench->methods[k].method;
    EXPECT_NEAR(*bench->methods[k].recall_gt, *tum->methods[k].recall_gt, 0.01);
  }
  std::cout << eval::toTable(*bench) << eval::toTable(*tum);
  // The bag's frames at the poses of its /tf chain score the same.
  auto bag = eval::runExp1(bagPath(), withInstances(), o);
  ASSERT_TRUE(bag.ok()) << bag.error().message;
  EXPECT_EQ(bag->format, "rosbag");
  EXPECT_EQ(bag->truth, "masks");
  EXPECT_EQ(bag->frames_used, static_cast<std::size_t>(kFrames));
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_NEAR(bag->methods[k].precision, tum->methods[k].precision, 0.01);
    EXPECT_NEAR(*bag->methods[k].recall_gt, *tum->methods[k].recall_gt, 0.01);
  }

  // Box-only frames carry no pixel ids, and the benchmark has no other truth.
  recording::RecordingOptions boxes;
  boxes.boxes_dir = (*root_ / "instances").string();
  auto none = eval::runExp1(benchmarkDir(), boxes, o);
  ASSERT_FALSE(none.ok());
  EXPECT_NE(none.error().message.find("nothing to score against"), std::string::npos)
      << none.error().message;
}

TEST_F(RecordingTest, MalformedScanNetAnnotationsAreRefusedNamingTheFile) {
  const fs::path source = scanNetDir();
  const fs::path scene = *root_ / "scene0002_00";
  fs::create_directories(scene);
  fs::copy_file(source / "scannetv2-labels.combined.tsv", scene / "scannetv2-labels.combined.tsv");
  fs::copy_file(source / "scene0000_00_vh_clean_2.ply", scene / "scene0002_00_vh_clean_2.ply");
  fs::copy_file(source / "scene0000_00_vh_clean_2.0.010000.segs.json",
                scene / "scene0002_00_vh_clean_2.0.010000.segs.json");
  const std::string agg = (scene / "scene0002_00_vh_clean.aggregation.json").string();
  const std::pair<std::string, std::string> cases[] = {
      {"{\"segGroups\": [", "is not JSON"},
      {"{\"sceneId\": \"x\"}", "has no \"segGroups\" list"},
      {"{\"segGroups\": [{\"id\": 0, \"segments\": [3], \"label\": \"floor\"}]}",
       "segGroups[0] has no \"objectId\""},
      {"{\"segGroups\": [{\"objectId\": 0, \"segments\": [4], \"label\": \"floor\"}]}",
       "segment 4 has no vertex in"},
      {"{\"segGroups\": [{\"objectId\": 0, \"segments\": [3], \"label\": \"lamps\"}]}",
       "label \"lamps\" is not a raw_category"}};
  for (const auto& [text, why] : cases) {
    writeText(agg, text);
    auto t = eval::readScanNetTruth(scene.string());
    ASSERT_FALSE(t.ok()) << text;
    EXPECT_NE(t.error().message.find(agg), std::string::npos) << t.error().message;
    EXPECT_NE(t.error().message.find(why), std::string::npos) << t.error().message;
  }
  // A well-formed one reads; without its mesh it is refused, naming both files.
  writeText(agg, "{\"segGroups\": [{\"objectId\": 0, \"segments\": [3], \"label\": \"floor\"}]}");
  auto ok = eval::readScanNetTruth(scene.string());
  ASSERT_TRUE(ok.ok()) << ok.error().message;
  ASSERT_TRUE(ok->has_value());
  EXPECT_EQ((*ok)->instances.size(), 1u);
  fs::remove(scene / "scene0002_00_vh_clean_2.ply");
  auto no_mesh = eval::readScanNetTruth(scene.string());
  ASSERT_FALSE(no_mesh.ok());
  EXPECT_NE(no_mesh.error().message.find("scene0002_00_vh_clean_2.ply"), std::string::npos);
  EXPECT_NE(no_mesh.error().message.find(agg), std::string::npos);
  // exp1 and map refuse the scene the same way before reading any frame.
  fs::copy_file(source / "scene0000_00_vh_clean_2.ply", scene / "scene0002_00_vh_clean_2.ply");
  writeText(agg, "{\"segGroups\": 3}");
  recording::RecordingOptions scannet;
  scannet.format = recording::RecordingFormat::kScanNet;
  auto exp1 = eval::runExp1(scene.string(), scannet, eval::Exp1Options{});
  ASSERT_FALSE(exp1.ok());
  EXPECT_NE(exp1.error().message.find(agg), std::string::npos) << exp1.error().message;
  auto map = eval::runMapEval(scene.string(), scannet, eval::MapEvalOptions{});
  ASSERT_FALSE(map.ok());
  EXPECT_NE(map.error().message.find(agg), std::string::npos) << map.error().message;
  // No aggregation at all: no truth, and no error.
  fs::remove(agg);
  auto none = eval::readScanNetTruth(scene.string());
  ASSERT_TRUE(none.ok());
  EXPECT_FALSE(none->has_value());
}
