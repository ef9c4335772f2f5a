#include "semmap/mapping/map_io.h"

#include <octomap/ColorOcTree.h>
#include <octomap/OcTree.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <sstream>
#include <vector>

#include <nlohmann/json.hpp>

#include "semmap/core/names.h"

namespace semmap {
namespace {

constexpr int kOctoMapHalfRange = 32768;  // octomap::OcTreeKey of coordinate 0
constexpr double kMinExportP = 0.001;
constexpr double kMaxExportP = 0.9999;

struct Exported {
  std::uint64_t key;  // packVoxelKey
  ClassId c;
  float p;
};

// The cells the filter admits, in the map's storage order.
std::vector<Exported> exportedCells(const SemanticMap& map, const ExportFilter& filter) {
  std::vector<Exported> cells;
  const double min_p = filter.min_probability.value_or(map.options().min_probability);
  ClassId only = kNoClass;
  if (filter.class_name) {
    only = map.findClass(*filter.class_name);
    if (only == kNoClass) return cells;  // a class the map never saw: nothing to write
  }
  map.forEach([&](const VoxelKey& key, const MapCell& cell) {
    const int top = cell.topSlot();
    if (top < 0 || cell.p[top] < min_p) return;
    if (only != kNoClass && cell.classes[top] != only) return;
    if (filter.region && !filter.region->contains(map.centreOf(key))) return;
    cells.push_back({packVoxelKey(key), cell.classes[top], cell.p[top]});
  });
  return cells;
}

bool byKey(const Exported& a, const Exported& b) { return a.key < b.key; }

// Calls f(key, class, p) for every cell the filter admits, in the order of the packed keys, so
// that equal maps export equal bytes whatever order their cells are stored in.
template <typename F>
void forEachExported(const SemanticMap& map, const ExportFilter& filter, F&& f) {
  std::vector<Exported> cells = exportedCells(map, filter);
  std::sort(cells.begin(), cells.end(), byKey);
  for (const Exported& e : cells) f(unpackVoxelKey(e.key), e.c, e.p);
}

bool octoKey(const VoxelKey& k, octomap::OcTreeKey& out) {
  auto fits = [](std::int32_t v) { return v >= -kOctoMapHalfRange && v < kOctoMapHalfRange; };
  if (!fits(k.x) || !fits(k.y) || !fits(k.z)) return false;
  out = octomap::OcTreeKey(static_cast<octomap::key_type>(k.x + kOctoMapHalfRange),
                           static_cast<octomap::key_type>(k.y + kOctoMapHalfRange),
                           static_cast<octomap::key_type>(k.z + kOctoMapHalfRange));
  return true;
}

template <typename Tree>
void setClamping(Tree& tree) {
  tree.setClampingThresMin(kMinExportP);
  tree.setClampingThresMax(kMaxExportP);
}

template <typename T>
void appendLittleEndian(std::string& out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));  // x86-64 and arm64 are little endian
  out.append(bytes, sizeof(T));
}

// OctoMap's readers trust their input: a truncated or corrupt stream makes them recurse without
// bound or allocate without limit. Files are therefore walked here first, in OctoMap's own
// layout, and handed to OctoMap only when they hold one complete tree.
struct TreeFile {
  std::string id;
  double resolution = 0.0;
  bool empty = false;  // the header's size is 0
  std::size_t data_offset = 0;
  std::vector<std::pair<Rgb, std::string>> classes;  // "# semmap class #rrggbb NAME" lines
};

// The comment line that names a class of an exported ColorOcTree, so that an import into
// another session finds names the colours alone cannot tell.
constexpr std::string_view kClassComment = "# semmap class ";

