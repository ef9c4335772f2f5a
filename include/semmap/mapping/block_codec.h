#pragma once
// The map in blocks of 8 x 8 x 8 cells, as stores keep it: one byte string per block holding
// every field of its cells bit for bit, so that a map read back equals the map written.

#include <cstdint>
#include <string>
#include <string_view>

#include "semmap/core/result.h"
#include "semmap/core/types.h"
#include "semmap/mapping/semantic_map.h"

namespace semmap {

/// Cells per block side: 2^kBlockBits.
inline constexpr int kBlockBits = 3;

/// The block holding `key`, packed like a VoxelKey of block coordinates.
std::uint64_t blockOf(const VoxelKey& key);

/// The cells of one block (layout in block_codec.cpp); empty when the block holds no cell.
std::string encodeBlock(const SemanticMap& map, std::uint64_t block);
/// Puts a stored block's cells back into the map; fails, changing nothing, on bytes that are not
/// a block of this map (bad length, class ids the map does not have, probabilities outside
/// [0, 1]).
Status decodeBlock(std::uint64_t block, std::string_view bytes, SemanticMap& map);

/// A block stored before cells carried their owner's evidence, in today's layout: each owned
/// cell gets an evidence of 1, an unowned one 0. For the stores' migrations; fails on bytes that
/// are not such a block.
Result<std::string> blockWithEvidence(std::string_view bytes);

}  // namespace semmap
