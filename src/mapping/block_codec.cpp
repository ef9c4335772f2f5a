#include "semmap/mapping/block_codec.h"

#include <cstring>
#include <utility>
#include <vector>

namespace semmap {

namespace {

// Block layout, little-endian: per cell, u16 offset (dx | dy << 3 | dz << 6), u8 mask of the
// class slots in use (bit s = slot s), per slot in use (u16 class id, f32 probability), u32
// object, u32 last_observed, u16 observations, u8 evidence. Slots keep their positions, so that a
// restored cell equals the saved one field for field. Blocks stored before cells had evidence
// (the same without its byte) are rewritten by blockWithEvidence().
constexpr int kBlockSide = 1 << kBlockBits;

std::int32_t floorShift(std::int32_t v) {
  return v >= 0 ? v / kBlockSide : -((-v + kBlockSide - 1) / kBlockSide);
}

template <class T>
void put(std::string& out, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  out.append(b, sizeof(T));
}

template <class T>
bool take(std::string_view& in, T& v) {
  if (in.size() < sizeof(T)) return false;
  std::memcpy(&v, in.data(), sizeof(T));
  in.remove_prefix(sizeof(T));
  return true;
}

}  // namespace

std::uint64_t blockOf(const VoxelKey& key) {
  return packVoxelKey(VoxelKey{floorShift(key.x), floorShift(key.y), floorShift(key.z)});
}

std::string encodeBlock(const SemanticMap& map, std::uint64_t block) {
  const VoxelKey b = unpackVoxelKey(block);
  std::string out;
  for (int dz = 0; dz < kBlockSide; ++dz) {
    for (int dy = 0; dy < kBlockSide; ++dy) {
      for (int dx = 0; dx < kBlockSide; ++dx) {
        const MapCell* cell =
            map.find(VoxelKey{b.x * kBlockSide + dx, b.y * kBlockSide + dy, b.z * kBlockSide + dz});
        if (cell == nullptr) continue;
        put(out, static_cast<std::uint16_t>(dx | dy << kBlockBits | dz << (2 * kBlockBits)));
        std::uint8_t slots = 0;
        for (int s = 0; s < MapCell::kSlots; ++s) {
          if (cell->classes[s] != kNoClass) slots |= static_cast<std::uint8_t>(1u << s);
        }
        put(out, slots);
        for (int s = 0; s < MapCell::kSlots; ++s) {
          if (cell->classes[s] == kNoClass) continue;
          put(out, cell->classes[s]);
          put(out, cell->p[s]);
        }
        put(out, cell->object);
        put(out, cell->last_observed);
        put(out, cell->observations);
        put(out, cell->evidence);
      }
    }
  }
  return out;
}

Status decodeBlock(std::uint64_t block, std::string_view bytes, SemanticMap& map) {
  const VoxelKey b = unpackVoxelKey(block);
  std::vector<std::pair<VoxelKey, MapCell>> cells;
  const auto broken = [] { return makeError(ErrorCode::kIo, "a stored map block is corrupt"); };
  while (!bytes.empty()) {
    std::uint16_t offset = 0;
    std::uint8_t slots = 0;
    if (!take(bytes, offset) || !take(bytes, slots) ||
        offset >= kBlockSide * kBlockSide * kBlockSide || slots >= (1u << MapCell::kSlots)) {
      return broken();
    }
    MapCell cell;
    for (int s = 0; s < MapCell::kSlots; ++s) {
      if ((slots & (1u << s)) == 0) continue;
      if (!take(bytes, cell.classes[s]) || !take(bytes, cell.p[s])) return broken();
      if (cell.classes[s] >= map.classNames().size() || !(cell.p[s] >= 0.0f && cell.p[s] <= 1.0f)) {
        return broken();
      }
    }
    if (!take(bytes, cell.object) || !take(bytes, cell.last_observed) ||
        !take(bytes, cell.observations) || !take(bytes, cell.evidence) ||
        cell.evidence > kMaxEvidence || (cell.object == 0 && cell.evidence != 0)) {
      return broken();
    }
    const int dx = offset & (kBlockSide - 1);
    const int dy = (offset >> kBlockBits) & (kBlockSide - 1);
    const int dz = offset >> (2 * kBlockBits);
    cells.push_back(
        {VoxelKey{b.x * kBlockSide + dx, b.y * kBlockSide + dy, b.z * kBlockSide + dz}, cell});
  }
  for (const auto& [key, cell] : cells) map.restoreCell(key, cell);
  return {};
}

Result<std::string> blockWithEvidence(std::string_view bytes) {
  const auto broken = [] { return makeError(ErrorCode::kIo, "a stored map block is corrupt"); };
  std::string out;
  out.reserve(bytes.size() + bytes.size() / 16);
  while (!bytes.empty()) {
    std::uint16_t offset = 0;
    std::uint8_t slots = 0;
    if (!take(bytes, offset) || !take(bytes, slots) ||
        offset >= kBlockSide * kBlockSide * kBlockSide || slots >= (1u << MapCell::kSlots)) {
      return broken();
    }
    int used = 0;
    for (int s = 0; s < MapCell::kSlots; ++s) used += (slots >> s) & 1;
    // The slots, object, last_observed and observations, as they were.
    const std::size_t rest = static_cast<std::size_t>(used) * 6 + 4 + 4 + 2;
    if (bytes.size() < rest) return broken();
    std::uint32_t object = 0;
    std::memcpy(&object, bytes.data() + used * 6, sizeof(object));
    put(out, offset);
    put(out, slots);
    out.append(bytes.data(), rest);
    bytes.remove_prefix(rest);
    // The grouping of those days made every owned cell its object's: one frame of evidence.
    put(out, static_cast<std::uint8_t>(object != 0 ? 1 : 0));
  }
  return out;
}

}  // namespace semmap