Result<TreeFile> parseTreeHeader(std::string_view bytes) {
  TreeFile f;
  std::size_t pos = bytes.find('\n');  // past the "# Octomap OcTree ... file" line
  bool has_res = false;
  while (pos != std::string_view::npos && pos + 1 < bytes.size()) {
    const std::size_t start = pos + 1;
    const std::size_t end = bytes.find('\n', start);
    if (end == std::string_view::npos) break;
    const std::string_view line = bytes.substr(start, end - start);
    pos = end;
    if (line.rfind(kClassComment, 0) == 0) {
      const std::string_view rest = line.substr(kClassComment.size());
      auto colour = parseHexColour(rest.substr(0, 7));
      if (colour.ok() && rest.size() > 8 && rest[7] == ' ') {
        // A name the map could not hold (the class name rule) is left to the colour lookup.
        auto name = checkName(rest.substr(8), NameKind::kClass, "class");
        if (name.ok()) f.classes.emplace_back(*colour, std::move(*name));
      }
    }
    if (line.empty() || line[0] == '#') continue;
    if (line == "data") {
      if (f.id.empty() || !has_res) break;
      f.data_offset = end + 1;
      return f;
    }
    const std::size_t space = line.find(' ');
    const std::string_view key = line.substr(0, space);
    const std::string value(space == std::string_view::npos ? "" : line.substr(space + 1));
    if (key == "id") {
      f.id = value;
    } else if (key == "res") {
      char* stop = nullptr;
      f.resolution = std::strtod(value.c_str(), &stop);
      has_res = stop != value.c_str() && std::isfinite(f.resolution) && f.resolution > 0.0;
      if (!has_res) break;
    } else if (key == "size") {
      f.empty = value == "0";
    }
  }
  return makeError(ErrorCode::kInvalidArgument,
                   "OctoMap header without id, a positive res, or the data line");
}

// A pruned leaf stands for (size / res)^3 cells, so a small file could ask for far too many:
// the walk counts them, and the nodes OctoMap would allocate, before OctoMap reads anything.
constexpr std::uint64_t kMaxImportCells = std::uint64_t{1} << 24;
constexpr std::uint64_t kMaxImportNodes = std::uint64_t{1} << 24;
constexpr int kMaxTreeDepth = 16;  // OctoMap's

// What a walk found: the nodes, and the map cells its leaves expand to (saturating).
struct TreeCount {
  std::uint64_t nodes = 0;
  std::uint64_t cells = 0;
  void addLeaf(int depth) {  // a leaf at `depth` spans 2^(16 - depth) cells a side
    cells =
        std::min(cells + (std::uint64_t{1} << (3 * (kMaxTreeDepth - depth))), kMaxImportCells + 1);
  }
  bool over() const { return nodes > kMaxImportNodes || cells > kMaxImportCells; }
};

// Which leaves of a text (.ot) stream become map cells, as importOcTree decides: a ColorOcTree's
// above the map's prune_below, an OcTree's when occupied (log-odds >= 0, OctoMap's default
// threshold of 0.5). NaN counts, so that the count never falls short.
struct LeafRule {
  bool colour = false;
  float min_p = 0.0f;
  bool counts(float logodds) const {
    if (std::isnan(logodds)) return true;
    if (!colour) return logodds >= 0.0f;
    const auto p = static_cast<float>(1.0 - 1.0 / (1.0 + std::exp(static_cast<double>(logodds))));
    return p > min_p;
  }
};

