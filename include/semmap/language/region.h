#pragma once
// Named regions of a session's map ("kitchen", "hall"): a simple polygon in the map frame's
// x-y plane, optionally bounded in z by a floor and a ceiling height.

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "semmap/core/result.h"

namespace semmap {

/// A named region: a simple polygon (map frame, x-y, m) with optional floor and ceiling (map z,
/// m); without them it spans every height.
struct Region {
  std::string name;                      ///< canonical (see normalizeClassName), unique per map
  std::vector<Eigen::Vector2d> polygon;  ///< vertices in order (either winding), not closed
  std::optional<double> floor_z_m;       ///< lowest z inside the region, map frame
  std::optional<double> ceiling_z_m;     ///< highest z inside the region, map frame
};

/// The same name, vertices and heights, bit for bit.
inline bool operator==(const Region& a, const Region& b) {
  return a.name == b.name && a.polygon == b.polygon && a.floor_z_m == b.floor_z_m &&
         a.ceiling_z_m == b.ceiling_z_m;
}
inline bool operator!=(const Region& a, const Region& b) { return !(a == b); }

/// Checks one region: a non-empty name of letters, digits, spaces, '-' or '_'; at least three
/// finite vertices; a positive area; no two edges crossing; floor below ceiling when both given.
Status validateRegion(const Region& region);

/// Checks every region and that no two share a name (after normalizeClassName).
Status validateRegions(const std::vector<Region>& regions);

/// Whether the point (map frame, m) lies in the region: inside the polygon or on its border
/// in x-y, and between floor and ceiling (inclusive) when they are given.
bool regionContains(const Region& region, const Eigen::Vector3d& p_map);

/// The polygon's area (m^2, positive for either winding).
double regionArea(const Region& region);

/// The area centroid of the polygon (map x-y, m).
Eigen::Vector2d regionCentroid(const Region& region);

}  // namespace semmap
