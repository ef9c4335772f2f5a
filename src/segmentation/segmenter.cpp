#include "semmap/segmentation/segmenter.h"

#include <algorithm>
#include <cmath>
#include <unordered_set>

#include "segmentation/methods.h"

namespace semmap {

Status validate(const SegmenterOptions& o) {
  auto bad = [](const std::string& what) { return makeError(ErrorCode::kInvalidArgument, what); };
  if (!(std::isfinite(o.voxel_m) && o.voxel_m >= 0.001 && o.voxel_m <= 1.0)) {
    return bad("voxel_m must be in [0.001, 1] m");
  }
  const int k = o.erosion.kernel_px;
  if (k < 3 || k > 101 || k % 2 == 0) return bad("erosion.kernel_px must be odd and in [3, 101]");
  if (o.expansion.min_points_per_voxel < 1 || o.expansion.min_points_per_voxel > 1000) {
    return bad("expansion.min_points_per_voxel must be in [1, 1000]");
  }
  if (o.expansion.lattice == ExpansionOptions::Lattice::kPaper &&
      o.expansion.seed != ExpansionOptions::Seed::kCentrePixel) {
    return bad("expansion.lattice kPaper needs expansion.seed kCentrePixel");
  }
  if (o.expansion.contact_voxels < 1 || o.expansion.contact_voxels > 5) {
    return bad("expansion.contact_voxels must be in [1, 5]");
  }
  const SupportPlaneOptions& p = o.support_plane;
  if (!(std::isfinite(p.distance_m) && p.distance_m >= 0.0 && p.distance_m <= 1.0)) {
    return bad("support_plane.distance_m must be in [0, 1] m");
  }
  if (p.mode == SupportPlaneOptions::Mode::kGiven) {
    const double n = p.plane_C.normal.norm();
    if (!p.plane_C.normal.allFinite() || !std::isfinite(p.plane_C.d) || std::fabs(n - 1.0) > 1e-3) {
      return bad("support_plane.plane_C needs a finite unit normal and a finite offset");
    }
  }
  if (p.mode == SupportPlaneOptions::Mode::kRansac) {
    if (!p.up_C.allFinite() || p.up_C.norm() < 1e-6)
      return bad("support_plane.up_C must be non-zero");
    if (!(p.max_tilt_deg > 0.0 && p.max_tilt_deg <= 90.0)) {
      return bad("support_plane.max_tilt_deg must be in (0, 90]");
    }
    if (!(p.ransac_inlier_m > 0.0 && p.ransac_inlier_m <= 0.5)) {
      return bad("support_plane.ransac_inlier_m must be in (0, 0.5] m");
    }
    if (p.ransac_iterations < 1 || p.ransac_iterations > 100000) {
      return bad("support_plane.ransac_iterations must be in [1, 100000]");
    }
  }
  return {};
}

PointFilter::PointFilter(const OrganizedCloud& cloud, std::optional<Plane> plane_C,
                         double distance_m, double max_range_m, bool band_only)
    : cloud_(cloud),
      has_plane_(plane_C.has_value()),
      band_only_(band_only),
      normal_(plane_C ? Eigen::Vector3f(plane_C->normal.cast<float>()) : Eigen::Vector3f::UnitZ()),
      d_(plane_C ? static_cast<float>(plane_C->d) : 0.0f),
      distance_m_(static_cast<float>(distance_m)),
      max_range_m_(static_cast<float>(max_range_m)) {}

void finishDetection(Detection3D& det, double voxel_m) {
  det.box_C = Aabb{};
  det.centroid_C.setZero();
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const auto& p : det.points_C) {
    det.box_C.extend(p);
    sum += p.cast<double>();
  }
  if (!det.points_C.empty()) {
    det.centroid_C = (sum / static_cast<double>(det.points_C.size())).cast<float>();
  }
  if (det.voxels.empty()) {
    std::vector<std::uint64_t> packed;
    packed.reserve(det.points_C.size());
    const float vm = static_cast<float>(voxel_m);
    for (const auto& p : det.points_C) {
      const std::uint64_t k = packVoxelKey(voxelKeyOf(p, vm));
      if (packed.empty() || packed.back() != k) packed.push_back(k);  // neighbours share voxels
    }
    std::sort(packed.begin(), packed.end());
    packed.erase(std::unique(packed.begin(), packed.end()), packed.end());
    det.voxels.reserve(packed.size());
    for (std::uint64_t k : packed) det.voxels.push_back(unpackVoxelKey(k));
  } else {
    // Sorting packed keys orders them as VoxelKey's operator< does, at a fraction of the cost.
    std::vector<std::uint64_t> packed;
    packed.reserve(det.voxels.size());
    for (const VoxelKey& k : det.voxels) packed.push_back(packVoxelKey(k));
    std::sort(packed.begin(), packed.end());
    packed.erase(std::unique(packed.begin(), packed.end()), packed.end());
    det.voxels.resize(packed.size());
    for (std::size_t i = 0; i < packed.size(); ++i) det.voxels[i] = unpackVoxelKey(packed[i]);
  }
  if (det.points_C.empty() && det.dropped_reason.empty()) {
    det.dropped_reason = "no usable 3D point";
  }
}