// Walks the nodes of a stream written by OcTree::writeBinary (two bytes per inner node, two
// bits per child, bit 2i + 1 then bit 2i: 10 occupied leaf, 01 free leaf, 11 inner node) or
// by AbstractOcTree::write (value_bytes per node, its float log-odds first, then one byte of
// child flags), counting
// nodes and cells; false when the stream is truncated, deeper than OctoMap's 16 levels, or
// counts beyond the caps (count.over() tells which).
bool walkNodes(std::string_view data, std::size_t& pos, int depth, bool binary,
               std::size_t value_bytes, const LeafRule& rule, TreeCount& count) {
  if (++count.nodes > kMaxImportNodes) return false;
  if (binary) {
    if (pos + 2 > data.size()) return false;
    int inner = 0;
    for (int b = 0; b < 2; ++b) {
      const auto bits = static_cast<unsigned char>(data[pos + b]);
      for (int i = 0; i < 4; ++i) {
        const unsigned child = (bits >> (2 * i)) & 3u;
        inner += child == 3u ? 1 : 0;
        if (child == 1u || child == 2u) ++count.nodes;  // a leaf is a node too
        if (child == 2u && depth + 1 <= kMaxTreeDepth) count.addLeaf(depth + 1);
      }
    }
    pos += 2;
    if (count.over()) return false;
    if (inner > 0 && depth + 1 >= kMaxTreeDepth) return false;
    for (int i = 0; i < inner; ++i) {
      if (!walkNodes(data, pos, depth + 1, binary, value_bytes, rule, count)) return false;
    }
    return true;
  }
  if (pos + value_bytes + 1 > data.size()) return false;
  float logodds = 0.0f;
  std::memcpy(&logodds, data.data() + pos, sizeof(float));
  pos += value_bytes;
  const auto children = static_cast<unsigned char>(data[pos++]);
  if (children != 0 && depth >= kMaxTreeDepth) return false;
  if (children == 0 && rule.counts(logodds)) {
    count.addLeaf(depth);
    if (count.over()) return false;
  }
  for (int i = 0; i < 8; ++i) {
    if (((children >> i) & 1u) != 0 &&
        !walkNodes(data, pos, depth + 1, binary, value_bytes, rule, count)) {
      return false;
    }
  }
  return true;
}

// The tree data after the header, once walked: its length (an empty tree has none) and the
// cells it expands to.
struct TreeData {
  std::size_t length = 0;
  std::uint64_t cells = 0;
};

Result<TreeData> checkTreeData(std::string_view bytes, const TreeFile& f, bool binary,
                               float min_p) {
  std::size_t value_bytes = 0;
  if (binary) {
    if (f.id != "OcTree") {
      return makeError(ErrorCode::kUnsupported,
                       "OctoMap binary tree type " + f.id + " is not supported (OcTree)");
    }
  } else if (f.id == "ColorOcTree") {
    value_bytes = sizeof(float) + 3;
  } else if (f.id == "OcTree") {
    value_bytes = sizeof(float);
  } else {
    return makeError(ErrorCode::kUnsupported,
                     "OctoMap tree type " + f.id + " is not supported (ColorOcTree, OcTree)");
  }
  const std::string_view data = bytes.substr(f.data_offset);
  std::size_t pos = 0;
  const LeafRule rule{f.id == "ColorOcTree", min_p};
  TreeCount count;
  if (!f.empty && !walkNodes(data, pos, 0, binary, value_bytes, rule, count)) {
    if (count.cells > kMaxImportCells) {
      return makeError(ErrorCode::kTooLarge, "OctoMap file expands to more than " +
                                                 std::to_string(kMaxImportCells) + " cells");
    }
    if (count.nodes > kMaxImportNodes) {
      return makeError(ErrorCode::kTooLarge, "OctoMap file holds more than " +
                                                 std::to_string(kMaxImportNodes) + " nodes");
    }
    return makeError(ErrorCode::kInvalidArgument, "OctoMap file is truncated or corrupt");
  }
  for (std::size_t i = pos; i < data.size(); ++i) {
    if (!std::isspace(static_cast<unsigned char>(data[i]))) {
      return makeError(ErrorCode::kInvalidArgument, "OctoMap file has bytes after its tree");
    }
  }
  return TreeData{pos, count.cells};
}

}  // namespace

ExportResult exportColorOcTree(const SemanticMap& map, const ExportFilter& filter) {
  octomap::ColorOcTree tree(map.options().voxel_m);
  setClamping(tree);
  ExportResult out;
  forEachExported(map, filter, [&](const VoxelKey& key, ClassId c, float p) {
    octomap::OcTreeKey k;
    if (!octoKey(key, k)) {
      ++out.skipped;
      return;
    }
    tree.setNodeValue(k, octomap::logodds(std::clamp<double>(p, kMinExportP, kMaxExportP)), true);
    const Rgb colour = map.classColour(c);
    tree.setNodeColor(k, colour.r, colour.g, colour.b);
    ++out.cells;
  });
  // OctoMap 1.9's ColorOcTree dereferences a missing root here: an empty tree skips it.
  if (out.cells > 0) tree.updateInnerOccupancy();
  std::ostringstream ss;
  tree.write(ss);
  out.bytes = ss.str();
  // Class names after OctoMap's first line, which readers check; they skip comment lines.
  std::string names;
  for (const std::string& n : map.classNames()) {
    names += std::string(kClassComment) + toHexColour(map.registry().colourOf(n)) + " " + n + "\n";
  }
  out.bytes.insert(out.bytes.find('\n') + 1, names);
  return out;
}

