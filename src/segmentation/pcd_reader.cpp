// The only translation unit that includes PCL's I/O headers.
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include "semmap/segmentation/decode.h"

namespace semmap {

namespace {

// PCL 1.13's reader crashes on a file without a PCD header and never returns on a directory, so
// the header is checked here first: a regular file whose first lines name FIELDS, WIDTH, HEIGHT
// and DATA.
Status checkPcdHeader(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return makeError(ErrorCode::kNotFound, "PCD " + path + " is not a readable file");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return makeError(ErrorCode::kIo, "PCD " + path + " could not be opened");
  bool fields = false, width = false, height = false, data = false;
  std::string line;
  for (int i = 0; i < 32 && !data && std::getline(in, line); ++i) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    std::string key;
    ls >> key;
    fields = fields || key == "FIELDS";
    width = width || key == "WIDTH";
    height = height || key == "HEIGHT";
    data = key == "DATA";
  }
  if (!(fields && width && height && data)) {
    return makeError(ErrorCode::kInvalidArgument, "PCD " + path + " has no valid PCD header");
  }
  return {};
}

}  // namespace

Result<OrganizedCloud> readOrganizedPcd(const std::string& path) {
  if (Status s = checkPcdHeader(path); !s) return s.error();
  pcl::PCLPointCloud2 blob;
  pcl::PCDReader reader;
  int rc = -1;
  try {
    rc = reader.read(path, blob);
  } catch (const std::exception& e) {
    return makeError(ErrorCode::kInvalidArgument, "PCD " + path + ": " + e.what());
  }
  if (rc < 0) return makeError(ErrorCode::kIo, "PCD " + path + " could not be read");
  if (blob.height <= 1) {
    return makeError(ErrorCode::kInvalidArgument,
                     "PCD " + path + " is not organized (height must be > 1)");
  }
  bool has_x = false, has_y = false, has_z = false;
  bool has_rgb = false;
  for (const auto& f : blob.fields) {
    has_x = has_x || f.name == "x";
    has_y = has_y || f.name == "y";
    has_z = has_z || f.name == "z";
    has_rgb = has_rgb || f.name == "rgb" || f.name == "rgba";
  }
  if (!(has_x && has_y && has_z))
    return makeError(ErrorCode::kInvalidArgument, "PCD " + path + " has no x, y, z");
  pcl::PointCloud<pcl::PointXYZRGB> cloud;
  try {
    pcl::fromPCLPointCloud2(blob, cloud);
  } catch (const std::exception& e) {
    return makeError(ErrorCode::kInvalidArgument, "PCD " + path + ": " + e.what());
  }
  OrganizedCloud out;
  out.width = static_cast<int>(cloud.width);
  out.height = static_cast<int>(cloud.height);
  out.points_C.reserve(cloud.size());
  if (has_rgb) out.colours.reserve(cloud.size());
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (const auto& p : cloud.points) {
    const bool valid = std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z);
    out.points_C.emplace_back(valid ? Eigen::Vector3f(p.x, p.y, p.z)
                                    : Eigen::Vector3f(nan, nan, nan));
    if (has_rgb) out.colours.push_back(Rgb{p.r, p.g, p.b});
  }
  return out;
}

}  // namespace semmap
