#pragma once
// Geometric definitions of the phrase grammar's relations on objects' axis-aligned boxes and
// centroids (map frame, z up, metres). Each test answers nothing when the relation does not hold,
// else a measure (m, smaller is a better match) that ranks the candidates. An object is never in
// a relation with itself (same id). Comparisons against a tolerance are inclusive, to
// kRelationEpsilon_m of float rounding.

#include <optional>

#include <Eigen/Core>

#include "semmap/core/types.h"
#include "semmap/language/phrase.h"
#include "semmap/mapping/objects.h"

namespace semmap {

/// Float slack added to every inclusive comparison (m): box corners are floats.
inline constexpr double kRelationEpsilon_m = 1e-4;

/// The relations' tolerances.
struct RelationOptions {
  double near_m = 0.5;                 ///< near: largest gap between the two boxes
  double support_tolerance_m = 0.05;   ///< on: |A's bottom - B's top| at most this
  double under_footprint_share = 0.5;  ///< under: share of A's footprint inside B's, at least
  double between_lateral_m = 0.5;      ///< between: largest x-y distance from the segment
  double direction_range_m = 2.0;      ///< front/behind/left/right: largest gap between the boxes
};

/// Euclidean distance between two boxes (m); 0 when they touch or overlap.
double boxGap_m(const Aabb& a, const Aabb& b);

/// Area (m^2) of the intersection of the boxes' x-y footprints; 0 when they only touch.
double footprintOverlap_m2(const Aabb& a, const Aabb& b);

/// Volume of a box (m^3); 0 when empty.
double boxVolume_m3(const Aabb& box);

/// near: boxGap_m(A, B) <= near_m; measure the gap.
std::optional<double> nearMeasure(const SemanticObject& a, const SemanticObject& b,
                                  const RelationOptions& options);

/// on (support): |A.min.z - B.max.z| <= support_tolerance_m and the footprints overlap with a
/// positive area; measure |A.min.z - B.max.z|.
std::optional<double> onMeasure(const SemanticObject& a, const SemanticObject& b,
                                const RelationOptions& options);

/// under: A's top lies below B's top by at least support_tolerance_m and at least
/// under_footprint_share of A's footprint lies inside B's (a box under a table, within its
/// legs); measure B.max.z - A.max.z.
std::optional<double> underMeasure(const SemanticObject& a, const SemanticObject& b,
                                   const RelationOptions& options);

/// above: A.min.z >= B.max.z - support_tolerance_m and the footprints overlap with a positive
/// area; measure the vertical gap max(0, A.min.z - B.max.z). Everything on B is above it.
std::optional<double> aboveMeasure(const SemanticObject& a, const SemanticObject& b,
                                   const RelationOptions& options);

/// below: B is above A (the converse of above).
std::optional<double> belowMeasure(const SemanticObject& a, const SemanticObject& b,
                                   const RelationOptions& options);

/// between: in x-y, A's centroid projects strictly inside the segment from P's centroid to Q's
/// (0 < t < 1) and lies within between_lateral_m of it; P and Q distinct; measure that distance.
std::optional<double> betweenMeasure(const SemanticObject& a, const SemanticObject& p,
                                     const SemanticObject& q, const RelationOptions& options);

/// inside: A's centroid lies in B's box; measure the centroids' distance.
std::optional<double> insideMeasure(const SemanticObject& a, const SemanticObject& b);

/// in front of / behind / left of / right of B, as seen from `viewer_xy` (map x-y): with d the
/// unit x-y direction from the viewer to B's centroid and l = d turned 90 degrees to the left,
/// and o = A's centroid - B's centroid in x-y, A is in front when o.d < 0 and |o.l| <= |o.d|
/// (the 90-degree wedge towards the viewer), behind when o.d > 0 and |o.l| <= o.d, left when
/// o.l > 0 and |o.d| <= o.l, right when o.l < 0 and |o.d| <= -o.l (a diagonal is in both
/// wedges); and boxGap_m(A, B) <= direction_range_m. Nothing when the viewer is within 1 mm of
/// B's centroid in x-y. Measure the gap. `kind` is one of the four.
std::optional<double> directionMeasure(RelationKind kind, const SemanticObject& a,
                                       const SemanticObject& b, const Eigen::Vector2d& viewer_xy,
                                       const RelationOptions& options);

/// The binary, viewer-free relations by kind (near, on, under, above, below, inside); nothing
/// for the others.
std::optional<double> binaryMeasure(RelationKind kind, const SemanticObject& a,
                                    const SemanticObject& b, const RelationOptions& options);

}  // namespace semmap
