#include "semmap/language/region.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <set>

#include "semmap/core/class_registry.h"

namespace semmap {

namespace {

double cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

double signedArea(const std::vector<Eigen::Vector2d>& poly) {
  double twice = 0.0;
  for (std::size_t i = 0; i < poly.size(); ++i) {
    twice += cross(poly[i], poly[(i + 1) % poly.size()]);
  }
  return 0.5 * twice;
}

// Whether the closed segments p1-p2 and q1-q2 share a point.
bool segmentsIntersect(const Eigen::Vector2d& p1, const Eigen::Vector2d& p2,
                       const Eigen::Vector2d& q1, const Eigen::Vector2d& q2) {
  auto orient = [](const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
    const double v = cross(b - a, c - a);
    return (v > 0.0) - (v < 0.0);
  };
  auto onSegment = [](const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                      const Eigen::Vector2d& c) {  // c collinear with a-b
    return c.x() >= std::min(a.x(), b.x()) && c.x() <= std::max(a.x(), b.x()) &&
           c.y() >= std::min(a.y(), b.y()) && c.y() <= std::max(a.y(), b.y());
  };
  const int o1 = orient(p1, p2, q1), o2 = orient(p1, p2, q2);
  const int o3 = orient(q1, q2, p1), o4 = orient(q1, q2, p2);
  if (o1 != o2 && o3 != o4) return true;
  return (o1 == 0 && onSegment(p1, p2, q1)) || (o2 == 0 && onSegment(p1, p2, q2)) ||
         (o3 == 0 && onSegment(q1, q2, p1)) || (o4 == 0 && onSegment(q1, q2, p2));
}

// Distance from p to the segment a-b.
double segmentDistance(const Eigen::Vector2d& p, const Eigen::Vector2d& a,
                       const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0.0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

}  // namespace

Status validateRegion(const Region& region) {
  if (region.name.empty()) return makeError(ErrorCode::kInvalidArgument, "a region needs a name");
  for (char c : region.name) {
    const auto u = static_cast<unsigned char>(c);
    if (std::isalnum(u) == 0 && c != ' ' && c != '-' && c != '_') {
      return makeError(
          ErrorCode::kInvalidArgument,
          "region \"" + region.name + "\": a name holds only letters, digits, spaces, '-' and '_'");
    }
  }
  const std::string who = "region \"" + region.name + "\": ";
  const auto& poly = region.polygon;
  if (poly.size() < 3) {
    return makeError(
        ErrorCode::kInvalidArgument,
        who + "a polygon needs at least 3 vertices, it has " + std::to_string(poly.size()));
  }
  for (std::size_t i = 0; i < poly.size(); ++i) {
    if (!poly[i].allFinite()) {
      return makeError(ErrorCode::kInvalidArgument,
                       who + "vertex " + std::to_string(i) + " is not a finite number");
    }
  }
  if (std::fabs(signedArea(poly)) <= 1e-9) {
    return makeError(ErrorCode::kInvalidArgument, who + "the polygon has no area");
  }
  // Non-adjacent edges must not touch (adjacent ones share their vertex only).
  const std::size_t n = poly.size();
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) {
      const bool adjacent = j == i + 1 || (i == 0 && j == n - 1);
      if (adjacent) continue;
      if (segmentsIntersect(poly[i], poly[(i + 1) % n], poly[j], poly[(j + 1) % n])) {
        return makeError(ErrorCode::kInvalidArgument, who + "edges " + std::to_string(i) + " and " +
                                                          std::to_string(j) +
                                                          " cross: the polygon must be simple");
      }
    }
  }
  const auto finite = [](const std::optional<double>& v) { return !v || std::isfinite(*v); };
  if (!finite(region.floor_z_m) || !finite(region.ceiling_z_m)) {
    return makeError(ErrorCode::kInvalidArgument, who + "floor and ceiling must be finite");
  }
  if (region.floor_z_m && region.ceiling_z_m && *region.floor_z_m >= *region.ceiling_z_m) {
    return makeError(ErrorCode::kInvalidArgument, who + "the floor must lie below the ceiling");
  }
  return {};
}

Status validateRegions(const std::vector<Region>& regions) {
  std::set<std::string> names;
  for (const Region& r : regions) {
    if (Status s = validateRegion(r); !s.ok()) return s;
    if (!names.insert(normalizeClassName(r.name)).second) {
      return makeError(ErrorCode::kInvalidArgument,
                       "two regions are named \"" + normalizeClassName(r.name) + "\"");
    }
  }
  return {};
}

bool regionContains(const Region& region, const Eigen::Vector3d& p_map) {
  if (region.floor_z_m && p_map.z() < *region.floor_z_m) return false;
  if (region.ceiling_z_m && p_map.z() > *region.ceiling_z_m) return false;
  const auto& poly = region.polygon;
  if (poly.size() < 3) return false;
  const Eigen::Vector2d p = p_map.head<2>();
  // On the border counts as inside (to 1e-9 m, rounding of the vertices' arithmetic).
  for (std::size_t i = 0; i < poly.size(); ++i) {
    if (segmentDistance(p, poly[i], poly[(i + 1) % poly.size()]) <= 1e-9) return true;
  }
  bool inside = false;  // crossings of a ray towards +x
  for (std::size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const Eigen::Vector2d& a = poly[i];
    const Eigen::Vector2d& b = poly[j];
    if ((a.y() > p.y()) != (b.y() > p.y())) {
      const double x = a.x() + (p.y() - a.y()) * (b.x() - a.x()) / (b.y() - a.y());
      if (p.x() < x) inside = !inside;
    }
  }
  return inside;
}

double regionArea(const Region& region) { return std::fabs(signedArea(region.polygon)); }

Eigen::Vector2d regionCentroid(const Region& region) {
  const auto& poly = region.polygon;
  const double a = signedArea(poly);
  if (poly.empty()) return Eigen::Vector2d::Zero();
  if (std::fabs(a) <= 1e-12) {
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const auto& v : poly) mean += v;
    return mean / static_cast<double>(poly.size());
  }
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  for (std::size_t i = 0; i < poly.size(); ++i) {
    const Eigen::Vector2d& p = poly[i];
    const Eigen::Vector2d& q = poly[(i + 1) % poly.size()];
    c += (p + q) * cross(p, q);
  }
  return c / (6.0 * a);
}

}  // namespace semmap
