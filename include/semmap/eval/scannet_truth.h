#pragma once
// ScanNet's aggregated instances as ground-truth boxes: <scene>_vh_clean.aggregation.json (its
// segGroups: id, objectId, segments, label), <scene>_vh_clean_2.0.010000.segs.json (segIndices,
// one mesh segment per vertex of the mesh) and the mesh <scene>_vh_clean_2.ply, read with PCL's
// PLY reader. Each instance's box is the axis-aligned box of its vertices in the scene's world
// frame, the frame of pose/N.txt.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "semmap/core/result.h"
#include "semmap/core/types.h"

namespace semmap::eval {

/// One aggregated instance.
struct ScanNetInstance {
  std::uint32_t object_id = 0;  ///< segGroups' objectId
  /// The id instance-filt/N.png gives it: objectId + 1 (0 is unannotated).
  std::uint32_t instance_id = 0;
  std::string label;       ///< the raw label of the annotation
  std::string class_name;  ///< through the tsv, as the masks' labels (recording/scannet_labels.h)
  Aabb box;                ///< of its vertices, world frame
  std::size_t vertices = 0;
};

/// The instances of a scene and the files they came from.
struct ScanNetTruth {
  std::string aggregation_file, segs_file, mesh_file, label_tsv;
  std::vector<ScanNetInstance> instances;
};

/// The file names of the scene folder `dir` (named <scene>): the aggregation is
/// <scene>_vh_clean.aggregation.json, or <scene>.aggregation.json when only that is there.
struct ScanNetTruthFiles {
  std::string aggregation, segs, mesh;
};
ScanNetTruthFiles scanNetTruthFiles(const std::string& dir);

/// The aggregated instances of the ScanNet scene in `dir`, or nullopt when the folder holds no
/// aggregation file. With one, the segs file, the mesh and the label tsv (in the folder or
/// beside it) must be there too; a file that cannot be read or parsed, a segment no vertex
/// has, a segIndices list whose length is not the mesh's vertex count, or a label the tsv
/// lacks is an error that names the file. Instances without a vertex are left out.
Result<std::optional<ScanNetTruth>> readScanNetTruth(const std::string& dir,
                                                     bool nyu40_labels = false);

}  // namespace semmap::eval
