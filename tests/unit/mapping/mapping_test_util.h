#pragma once
// What the mapping tests share.

#include "semmap/mapping/semantic_map.h"

namespace semmap::test {

/// The options every number in the map and export tests is derived with, spelled out: the
/// defaults may be retuned.
inline FusionOptions testOptions() {
  FusionOptions o;
  o.voxel_m = 0.05;
  o.k = 0.85;
  o.min_probability = 0.2;
  o.core_probability = 0.5;
  o.prune_below = 0.02;
  o.surface_band_m = 0.03;
  o.max_view_depth_m = 6.0;
  o.decay = true;
  o.min_object_voxels = 3;
  return o;
}

}  // namespace semmap::test
