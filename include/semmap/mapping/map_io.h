#pragma once
// Exports and imports of a session map. The OctoMap files use the map's voxel as resolution;
// OctoMap's cell (k) spans [k, k + 1) * resolution exactly as semmap's, so cells map one to one
// (within OctoMap's +-32768 cells of the origin; cells beyond are skipped and counted).

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "semmap/core/result.h"
#include "semmap/core/types.h"
#include "semmap/mapping/semantic_map.h"

namespace semmap {

/// Which cells an export writes: those whose top class reaches min_probability (default: the
/// map's), optionally of one class and inside one box.
struct ExportFilter {
  std::optional<double> min_probability;
  std::optional<std::string> class_name;
  std::optional<Aabb> region;
};

struct ExportResult {
  std::string bytes;
  std::size_t cells = 0;    ///< cells written
  std::size_t skipped = 0;  ///< cells outside OctoMap's key range
};

/// OctoMap ColorOcTree (.ot): each cell with its top class's colour and the log-odds of that
/// class's probability (clamped to [0.001, 0.9999]). The header names the classes in comment
/// lines "# semmap class #rrggbb NAME", which OctoMap's readers skip. Opens in octovis; note that
/// viewers draw only nodes above their occupancy threshold (0.5 by default) while the map's objects
/// start at min_probability. octomap::AbstractOcTree::read gives a ColorOcTree back.
ExportResult exportColorOcTree(const SemanticMap& map, const ExportFilter& filter = {});

/// OctoMap binary occupancy (.bt) of the same cells, all occupied.
ExportResult exportBinaryOcTree(const SemanticMap& map, const ExportFilter& filter = {});

/// PLY (binary little endian) of the cell centres: x y z (float), red green blue (uchar),
/// class (ushort, index into the comment line "comment classes a,b,c"), probability (float).
ExportResult exportPly(const SemanticMap& map, const ExportFilter& filter = {});

/// JSON: {"voxel_m", "classes": [{"name", "colour"}], "voxels": [[x, y, z, class, p], ...]}
/// with x, y, z the cell centres and class an index into "classes".
ExportResult exportJson(const SemanticMap& map, const ExportFilter& filter = {});

/// The viewer's binary format (format=voxels), one page of cells in packed-key order:
///   "SMVX", uint32 version (1), uint32 n, n bytes of JSON {"voxel_m", "sequence" (last fused
///   frame), "classes": [{"name", "colour"}], "cells" (in this page), "total" (all the filter
///   admits), "next" (cursor of the following page, a decimal string, or null)} padded with
///   spaces to a 4-byte boundary, then per cell 16 bytes: int32 kx, ky, kz (cell k spans
///   [k, k + 1) * voxel_m, as in the map events), uint16 class index into "classes", uint16
///   probability * 65535. All little endian. Integer keys rather than centres, so that a cell of
///   a page and the same cell of a later map event compare equal.
inline constexpr char kVoxelPageMagic[] = "SMVX";
inline constexpr std::uint32_t kVoxelPageVersion = 1;
inline constexpr std::size_t kVoxelPagePrelude = 12;  ///< magic, version, n
inline constexpr std::size_t kVoxelRecordBytes = 16;

/// One page of at most `limit` cells with packed keys above `after` (all from the first when
/// unset).
ExportResult exportVoxelPage(const SemanticMap& map, const ExportFilter& filter,
                             std::optional<std::uint64_t> after, std::size_t limit);

/// Reads a .ot ColorOcTree, or a .ot / .bt OcTree, into the map. ColorOcTree leaves whose
/// probability is above the map's prune_below set that class's probability in their cells, the
/// class being the one whose colour equals the node's (the file's "# semmap class" lines first,
/// then the map's classes, then the registry's), else `default_class`; OcTree leaves count only
/// when occupied (OctoMap's threshold), as `default_class`. Fails, changing nothing, on bytes that
/// are not one complete OctoMap tree (the file is walked before OctoMap reads it), another tree
/// type, a resolution other than the map's, or more than 2^24 cells. Returns the number of cells
/// set.
Result<std::size_t> importOcTree(SemanticMap& map, std::string_view bytes,
                                 const std::string& default_class = "unknown");

}  // namespace semmap
