#include "semmap/language/relations.h"

#include <algorithm>
#include <cmath>

namespace semmap {

namespace {

Eigen::Vector3d lo(const Aabb& b) { return b.min.cast<double>(); }
Eigen::Vector3d hi(const Aabb& b) { return b.max.cast<double>(); }

bool sameObject(const SemanticObject& a, const SemanticObject& b) { return a.id == b.id; }

double footprintArea_m2(const Aabb& a) {
  if (a.empty()) return 0.0;
  const Eigen::Vector3d e = hi(a) - lo(a);
  return e.x() * e.y();
}

}  // namespace

double boxGap_m(const Aabb& a, const Aabb& b) {
  const Eigen::Vector3d gap =
      (lo(a) - hi(b)).cwiseMax(lo(b) - hi(a)).cwiseMax(Eigen::Vector3d::Zero());
  return gap.norm();
}

double footprintOverlap_m2(const Aabb& a, const Aabb& b) {
  if (a.empty() || b.empty()) return 0.0;
  const double dx = std::min(hi(a).x(), hi(b).x()) - std::max(lo(a).x(), lo(b).x());
  const double dy = std::min(hi(a).y(), hi(b).y()) - std::max(lo(a).y(), lo(b).y());
  return dx > 0.0 && dy > 0.0 ? dx * dy : 0.0;
}

double boxVolume_m3(const Aabb& box) {
  if (box.empty()) return 0.0;
  const Eigen::Vector3d e = hi(box) - lo(box);
  return e.x() * e.y() * e.z();
}

std::optional<double> nearMeasure(const SemanticObject& a, const SemanticObject& b,
                                  const RelationOptions& options) {
  if (sameObject(a, b)) return std::nullopt;
  const double gap = boxGap_m(a.box, b.box);
  if (gap > options.near_m + kRelationEpsilon_m) return std::nullopt;
  return gap;
}

std::optional<double> onMeasure(const SemanticObject& a, const SemanticObject& b,
                                const RelationOptions& options) {
  if (sameObject(a, b)) return std::nullopt;
  const double dz = std::fabs(lo(a.box).z() - hi(b.box).z());
  if (dz > options.support_tolerance_m + kRelationEpsilon_m) return std::nullopt;
  if (footprintOverlap_m2(a.box, b.box) <= 0.0) return std::nullopt;
  return dz;
}

std::optional<double> underMeasure(const SemanticObject& a, const SemanticObject& b,
                                   const RelationOptions& options) {
  if (sameObject(a, b)) return std::nullopt;
  const double drop = hi(b.box).z() - hi(a.box).z();
  if (drop <= options.support_tolerance_m - kRelationEpsilon_m) return std::nullopt;
  const double area = footprintArea_m2(a.box);
  if (area <= 0.0) return std::nullopt;
  const double share = footprintOverlap_m2(a.box, b.box) / area;
  if (share + 1e-6 < options.under_footprint_share) return std::nullopt;
  return drop;
}

std::optional<double> aboveMeasure(const SemanticObject& a, const SemanticObject& b,
                                   const RelationOptions& options) {
  if (sameObject(a, b)) return std::nullopt;
  const double dz = lo(a.box).z() - hi(b.box).z();
  if (dz < -options.support_tolerance_m - kRelationEpsilon_m) return std::nullopt;
  if (footprintOverlap_m2(a.box, b.box) <= 0.0) return std::nullopt;
  return std::max(0.0, dz);
}

std::optional<double> belowMeasure(const SemanticObject& a, const SemanticObject& b,
                                   const RelationOptions& options) {
  return aboveMeasure(b, a, options);
}

std::optional<double> betweenMeasure(const SemanticObject& a, const SemanticObject& p,
                                     const SemanticObject& q, const RelationOptions& options) {
  if (sameObject(a, p) || sameObject(a, q) || sameObject(p, q)) return std::nullopt;
  const Eigen::Vector2d x = a.centroid.head<2>().cast<double>();
  const Eigen::Vector2d s = p.centroid.head<2>().cast<double>();
  const Eigen::Vector2d e = q.centroid.head<2>().cast<double>();
  const Eigen::Vector2d se = e - s;
  const double len2 = se.squaredNorm();
  if (len2 <= 1e-12) return std::nullopt;
  const double t = (x - s).dot(se) / len2;
  if (t <= 0.0 || t >= 1.0) return std::nullopt;
  const double lateral = (s + t * se - x).norm();
  if (lateral > options.between_lateral_m + kRelationEpsilon_m) return std::nullopt;
  return lateral;
}

std::optional<double> insideMeasure(const SemanticObject& a, const SemanticObject& b) {
  if (sameObject(a, b) || !b.box.contains(a.centroid)) return std::nullopt;
  return (a.centroid - b.centroid).cast<double>().norm();
}

std::optional<double> directionMeasure(RelationKind kind, const SemanticObject& a,
                                       const SemanticObject& b, const Eigen::Vector2d& viewer_xy,
                                       const RelationOptions& options) {
  if (sameObject(a, b)) return std::nullopt;
  const Eigen::Vector2d to_b = b.centroid.head<2>().cast<double>() - viewer_xy;
  if (to_b.norm() < 1e-3) return std::nullopt;
  const Eigen::Vector2d d = to_b.normalized();
  const Eigen::Vector2d l(-d.y(), d.x());
  const Eigen::Vector2d o = (a.centroid - b.centroid).head<2>().cast<double>();
  const double along = o.dot(d);
  const double side = o.dot(l);
  constexpr double kSlack = kRelationEpsilon_m;  // a diagonal lies in both wedges
  bool holds = false;
  switch (kind) {
    case RelationKind::kInFrontOf:
      holds = along < 0.0 && std::fabs(side) <= -along + kSlack;
      break;
    case RelationKind::kBehind:
      holds = along > 0.0 && std::fabs(side) <= along + kSlack;
      break;
    case RelationKind::kLeftOf:
      holds = side > 0.0 && std::fabs(along) <= side + kSlack;
      break;
    case RelationKind::kRightOf:
      holds = side < 0.0 && std::fabs(along) <= -side + kSlack;
      break;
    default:
      return std::nullopt;
  }
  if (!holds) return std::nullopt;
  const double gap = boxGap_m(a.box, b.box);
  if (gap > options.direction_range_m + kRelationEpsilon_m) return std::nullopt;
  return gap;
}

std::optional<double> binaryMeasure(RelationKind kind, const SemanticObject& a,
                                    const SemanticObject& b, const RelationOptions& options) {
  switch (kind) {
    case RelationKind::kNear:
      return nearMeasure(a, b, options);
    case RelationKind::kOn:
      return onMeasure(a, b, options);
    case RelationKind::kUnder:
      return underMeasure(a, b, options);
    case RelationKind::kAbove:
      return aboveMeasure(a, b, options);
    case RelationKind::kBelow:
      return belowMeasure(a, b, options);
    case RelationKind::kInside:
      return insideMeasure(a, b);
    default:
      return std::nullopt;
  }
}

}  // namespace semmap