namespace {

// The paper's baseline: every mask pixel with depth becomes a point of the object.
class DirectSegmenter final : public Segmenter {
 public:
  explicit DirectSegmenter(const SegmenterOptions& o) : options_(o) {}
  std::string_view name() const override { return "direct"; }
  const SegmenterOptions& options() const override { return options_; }
  Detection3D segment(const OrganizedCloud& cloud, const Detection2D& det,
                      const PointFilter& filter) const override {
    Detection3D out;
    out.instance = det.instance;
    keepPixels(cloud, det.pixels, filter, out);
    finishDetection(out, options_.voxel_m);
    return out;
  }

 private:
  SegmenterOptions options_;
};

}  // namespace

void keepPixels(const OrganizedCloud& cloud, const std::vector<std::int32_t>& pixels,
                const PointFilter& filter, Detection3D& out) {
  out.pixels.reserve(pixels.size());
  out.points_C.reserve(pixels.size());
  for (std::int32_t i : pixels) {
    if (!filter.usable(i)) continue;
    out.pixels.push_back(i);
    out.points_C.push_back(cloud.points_C[static_cast<std::size_t>(i)]);
  }
}

Result<std::unique_ptr<Segmenter>> createSegmenter(std::string_view name,
                                                   const SegmenterOptions& options) {
  if (Status s = validate(options); !s) return s.error();
  if (name == "direct") return std::unique_ptr<Segmenter>(new DirectSegmenter(options));
  if (name == "erosion") return makeErosionSegmenter(options);
  if (name == "expansion-reference") return makeExpansionReferenceSegmenter(options);
  if (name == "expansion") return makeExpansionSegmenter(options);
  std::string known;
  for (const char* n : kSegmenterNames) known += std::string(known.empty() ? "" : ", ") + n;
  return makeError(
      ErrorCode::kInvalidArgument,
      "unknown segmentation method \"" + std::string(name) + "\" (known: " + known + ")");
}

Result<FrameSegmentation> segmentFrame(const Segmenter& segmenter, const OrganizedCloud& cloud,
                                       const InstanceMask& mask, const ClassRegistry& classes,
                                       const std::optional<Plane>& support_plane_C) {
  if (support_plane_C) {
    const double n = support_plane_C->normal.norm();
    if (!support_plane_C->normal.allFinite() || !std::isfinite(support_plane_C->d) ||
        std::fabs(n - 1.0) > 1e-3) {
      return makeError(ErrorCode::kInvalidArgument,
                       "support plane needs a finite unit normal and a finite offset");
    }
  }
  if (mask.width != cloud.width || mask.height != cloud.height) {
    return makeError(ErrorCode::kInvalidArgument,
                     "mask is " + std::to_string(mask.width) + "x" + std::to_string(mask.height) +
                         " but the cloud is " + std::to_string(cloud.width) + "x" +
                         std::to_string(cloud.height));
  }
  if (cloud.points_C.size() != static_cast<std::size_t>(cloud.width) * cloud.height ||
      mask.ids.size() != cloud.points_C.size()) {
    return makeError(ErrorCode::kInvalidArgument, "cloud or mask size disagrees with its shape");
  }
  for (const InstanceInfo& inst : mask.instances) {
    if (inst.id == 0 || inst.id > 65535) {
      return makeError(ErrorCode::kOutOfRange, "instance ids must be in [1, 65535]");
    }
  }
  const SegmenterOptions& o = segmenter.options();
  FrameSegmentation out;
  out.method = std::string(segmenter.name());
  out.voxel_m = o.voxel_m;
  switch (o.support_plane.mode) {
    case SupportPlaneOptions::Mode::kOff:
      break;
    case SupportPlaneOptions::Mode::kGiven:
      out.support_plane_C = support_plane_C ? *support_plane_C : o.support_plane.plane_C;
      break;
    case SupportPlaneOptions::Mode::kRansac: {
      // A frame without a visible floor is not an error: segment without plane removal.
      auto plane = fitSupportPlane(cloud, o.support_plane);
      if (plane) out.support_plane_C = *plane;
      break;
    }
  }
  // A fitted plane may be a table or an object's top rather than the floor: then only its band
  // is support, so that what lies below it is kept.
  const bool band_only = o.support_plane.mode == SupportPlaneOptions::Mode::kRansac;
  const PointFilter filter(cloud, out.support_plane_C, o.support_plane.distance_m,
                           maxRangeM(o.voxel_m), band_only);
  for (const Detection2D& det : splitDetections(mask)) {
    Detection3D d = segmenter.segment(cloud, det, filter);
    d.colour = classes.colourOf(d.instance.class_name);
    out.detections.push_back(std::move(d));
  }
  return out;
}

}  // namespace semmap
