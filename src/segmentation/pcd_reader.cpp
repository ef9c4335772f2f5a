// The only translation unit that includes PCL's I/O headers.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>

#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include "semmap/segmentation/decode.h"
#include "semmap/segmentation/pcd_header.h"

namespace semmap {

namespace {

// PCL 1.13's reader crashes on a file without a PCD header, never returns on a directory, and
// sizes its buffers from the header's declared points, so the header is checked here first
// (checkPcdHeader): a regular file whose declared points fit the limit and the file's length.
Status checkPcdFile(const std::string& path, std::uint64_t max_points) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return makeError(ErrorCode::kNotFound, "PCD " + path + " is not a readable file");
  }
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  std::ifstream in(path, std::ios::binary);
  if (ec || !in) return makeError(ErrorCode::kIo, "PCD " + path + " could not be opened");
  constexpr std::size_t kHeadBytes = 64 * 1024;  // a header's 64 lines and the sizes after it
  std::string head(static_cast<std::size_t>(std::min<std::uintmax_t>(size, kHeadBytes)), '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<std::size_t>(in.gcount()));
  auto header = checkPcdHeader(head, size, max_points);
  if (!header.ok())
    return makeError(header.error().code, "PCD " + path + ": " + header.error().message);
  return {};
}

}  // namespace

Result<OrganizedCloud> readOrganizedPcd(const std::string& path, std::uint64_t max_points) {
  if (Status s = checkPcdFile(path, max_points); !s) return s.error();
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
