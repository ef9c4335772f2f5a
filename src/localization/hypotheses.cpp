#include "semmap/localization/hypotheses.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <unordered_map>

#include <Eigen/Geometry>

#include "semmap/geometry/transform.h"

namespace semmap {
namespace {

float diagonal(const Aabb& box) { return box.empty() ? 0.0f : (box.max - box.min).norm(); }

// Share of `box`'s volume inside `other`; flat sides count as 1 cm thick.
double shareInside(const Aabb& box, const Aabb& other) {
  if (box.empty() || other.empty()) return 0.0;
  double inside = 1.0, whole = 1.0;
  for (int a = 0; a < 3; ++a) {
    const double lo = box.min[a], hi = std::max(box.max[a], box.min[a] + 0.01f);
    const double overlap = std::min<double>(hi, other.max[a]) - std::max<double>(lo, other.min[a]);
    inside *= std::max(0.0, overlap);
    whole *= hi - lo;
  }
  return whole > 0.0 ? std::min(1.0, inside / whole) : 0.0;
}

double centroidTerm(double distance_m, const HypothesisOptions& options) {
  const double s = options.centroid_sigma_m;
  return std::exp(-0.5 * distance_m * distance_m / (s * s));
}

}  // namespace

std::vector<Correspondence> classCorrespondences(
    const std::vector<LocalizeDetection>& detections, const std::vector<SemanticObject>& objects,
    const HypothesisOptions& options, const std::optional<Eigen::Isometry3d>& T_map_prior,
    double gate_m) {
  std::vector<Correspondence> out;
  for (std::size_t d = 0; d < detections.size(); ++d) {
    const LocalizeDetection& det = detections[d];
    for (std::size_t o = 0; o < objects.size(); ++o) {
      const SemanticObject& obj = objects[o];
      if (obj.class_name != det.class_name) continue;
      // A view of an object is never much larger than the object.
      if (diagonal(det.box_P) > diagonal(obj.box) + options.extent_slack_m) continue;
      if (T_map_prior) {
        const Eigen::Vector3f c = T_map_prior->cast<float>() * det.centroid_P;
        if ((c - obj.centroid).norm() > gate_m) continue;
      }
      out.push_back({d, o});
    }
  }
  return out;
}

std::size_t matchedDetections(const std::vector<Correspondence>& correspondences) {
  std::vector<std::size_t> seen;
  for (const Correspondence& c : correspondences) seen.push_back(c.detection);
  std::sort(seen.begin(), seen.end());
  return static_cast<std::size_t>(std::unique(seen.begin(), seen.end()) - seen.begin());
}

std::vector<Eigen::Isometry3d> makeHypotheses(const std::vector<LocalizeDetection>& detections,
                                              const std::vector<SemanticObject>& objects,
                                              const std::vector<Correspondence>& correspondences,
                                              PoseDof dof, const HypothesisOptions& options) {
  std::vector<Eigen::Isometry3d> out;
  const double gate = options.centroid_gate_m;
  const std::size_t n = correspondences.size();
  auto distinct = [](const Correspondence& a, const Correspondence& b) {
    return a.detection != b.detection && a.object != b.object;
  };
  auto det = [&](const Correspondence& c) {
    return detections[c.detection].centroid_P.cast<double>();
  };
  auto obj = [&](const Correspondence& c) { return objects[c.object].centroid.cast<double>(); };
  // Distances between two detections and between their objects agree (rigid motion).
  auto agree = [&](const Correspondence& a, const Correspondence& b, bool planar) {
    Eigen::Vector3d dc = det(b) - det(a), dm = obj(b) - obj(a);
    if (planar) dc.z() = dm.z() = 0.0;
    return std::fabs(dc.norm() - dm.norm()) <= 2.0 * gate;
  };
  if (dof == PoseDof::kPlanar) {
    for (std::size_t i = 0; i < n && out.size() < options.max_hypotheses; ++i) {
      const Correspondence& a = correspondences[i];
      if (std::fabs(det(a).z() - obj(a).z()) > gate) continue;
      for (std::size_t j = i + 1; j < n && out.size() < options.max_hypotheses; ++j) {
        const Correspondence& b = correspondences[j];
        if (!distinct(a, b) || std::fabs(det(b).z() - obj(b).z()) > gate) continue;
        if (!agree(a, b, true)) continue;
        const Eigen::Vector2d dc = (det(b) - det(a)).head<2>(), dm = (obj(b) - obj(a)).head<2>();
        // Objects closer than the gate give no heading.
        if (dc.norm() < gate || dm.norm() < gate) continue;
        const double yaw = std::atan2(dm.y(), dm.x()) - std::atan2(dc.y(), dc.x());
        const Eigen::Matrix3d R =
            Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
        Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
        T.linear() = R;
        const Eigen::Vector3d t = 0.5 * (obj(a) - R * det(a) + obj(b) - R * det(b));
        T.translation() = Eigen::Vector3d(t.x(), t.y(), 0.0);
        out.push_back(T);
      }
    }
    return out;
  }
  for (std::size_t i = 0; i < n && out.size() < options.max_hypotheses; ++i) {
    for (std::size_t j = i + 1; j < n && out.size() < options.max_hypotheses; ++j) {
      const Correspondence& a = correspondences[i];
      const Correspondence& b = correspondences[j];
      if (!distinct(a, b) || !agree(a, b, false)) continue;
      for (std::size_t k = j + 1; k < n && out.size() < options.max_hypotheses; ++k) {
        const Correspondence& c = correspondences[k];
        if (!distinct(a, c) || !distinct(b, c) || !agree(a, c, false) || !agree(b, c, false)) {
          continue;
        }
        Eigen::Matrix3d src, dst;
        src << det(a), det(b), det(c);
        dst << obj(a), obj(b), obj(c);
        // Nearly collinear triples leave the roll about their line free.
        const double area = (src.col(1) - src.col(0)).cross(src.col(2) - src.col(0)).norm();
        if (area < gate * gate) continue;
        const Eigen::Matrix4d M = Eigen::umeyama(src, dst, false);
        Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
        T.linear() = M.topLeftCorner<3, 3>();
        T.translation() = M.topRightCorner<3, 1>();
        out.push_back(T);
      }
    }
  }
  return out;
}

const std::vector<Eigen::Vector3f>* ObjectCells::find(std::uint32_t id) const {
  const auto it = std::lower_bound(ids.begin(), ids.end(), id);
  if (it == ids.end() || *it != id) return nullptr;
  return &centres_map[static_cast<std::size_t>(it - ids.begin())];
}

ObjectCells objectCells(const SemanticMap& map) {
  std::map<std::uint32_t, std::vector<Eigen::Vector3f>> by_id;
  map.forEach([&](const VoxelKey& key, const MapCell& cell) {
    if (const std::uint32_t id = map.objectOf(cell); id != 0) {
      by_id[id].push_back(map.centreOf(key));
    }
  });
  ObjectCells out;
  for (auto& [id, centres] : by_id) {
    out.ids.push_back(id);
    out.centres_map.push_back(std::move(centres));
  }
  return out;
}

HypothesisScore scoreHypothesis(const SemanticMap& map, const std::vector<SemanticObject>& objects,
                                const std::vector<LocalizeDetection>& detections,
                                const Eigen::Isometry3d& T_map_P,
                                const HypothesisOptions& options) {
  HypothesisScore out;
  if (detections.empty()) return out;
  const Eigen::Isometry3f T = T_map_P.cast<float>();
  const int r = std::max(0, options.support_cells);
  // Agreement of every (detection, object) pair of one class.
  struct Pair {
    double agreement;
    std::size_t detection, object;
    double residual_m;
  };
  std::vector<Pair> pairs;
  constexpr std::size_t kMaxPoints = 300;  // points looked up per detection
  for (std::size_t d = 0; d < detections.size(); ++d) {
    const LocalizeDetection& det = detections[d];
    const ClassId cls = map.findClass(det.class_name);
    if (cls == kNoClass) continue;
    // Support: per object id, the detection's points with one of its cells of this class near.
    std::unordered_map<std::uint32_t, std::size_t> support;
    std::size_t looked = 0;
    const std::size_t step = std::max<std::size_t>(1, det.points_P.size() / kMaxPoints);
    for (std::size_t i = 0; i < det.points_P.size(); i += step) {
      ++looked;
      const Eigen::Vector3f p = T * det.points_P[i];
      if (!map.inRange(p)) continue;
      const VoxelKey k = map.keyOf(p);
      std::uint32_t found = 0;
      for (int dx = -r; dx <= r && found == 0; ++dx) {
        for (int dy = -r; dy <= r && found == 0; ++dy) {
          for (int dz = -r; dz <= r && found == 0; ++dz) {
            const MapCell* c = map.find(VoxelKey{k.x + dx, k.y + dy, k.z + dz});
            if (c != nullptr && c->topClass() == cls) found = map.objectOf(*c);
          }
        }
      }
      if (found != 0) ++support[found];
    }
    const Eigen::Vector3f c_map = T * det.centroid_P;
    const Aabb box_map = transformedBox(det.box_P, T);
    for (std::size_t o = 0; o < objects.size(); ++o) {
      const SemanticObject& obj = objects[o];
      if (obj.class_name != det.class_name) continue;
      const double dist = (c_map - obj.centroid).norm();
      Aabb grown = obj.box;
      grown.min.array() -= static_cast<float>(options.box_margin_m);
      grown.max.array() += static_cast<float>(options.box_margin_m);
      const auto it = support.find(obj.id);
      const double s = it == support.end() || looked == 0
                           ? 0.0
                           : static_cast<double>(it->second) / static_cast<double>(looked);
      const double a = (centroidTerm(dist, options) + shareInside(box_map, grown) + s) / 3.0;
      if (a > 0.01) pairs.push_back({a, d, o, dist});
    }
  }
  std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) {
    if (a.agreement != b.agreement) return a.agreement > b.agreement;
    return a.detection != b.detection ? a.detection < b.detection : a.object < b.object;
  });
  std::vector<bool> det_used(detections.size(), false), obj_used(objects.size(), false);
  double total = 0.0;
  for (const Pair& p : pairs) {
    if (det_used[p.detection] || obj_used[p.object]) continue;
    det_used[p.detection] = obj_used[p.object] = true;
    total += p.agreement;
    out.matches.push_back({detections[p.detection].instance, detections[p.detection].class_name,
                           objects[p.object].id, p.residual_m});
  }
  out.score = total / static_cast<double>(detections.size());
  return out;
}

double preScore(const std::vector<SemanticObject>& objects,
                const std::vector<LocalizeDetection>& detections, const Eigen::Isometry3d& T_map_P,
                const HypothesisOptions& options) {
  const Eigen::Isometry3f T = T_map_P.cast<float>();
  double total = 0.0;
  for (const LocalizeDetection& det : detections) {
    const Eigen::Vector3f c = T * det.centroid_P;
    double best = 0.0;
    for (const SemanticObject& obj : objects) {
      if (obj.class_name != det.class_name) continue;
      const double d = (c - obj.centroid).norm();
      if (d <= options.centroid_gate_m) best = std::max(best, centroidTerm(d, options));
    }
    total += best;
  }
  return total;
}

Vector6d poseDifference(const Eigen::Isometry3d& from, const Eigen::Isometry3d& to) {
  Vector6d d;
  d.head<3>() = to.translation() - from.translation();
  const Eigen::AngleAxisd aa(to.linear() * from.linear().transpose());
  d.tail<3>() = aa.angle() * aa.axis();
  return d;
}

}  // namespace semmap
