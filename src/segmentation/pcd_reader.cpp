// The only translation unit that includes PCL's I/O headers.
#include <limits>

#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include "semmap/segmentation/decode.h"

namespace semmap {

Result<OrganizedCloud> readOrganizedPcd(const std::string& path) {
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
  bool has_xyz = false;
  bool has_rgb = false;
  for (const auto& f : blob.fields) {
    has_xyz = has_xyz || f.name == "z";
    has_rgb = has_rgb || f.name == "rgb" || f.name == "rgba";
  }
  if (!has_xyz) return makeError(ErrorCode::kInvalidArgument, "PCD " + path + " has no x, y, z");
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
