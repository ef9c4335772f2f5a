// The map's cells and their indexes: the open-addressing hash of packed keys, the 8 x 8 x 8
// block index the visibility rule walks, insertion and erasure that keep both in step, and the
// change and touch lists the object tracker and the store read. The fusion is in
// semantic_map.cpp.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>

#include "semmap/mapping/semantic_map.h"

namespace semmap {
namespace {

constexpr std::uint32_t kEmptySlot = ~std::uint32_t{0};

}  // namespace

std::size_t SemanticMap::slotOf(std::uint64_t key) const {
  return static_cast<std::size_t>((key * 0x9E3779B97F4A7C15ull) >> shift_);
}

void SemanticMap::rehash(std::size_t capacity) {
  index_.assign(capacity, kEmptySlot);
  shift_ = 64;
  for (std::size_t c = capacity; c > 1; c >>= 1) --shift_;
  const std::size_t mask = capacity - 1;
  for (std::size_t i = 0; i < entries_.size(); ++i) {
    std::size_t s = slotOf(entries_[i].key);
    while (index_[s] != kEmptySlot) s = (s + 1) & mask;
    index_[s] = static_cast<std::uint32_t>(i);
  }
}

std::int64_t SemanticMap::findIndex(std::uint64_t key) const {
  const std::size_t mask = index_.size() - 1;
  for (std::size_t s = slotOf(key);; s = (s + 1) & mask) {
    const std::uint32_t i = index_[s];
    if (i == kEmptySlot) return -1;
    if (entries_[i].key == key) return i;
  }
}

std::uint32_t SemanticMap::findOrInsert(std::uint64_t key) {
  if (2 * (entries_.size() + 1) > index_.size()) rehash(2 * index_.size());
  const std::size_t mask = index_.size() - 1;
  std::size_t s = slotOf(key);
  for (;; s = (s + 1) & mask) {
    const std::uint32_t i = index_[s];
    if (i == kEmptySlot) break;
    if (entries_[i].key == key) return i;
  }
  index_[s] = static_cast<std::uint32_t>(entries_.size());
  entries_.push_back(Entry{key, MapCell{}});
  noteBlockCell(key, true);
  return index_[s];
}

namespace {

constexpr std::uint64_t kFieldMask = (std::uint64_t{1} << 21) - 1;

// The block of a packed key (each 21-bit field divided by 8), and the cell's bit in it.
std::uint64_t blockKeyOf(std::uint64_t key) {
  return (((key >> 42) & kFieldMask) >> 3) << 42 | (((key >> 21) & kFieldMask) >> 3) << 21 |
         ((key & kFieldMask) >> 3);
}

unsigned blockBitOf(std::uint64_t key) {
  return static_cast<unsigned>(((key >> 42) & 7) << 6 | ((key >> 21) & 7) << 3 | (key & 7));
}

std::uint64_t cellKeyOf(std::uint64_t block, unsigned bit) {
  return (((block >> 42) & kFieldMask) << 3 | (bit >> 6)) << 42 |
         (((block >> 21) & kFieldMask) << 3 | ((bit >> 3) & 7)) << 21 |
         ((block & kFieldMask) << 3 | (bit & 7));
}

}  // namespace

void SemanticMap::noteBlockCell(std::uint64_t key, bool present) {
  const std::uint64_t block = blockKeyOf(key);
  const unsigned bit = blockBitOf(key);
  const auto found = block_index_.find(block);
  if (present) {
    std::uint32_t b = 0;
    if (found == block_index_.end()) {
      b = static_cast<std::uint32_t>(blocks_.size());
      blocks_.push_back(Block{block, {}});
      block_index_.emplace(block, b);
    } else {
      b = found->second;
    }
    blocks_[b].bits[bit >> 6] |= std::uint64_t{1} << (bit & 63);
    return;
  }
  if (found == block_index_.end()) return;
  const std::uint32_t b = found->second;
  Block& here = blocks_[b];
  here.bits[bit >> 6] &= ~(std::uint64_t{1} << (bit & 63));
  if (std::any_of(here.bits.begin(), here.bits.end(), [](std::uint64_t w) { return w != 0; })) {
    return;
  }
  // The block is empty: the last one moves into its place.
  block_index_.erase(found);
  const auto last = static_cast<std::uint32_t>(blocks_.size() - 1);
  if (b != last) {
    blocks_[b] = blocks_[last];
    block_index_[blocks_[b].key] = b;
  }
  blocks_.pop_back();
}

// The indices of the cells, in decreasing order, of every block whose cell centres may reach
// the view: in front of the camera between 0.05 m and max_view_depth_m, and projecting into
// the image. The sphere around a block's cell centres is tested against the planes bounding
// that view, with a margin of a voxel (and of the float rounding of far coordinates), so that
// no cell the rule would judge seen is left out; the rest cost nothing.
void SemanticMap::viewCandidates(const Eigen::Isometry3d& T_map_sensor, const PinholeIntrinsics& K,
                                 std::vector<std::uint32_t>& out) const {
  out.clear();
  const double voxel = options_.voxel_m;
  const Eigen::Isometry3d T_S_M = T_map_sensor.inverse();
  const Eigen::Vector3d o_M = T_map_sensor.translation();
  const double radius = 3.5 * std::sqrt(3.0) * voxel;
  const double far = options_.max_view_depth_m;
  // The image's side planes through the optical centre: n . p >= 0 inside.
  const std::array<Eigen::Vector3d, 4> planes = {
      Eigen::Vector3d(K.fx, 0.0, K.cx).normalized(),
      Eigen::Vector3d(-K.fx, 0.0, K.width - K.cx).normalized(),
      Eigen::Vector3d(0.0, K.fy, K.cy).normalized(),
      Eigen::Vector3d(0.0, -K.fy, K.height - K.cy).normalized()};
  constexpr double kOffset = static_cast<double>(std::int64_t{1} << 17);  // blocks per field
  for (const Block& b : blocks_) {
    const Eigen::Vector3d c_M(
        (static_cast<double>((b.key >> 42) & kFieldMask) - kOffset) * 8.0 * voxel + 4.0 * voxel,
        (static_cast<double>((b.key >> 21) & kFieldMask) - kOffset) * 8.0 * voxel + 4.0 * voxel,
        (static_cast<double>(b.key & kFieldMask) - kOffset) * 8.0 * voxel + 4.0 * voxel);
    const double r =
        radius + voxel + 1e-5 * (c_M.cwiseAbs().maxCoeff() + o_M.cwiseAbs().maxCoeff());
    const Eigen::Vector3d c_S = T_S_M * c_M;
    if (c_S.z() + r < 0.05 || c_S.z() - r > far) continue;
    bool outside = false;
    for (const Eigen::Vector3d& n : planes) outside = outside || n.dot(c_S) < -r;
    if (outside) continue;
    for (unsigned w = 0; w < 8; ++w) {
      for (std::uint64_t bits = b.bits[w]; bits != 0; bits &= bits - 1) {
        const auto bit = static_cast<unsigned>(w * 64 + __builtin_ctzll(bits));
        const std::int64_t i = findIndex(cellKeyOf(b.key, bit));
        if (i >= 0) out.push_back(static_cast<std::uint32_t>(i));
      }
    }
  }
  std::sort(out.begin(), out.end(), std::greater<>());
}

void SemanticMap::eraseAt(std::uint32_t index) {
  noteBlockCell(entries_[index].key, false);
  const std::size_t mask = index_.size() - 1;
  // Remove the slot pointing at `index`, then shift later slots of the probe chain back.
  std::size_t hole = slotOf(entries_[index].key);
  while (index_[hole] != index) hole = (hole + 1) & mask;
  for (std::size_t j = (hole + 1) & mask; index_[j] != kEmptySlot; j = (j + 1) & mask) {
    const std::size_t home = slotOf(entries_[index_[j]].key);
    // Entry j may fill the hole when its home does not lie cyclically in (hole, j].
    const bool home_in_between =
        hole <= j ? (home > hole && home <= j) : (home > hole || home <= j);
    if (!home_in_between) {
      index_[hole] = index_[j];
      hole = j;
    }
  }
  index_[hole] = kEmptySlot;
  // Keep the cells dense: the last entry moves into the freed place.
  const auto last = static_cast<std::uint32_t>(entries_.size() - 1);
  if (index != last) {
    std::size_t s = slotOf(entries_[last].key);
    while (index_[s] != last) s = (s + 1) & mask;
    index_[s] = index;
    entries_[index] = entries_[last];
  }
  entries_.pop_back();
}

bool SemanticMap::inRange(const Eigen::Vector3f& p_map) const {
  const double limit = static_cast<double>((1 << 20) - 1) * options_.voxel_m;
  return p_map.allFinite() && p_map.cast<double>().cwiseAbs().maxCoeff() < limit;
}

const MapCell* SemanticMap::find(const VoxelKey& key) const {
  const std::int64_t i = findIndex(packVoxelKey(key));
  return i < 0 ? nullptr : &entries_[static_cast<std::size_t>(i)].cell;
}

void SemanticMap::forEach(const std::function<void(const VoxelKey&, const MapCell&)>& f) const {
  for (const Entry& e : entries_) f(unpackVoxelKey(e.key), e.cell);
}

void SemanticMap::noteChange(std::uint64_t key, std::uint32_t object) {
  touched_.push_back(key);
  if (all_changed_) return;
  // Past half the map a full regrouping is cheaper than following the changes.
  if (changes_.size() > 1024 && changes_.size() > entries_.size() / 2) {
    all_changed_ = true;
    changes_.clear();
    return;
  }
  changes_.push_back({key, object});
}

MapChanges SemanticMap::takeChanges() {
  MapChanges out{all_changed_, {}};
  out.cells.swap(changes_);
  all_changed_ = false;
  return out;
}

void SemanticMap::setProbability(const VoxelKey& key, ClassId c, float p) {
  if (c >= class_names_.size() || !std::isfinite(p)) return;
  const std::uint64_t packed = packVoxelKey(key);
  MapCell& cell = entries_[findOrInsert(packed)].cell;
  noteChange(packed, cell.object);
  int slot = -1;
  for (int s = 0; s < MapCell::kSlots; ++s) {
    if (cell.classes[s] == c) slot = s;
  }
  for (int s = 0; slot < 0 && s < MapCell::kSlots; ++s) {
    if (cell.classes[s] == kNoClass) slot = s;
  }
  if (slot < 0) {
    slot = 0;
    for (int s = 1; s < MapCell::kSlots; ++s) {
      if (cell.p[s] < cell.p[slot]) slot = s;
    }
  }
  cell.classes[slot] = c;
  cell.p[slot] = std::clamp(p, 0.0f, 1.0f);
}

void SemanticMap::setObject(const VoxelKey& key, std::uint32_t object) {
  const std::uint64_t packed = packVoxelKey(key);
  const std::int64_t i = findIndex(packed);
  if (i < 0) return;
  MapCell& cell = entries_[static_cast<std::size_t>(i)].cell;
  if (cell.object == object) return;
  if (object == 0) {
    cell.evidence = 0;
  } else if (cell.object == 0 || cell.evidence == 0) {
    cell.evidence = 1;
  }
  cell.object = object;
  touched_.push_back(packed);
}

void SemanticMap::clear() {
  entries_.clear();
  blocks_.clear();
  block_index_.clear();
  rehash(1024);
  changes_.clear();
  all_changed_ = true;
  touched_.clear();
  all_touched_ = true;
}

SemanticMap::Touched SemanticMap::takeTouched() {
  Touched out{all_touched_, {}};
  out.keys.swap(touched_);
  all_touched_ = false;
  return out;
}

void SemanticMap::restoreCell(const VoxelKey& key, const MapCell& cell) {
  entries_[findOrInsert(packVoxelKey(key))].cell = cell;
  all_changed_ = true;
  all_touched_ = true;
}

std::size_t SemanticMap::memoryBytes() const {
  // The block index's hash table: a node (key, value and the next pointer) per block and a
  // bucket pointer.
  const std::size_t block_table =
      block_index_.size() * (sizeof(std::pair<const std::uint64_t, std::uint32_t>) + 8) +
      block_index_.bucket_count() * sizeof(void*);
  return entries_.capacity() * sizeof(Entry) + index_.capacity() * sizeof(std::uint32_t) +
         blocks_.capacity() * sizeof(Block) + block_table;
}
}  // namespace semmap