ExportResult exportBinaryOcTree(const SemanticMap& map, const ExportFilter& filter) {
  octomap::OcTree tree(map.options().voxel_m);
  ExportResult out;
  forEachExported(map, filter, [&](const VoxelKey& key, ClassId, float) {
    octomap::OcTreeKey k;
    if (!octoKey(key, k)) {
      ++out.skipped;
      return;
    }
    tree.updateNode(k, true, true);
    ++out.cells;
  });
  // As above: OctoMap 1.9 dereferences a missing root here.
  if (out.cells > 0) tree.updateInnerOccupancy();
  std::ostringstream ss;
  tree.writeBinary(ss);
  out.bytes = ss.str();
  return out;
}

ExportResult exportPly(const SemanticMap& map, const ExportFilter& filter) {
  std::string body;
  ExportResult out;
  forEachExported(map, filter, [&](const VoxelKey& key, ClassId c, float p) {
    const Eigen::Vector3f centre = map.centreOf(key);
    for (int i = 0; i < 3; ++i) appendLittleEndian(body, centre[i]);
    const Rgb colour = map.classColour(c);
    appendLittleEndian(body, colour.r);
    appendLittleEndian(body, colour.g);
    appendLittleEndian(body, colour.b);
    appendLittleEndian(body, static_cast<std::uint16_t>(c));
    appendLittleEndian(body, p);
    ++out.cells;
  });
  std::string names;
  for (const std::string& n : map.classNames()) {
    if (!names.empty()) names += ',';
    // PLY comments end at the line; class names never hold one (normalized), commas are escaped.
    std::string safe = n;
    std::replace(safe.begin(), safe.end(), ',', ';');
    names += safe;
  }
  std::ostringstream header;
  header << "ply\nformat binary_little_endian 1.0\ncomment semmap voxel map, voxel_m "
         << map.options().voxel_m << "\ncomment classes " << names << "\nelement vertex "
         << out.cells
         << "\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\n"
            "property uchar green\nproperty uchar blue\nproperty ushort class\n"
            "property float probability\nend_header\n";
  out.bytes = header.str() + body;
  return out;
}

ExportResult exportJson(const SemanticMap& map, const ExportFilter& filter) {
  nlohmann::json voxels = nlohmann::json::array();
  ExportResult out;
  forEachExported(map, filter, [&](const VoxelKey& key, ClassId c, float p) {
    const Eigen::Vector3f centre = map.centreOf(key);
    voxels.push_back({centre.x(), centre.y(), centre.z(), c, p});
    ++out.cells;
  });
  nlohmann::json classes = nlohmann::json::array();
  for (std::size_t i = 0; i < map.classNames().size(); ++i) {
    classes.push_back({{"name", map.classNames()[i]},
                       {"colour", toHexColour(map.classColour(static_cast<ClassId>(i)))}});
  }
  out.bytes = nlohmann::json{{"voxel_m", map.options().voxel_m},
                             {"classes", std::move(classes)},
                             {"voxels", std::move(voxels)}}
                  .dump();
  return out;
}

ExportResult exportVoxelPage(const SemanticMap& map, const ExportFilter& filter,
                             std::optional<std::uint64_t> after, std::size_t limit) {
  std::vector<Exported> cells = exportedCells(map, filter);
  const std::size_t total = cells.size();
  if (after) {
    cells.erase(std::remove_if(cells.begin(), cells.end(),
                               [&](const Exported& e) { return e.key <= *after; }),
                cells.end());
  }
  // Only the page is sorted: the cells after it need only be known to exist.
  const bool more = cells.size() > limit;
  if (more) {
    std::nth_element(cells.begin(), cells.begin() + static_cast<std::ptrdiff_t>(limit), cells.end(),
                     byKey);
    cells.resize(limit);
  }
  std::sort(cells.begin(), cells.end(), byKey);

  nlohmann::json classes = nlohmann::json::array();
  for (std::size_t i = 0; i < map.classNames().size(); ++i) {
    classes.push_back({{"name", map.classNames()[i]},
                       {"colour", toHexColour(map.classColour(static_cast<ClassId>(i)))}});
  }
  std::string header =
      nlohmann::json{{"voxel_m", map.options().voxel_m},
                     {"sequence", map.lastSequence()},
                     {"classes", std::move(classes)},
                     {"cells", cells.size()},
                     {"total", total},
                     {"next", more ? nlohmann::json(std::to_string(cells.back().key))
                                   : nlohmann::json(nullptr)}}
          .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  // Spaces after the JSON put the records on a 4-byte boundary, so that a reader may view them
  // as 32-bit arrays in place.
  header.resize((header.size() + kVoxelPagePrelude + 3) / 4 * 4 - kVoxelPagePrelude, ' ');

  ExportResult out;
  out.bytes.reserve(kVoxelPagePrelude + header.size() + cells.size() * kVoxelRecordBytes);
  out.bytes.append(kVoxelPageMagic, 4);
  appendLittleEndian(out.bytes, kVoxelPageVersion);
  appendLittleEndian(out.bytes, static_cast<std::uint32_t>(header.size()));
  out.bytes += header;
  for (const Exported& e : cells) {
    const VoxelKey k = unpackVoxelKey(e.key);
    appendLittleEndian(out.bytes, k.x);
    appendLittleEndian(out.bytes, k.y);
    appendLittleEndian(out.bytes, k.z);
    appendLittleEndian(out.bytes, static_cast<std::uint16_t>(e.c));
    appendLittleEndian(
        out.bytes, static_cast<std::uint16_t>(std::lround(std::clamp(e.p, 0.0f, 1.0f) * 65535)));
  }
  out.cells = cells.size();
  return out;
}

Result<std::size_t> importOcTree(SemanticMap& map, std::string_view bytes,
                                 const std::string& default_class) {
  const std::string data(bytes);
  const bool is_binary = data.rfind("# Octomap OcTree binary file", 0) == 0;
  if (!is_binary && data.rfind("# Octomap OcTree file", 0) != 0) {
    return makeError(ErrorCode::kInvalidArgument,
                     "not an OctoMap file: expected an .ot or .bt header");
  }
  // OctoMap never sees the header: the tree is built here and reads only the walked nodes.
  auto header = parseTreeHeader(data);
  if (!header.ok()) return header.error();
  const float threshold = static_cast<float>(map.options().prune_below);
  auto tree_data = checkTreeData(data, *header, is_binary, threshold);
  if (!tree_data.ok()) return tree_data.error();
  const std::size_t length = tree_data->length;
  if (std::fabs(header->resolution - map.options().voxel_m) > 1e-6 * map.options().voxel_m) {
    return makeError(ErrorCode::kInvalidArgument, "OctoMap resolution " +
                                                      std::to_string(header->resolution) +
                                                      " m differs from the map's voxel " +
                                                      std::to_string(map.options().voxel_m) + " m");
  }
  std::istringstream body(data.substr(header->data_offset, length));
  std::unique_ptr<octomap::AbstractOcTree> tree;
  if (is_binary) {
    auto t = std::make_unique<octomap::OcTree>(header->resolution);
    if (length > 0) t->readBinaryData(body);
    tree = std::move(t);
  } else if (header->id == "ColorOcTree") {
    auto t = std::make_unique<octomap::ColorOcTree>(header->resolution);
    if (length > 0) t->readData(body);
    tree = std::move(t);
  } else {
    auto t = std::make_unique<octomap::OcTree>(header->resolution);
    if (length > 0) t->readData(body);
    tree = std::move(t);
  }
  const double res = header->resolution;

  // Collect first, so that a failure leaves the map as it was.
  struct Cell {
    VoxelKey key;
    std::uint32_t cls;  // index into `names`
    float p;
  };
  std::vector<Cell> cells;
  cells.reserve(static_cast<std::size_t>(tree_data->cells));  // counted by the walk, capped
  std::vector<std::string> names;
  auto nameIndex = [&names](const std::string& n) {
    const auto it = std::find(names.begin(), names.end(), n);
    if (it != names.end()) return static_cast<std::uint32_t>(it - names.begin());
    names.push_back(n);
    return static_cast<std::uint32_t>(names.size() - 1);
  };
  auto classOfColour = [&](const octomap::ColorOcTreeNode::Color& c) {
    const Rgb rgb{c.r, c.g, c.b};
    for (const auto& [colour, name] : header->classes) {
      if (colour == rgb) return name;
    }
    for (const std::string& n : map.classNames()) {
      if (map.registry().colourOf(n) == rgb) return n;
    }
    for (const auto& [name, colour] : map.registry().entries()) {
      if (colour == rgb) return name;
    }
    return default_class;
  };
  // The walk counted the cells already; this guards the count against OctoMap's own reading.
  constexpr auto kMaxCells = static_cast<double>(kMaxImportCells);
  double total = 0.0;
  auto addLeaf = [&](const octomap::point3d& centre, double size, float p,
                     const std::string& name) {
    const std::uint32_t cls = nameIndex(name);
    const int n = std::max(1, static_cast<int>(std::lround(size / res)));
    total += static_cast<double>(n) * n * n;
    if (total > kMaxCells) return false;
    const double half = 0.5 * size;
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < n; ++j) {
        for (int k = 0; k < n; ++k) {
          const Eigen::Vector3f q(static_cast<float>(centre.x() - half + (i + 0.5) * res),
                                  static_cast<float>(centre.y() - half + (j + 0.5) * res),
                                  static_cast<float>(centre.z() - half + (k + 0.5) * res));
          cells.push_back({map.keyOf(q), cls, p});
        }
      }
    }
    return true;
  };
  const Error too_many =
      makeError(ErrorCode::kTooLarge, "OctoMap file holds more than " +
                                          std::to_string(static_cast<long>(kMaxCells)) + " cells");
  if (auto* colour_tree = dynamic_cast<octomap::ColorOcTree*>(tree.get())) {
    for (auto it = colour_tree->begin_leafs(); it != colour_tree->end_leafs(); ++it) {
      const auto p = static_cast<float>(it->getOccupancy());
      if (p <= threshold) continue;
      if (!addLeaf(it.getCoordinate(), it.getSize(), p, classOfColour(it->getColor()))) {
        return too_many;
      }
    }
  } else if (auto* occupancy = dynamic_cast<octomap::OcTree*>(tree.get())) {
    for (auto it = occupancy->begin_leafs(); it != occupancy->end_leafs(); ++it) {
      // A plain occupancy tree also stores the free space it saw: only occupied leaves count.
      if (!occupancy->isNodeOccupied(*it)) continue;
      const auto p = static_cast<float>(it->getOccupancy());
      if (!addLeaf(it.getCoordinate(), it.getSize(), p, default_class)) return too_many;
    }
  } else {
    return makeError(ErrorCode::kUnsupported,
                     "OctoMap tree type " + tree->getTreeType() + " is not supported");
  }
  std::size_t new_classes = 0;
  for (const std::string& n : names) new_classes += map.findClass(n) == kNoClass ? 1 : 0;
  if (map.classNames().size() + new_classes >= kNoClass) {
    return makeError(ErrorCode::kOutOfRange, "the map would hold too many classes");
  }
  std::vector<ClassId> ids;
  for (const std::string& n : names) ids.push_back(map.classId(n));
  for (const Cell& c : cells) map.setProbability(c.key, ids[c.cls], c.p);
  return cells.size();
}

}  // namespace semmap
