#include "semmap/mapping/map_io.h"

#include <octomap/ColorOcTree.h>
#include <octomap/OcTree.h>
#include <octomap/OcTreeStamped.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "test_util.h"
#include "unit/mapping/crafted_octree.h"
#include "unit/mapping/mapping_test_util.h"

using namespace semmap;

namespace {

constexpr int kHalf = 32768;  // OctoMap's key of coordinate 0

using test::testOptions;

struct Expected {
  std::string cls;
  float p;
};

void setCell(SemanticMap& map, const VoxelKey& key, const std::string& cls, float p) {
  map.setProbability(key, map.classId(cls), p);
}

/// Cells of every kind the exports must tell apart; voxel 0.05, min_probability 0.2.
/// Classes: cup = 0, bottle = 1, chair = 2.
void fillSample(SemanticMap& map) {
  setCell(map, {0, 0, 0}, "cup", 0.8f);
  setCell(map, {1, 0, 0}, "cup", 0.6f);
  setCell(map, {-3, 2, -1}, "bottle", 0.5f);
  setCell(map, {5, -7, 4}, "chair", 0.3f);
  setCell(map, {2, 2, 2}, "cup", 0.1f);  // under min_probability: never exported by default
  setCell(map, {-1, -1, -1}, "cup", 0.3f);
  setCell(map, {-1, -1, -1}, "bottle", 0.6f);  // top class: bottle
  setCell(map, {10, 0, -20}, "chair", 0.95f);
}

/// What the default filter exports of fillSample: the top class of cells reaching 0.2.
std::map<VoxelKey, Expected> sampleExported() {
  return {{{0, 0, 0}, {"cup", 0.8f}},       {{1, 0, 0}, {"cup", 0.6f}},
          {{-3, 2, -1}, {"bottle", 0.5f}},  {{5, -7, 4}, {"chair", 0.3f}},
          {{-1, -1, -1}, {"bottle", 0.6f}}, {{10, 0, -20}, {"chair", 0.95f}}};
}

VoxelKey voxelOf(const octomap::OcTreeKey& k) {
  return VoxelKey{static_cast<int>(k[0]) - kHalf, static_cast<int>(k[1]) - kHalf,
                  static_cast<int>(k[2]) - kHalf};
}

octomap::OcTreeKey octoKeyOf(const VoxelKey& k) {
  return octomap::OcTreeKey(static_cast<octomap::key_type>(k.x + kHalf),
                            static_cast<octomap::key_type>(k.y + kHalf),
                            static_cast<octomap::key_type>(k.z + kHalf));
}

std::unique_ptr<octomap::ColorOcTree> readColourTree(const std::string& bytes) {
  std::istringstream ss(bytes);
  std::unique_ptr<octomap::AbstractOcTree> tree(octomap::AbstractOcTree::read(ss));
  if (!tree) return nullptr;
  auto* colour = dynamic_cast<octomap::ColorOcTree*>(tree.get());
  if (colour == nullptr) return nullptr;
  tree.release();
  return std::unique_ptr<octomap::ColorOcTree>(colour);
}

struct Leaf {
  Rgb colour;
  double p;
  unsigned depth;
  octomap::point3d centre;
};

std::map<VoxelKey, Leaf> leavesOf(const octomap::ColorOcTree& tree) {
  std::map<VoxelKey, Leaf> out;
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    const auto& c = it->getColor();
    out[voxelOf(it.getKey())] =
        Leaf{Rgb{c.r, c.g, c.b}, it->getOccupancy(), it.getDepth(), it.getCoordinate()};
  }
  return out;
}

std::string writeTree(const octomap::AbstractOcTree& tree) {
  std::ostringstream ss;
  EXPECT_TRUE(tree.write(ss));
  return ss.str();
}

/// Every cell, as class name and probability, for before/after comparisons.
std::map<VoxelKey, std::map<std::string, float>> contents(const SemanticMap& map) {
  std::map<VoxelKey, std::map<std::string, float>> out;
  map.forEach([&](const VoxelKey& key, const MapCell& cell) {
    auto& classes = out[key];
    for (int s = 0; s < MapCell::kSlots; ++s) {
      if (cell.classes[s] != kNoClass) classes[map.className(cell.classes[s])] = cell.p[s];
    }
  });
  return out;
}

/// The top class and probability of the cell at `key`; class "" when there is no such cell.
Expected topOf(const SemanticMap& map, const VoxelKey& key) {
  const MapCell* cell = map.find(key);
  if (cell == nullptr || cell->topSlot() < 0) return {"", 0.0f};
  return {map.className(cell->topClass()), cell->topProbability()};
}

// ------------------------------------------------------------------------------------------
// PLY parsing

struct PlyVertex {
  Eigen::Vector3f centre;
  Rgb colour;
  std::uint16_t cls;
  float p;
};

struct Ply {
  std::vector<std::string> header;  // lines, without the newline
  std::size_t vertex_count = 0;
  std::size_t body_bytes = 0;
  std::vector<std::string> classes;
  std::vector<PlyVertex> vertices;
};

constexpr std::size_t kPlyVertexBytes = 3 * 4 + 3 + 2 + 4;

template <typename T>
T readLe(const std::string& body, std::size_t offset) {
  T v;
  std::memcpy(&v, body.data() + offset, sizeof(T));
  return v;
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::size_t begin = 0;
  while (true) {
    const std::size_t end = s.find(sep, begin);
    out.push_back(s.substr(begin, end == std::string::npos ? std::string::npos : end - begin));
    if (end == std::string::npos) return out;
    begin = end + 1;
  }
}

Ply parsePly(const std::string& bytes) {
  Ply ply;
  const std::string end_marker = "end_header\n";
  const std::size_t end = bytes.find(end_marker);
  EXPECT_NE(end, std::string::npos) << "no end_header";
  if (end == std::string::npos) return ply;
  ply.header = split(bytes.substr(0, end + end_marker.size() - 1), '\n');
  const std::string body = bytes.substr(end + end_marker.size());
  ply.body_bytes = body.size();
  for (const std::string& line : ply.header) {
    if (line.rfind("element vertex ", 0) == 0) {
      ply.vertex_count = std::stoul(line.substr(std::strlen("element vertex ")));
    }
    if (line.rfind("comment classes ", 0) == 0) {
      ply.classes = split(line.substr(std::strlen("comment classes ")), ',');
    }
  }
  for (std::size_t off = 0; off + kPlyVertexBytes <= body.size(); off += kPlyVertexBytes) {
    PlyVertex v;
    v.centre = Eigen::Vector3f(readLe<float>(body, off), readLe<float>(body, off + 4),
                               readLe<float>(body, off + 8));
    v.colour = Rgb{readLe<std::uint8_t>(body, off + 12), readLe<std::uint8_t>(body, off + 13),
                   readLe<std::uint8_t>(body, off + 14)};
    v.cls = readLe<std::uint16_t>(body, off + 15);
    v.p = readLe<float>(body, off + 17);
    ply.vertices.push_back(v);
  }
  return ply;
}

std::set<VoxelKey> keysOfJson(const SemanticMap& map, const std::string& bytes) {
  std::set<VoxelKey> out;
  const auto j = nlohmann::json::parse(bytes);
  for (const auto& v : j.at("voxels")) {
    out.insert(map.keyOf(Eigen::Vector3f(v[0].get<float>(), v[1].get<float>(), v[2].get<float>())));
  }
  return out;
}

std::set<VoxelKey> keysOf(const std::map<VoxelKey, Expected>& m) {
  std::set<VoxelKey> out;
  for (const auto& entry : m) out.insert(entry.first);
  return out;
}

// ------------------------------------------------------------------------------------------
// ColorOcTree (.ot)

TEST(MapIoColorOcTree, ReadsBackWithTheMapsCellsColoursAndProbabilities) {
  SemanticMap map(testOptions());
  fillSample(map);
  const ExportResult out = exportColorOcTree(map);
  const auto expected = sampleExported();
  EXPECT_EQ(out.cells, expected.size());
  EXPECT_EQ(out.skipped, 0u);
  ASSERT_EQ(out.bytes.rfind("# Octomap OcTree file", 0), 0u);

  const auto tree = readColourTree(out.bytes);
  ASSERT_NE(tree, nullptr) << "AbstractOcTree::read did not give a ColorOcTree";
  EXPECT_DOUBLE_EQ(tree->getResolution(), 0.05);
  const auto leaves = leavesOf(*tree);
  ASSERT_EQ(leaves.size(), expected.size());
  for (const auto& [key, e] : expected) {
    const auto it = leaves.find(key);
    ASSERT_NE(it, leaves.end()) << key.x << "," << key.y << "," << key.z;
    const Leaf& leaf = it->second;
    EXPECT_EQ(leaf.depth, 16u);
    const Eigen::Vector3f c = map.centreOf(key);
    EXPECT_NEAR(leaf.centre.x(), c.x(), 1e-6);
    EXPECT_NEAR(leaf.centre.y(), c.y(), 1e-6);
    EXPECT_NEAR(leaf.centre.z(), c.z(), 1e-6);
    EXPECT_EQ(leaf.colour, map.registry().colourOf(e.cls)) << e.cls;
    EXPECT_NEAR(leaf.p, e.p, 1e-4);
  }
}

TEST(MapIoColorOcTree, ColoursAreThoseOfTheRegistry) {
  ClassRegistry registry;
  ASSERT_TRUE(registry.setColour("cup", Rgb{12, 34, 56}).ok());
  SemanticMap map(testOptions(), registry);
  setCell(map, {3, 4, 5}, "cup", 0.7f);
  const auto tree = readColourTree(exportColorOcTree(map).bytes);
  ASSERT_NE(tree, nullptr);
  const auto leaves = leavesOf(*tree);
  ASSERT_EQ(leaves.count(VoxelKey{3, 4, 5}), 1u);
  EXPECT_EQ(leaves.at(VoxelKey{3, 4, 5}).colour, (Rgb{12, 34, 56}));
}

TEST(MapIoColorOcTree, ProbabilitiesAreClampedToTheExportRange) {
  SemanticMap map(testOptions());
  setCell(map, {0, 0, 0}, "cup", 1.0f);
  setCell(map, {1, 0, 0}, "cup", 0.0005f);
  ExportFilter all;
  all.min_probability = 0.0;
  const ExportResult out = exportColorOcTree(map, all);
  EXPECT_EQ(out.cells, 2u);
  const auto tree = readColourTree(out.bytes);
  ASSERT_NE(tree, nullptr);
  const auto leaves = leavesOf(*tree);
  ASSERT_EQ(leaves.size(), 2u);
  EXPECT_NEAR(leaves.at(VoxelKey{0, 0, 0}).p, 0.9999, 1e-5);
  EXPECT_NEAR(leaves.at(VoxelKey{1, 0, 0}).p, 0.001, 1e-6);
}

// Exits 0 when exportColorOcTree(map, filter) writes no cell and gives a readable, empty tree.
[[noreturn]] void exportEmptyColourTreeAndExit(const SemanticMap& map, const ExportFilter& filter) {
  const ExportResult out = exportColorOcTree(map, filter);
  const auto tree = readColourTree(out.bytes);
  std::exit(out.cells == 0 && tree != nullptr && tree->getNumLeafNodes() == 0 ? 0 : 1);
}

// Nothing to export must still give a readable, empty tree. Run in a child process, so that a
// crash in the export fails this test instead of ending the whole program.
TEST(MapIoColorOcTreeDeathTest, EmptyExportGivesAnEmptyReadableTree) {
  SemanticMap empty(testOptions());
  EXPECT_EXIT(exportEmptyColourTreeAndExit(empty, {}), ::testing::ExitedWithCode(0), "")
      << "exporting an empty map";
  SemanticMap map(testOptions());
  fillSample(map);
  ExportFilter nothing;
  nothing.class_name = "sofa";
  EXPECT_EXIT(exportEmptyColourTreeAndExit(map, nothing), ::testing::ExitedWithCode(0), "")
      << "exporting with a filter that matches no cell";
}

TEST(MapIoColorOcTree, CellsBeyondOctoMapKeyRangeAreSkippedAndCounted) {
  SemanticMap map(testOptions());
  const std::vector<VoxelKey> inside = {{-32768, 0, 0}, {32767, 5, -5}, {0, 0, 0}};
  const std::vector<VoxelKey> outside = {
      {32768, 0, 0}, {-32769, 0, 0}, {0, 40000, 0}, {0, 0, -100000}};
  for (const VoxelKey& k : inside) setCell(map, k, "cup", 0.5f);
  for (const VoxelKey& k : outside) setCell(map, k, "cup", 0.5f);
  const ExportResult out = exportColorOcTree(map);
  EXPECT_EQ(out.cells, inside.size());
  EXPECT_EQ(out.skipped, outside.size());
  const auto tree = readColourTree(out.bytes);
  ASSERT_NE(tree, nullptr);
  const auto leaves = leavesOf(*tree);
  ASSERT_EQ(leaves.size(), inside.size());
  for (const VoxelKey& k : inside) {
    ASSERT_EQ(leaves.count(k), 1u) << k.x << "," << k.y << "," << k.z;
    const Eigen::Vector3f c = map.centreOf(k);
    const octomap::point3d& o = leaves.at(k).centre;
    EXPECT_NEAR(o.x(), c.x(), 1e-3);
    EXPECT_NEAR(o.y(), c.y(), 1e-3);
    EXPECT_NEAR(o.z(), c.z(), 1e-3);
  }
}

// ------------------------------------------------------------------------------------------
// Binary OcTree (.bt)

TEST(MapIoBinaryOcTree, ReadsBackWithTheSameOccupiedCells) {
  SemanticMap map(testOptions());
  fillSample(map);
  // A full 2 x 2 x 2 block, which the binary format may store as one pruned node.
  std::map<VoxelKey, Expected> expected = sampleExported();
  for (int i = 0; i < 8; ++i) {
    const VoxelKey k{20 + (i & 1), 30 + ((i >> 1) & 1), -40 + ((i >> 2) & 1)};
    setCell(map, k, "chair", 0.7f);
    expected[k] = {"chair", 0.7f};
  }
  const ExportResult out = exportBinaryOcTree(map);
  EXPECT_EQ(out.cells, expected.size());
  EXPECT_EQ(out.skipped, 0u);

  octomap::OcTree tree(0.1);
  std::istringstream ss(out.bytes);
  ASSERT_TRUE(tree.readBinary(ss));
  EXPECT_DOUBLE_EQ(tree.getResolution(), 0.05);
  for (const auto& entry : expected) {
    const VoxelKey& k = entry.first;
    const octomap::OcTreeNode* node = tree.search(octoKeyOf(k));
    ASSERT_NE(node, nullptr) << k.x << "," << k.y << "," << k.z;
    EXPECT_TRUE(tree.isNodeOccupied(node));
  }
  EXPECT_EQ(tree.search(octoKeyOf(VoxelKey{2, 2, 2})), nullptr);  // under min_probability
  // The occupied volume is exactly the exported cells.
  double occupied_cells = 0.0;
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    EXPECT_TRUE(tree.isNodeOccupied(*it));
    occupied_cells += std::pow(it.getSize() / 0.05, 3);
  }
  EXPECT_NEAR(occupied_cells, static_cast<double>(expected.size()), 1e-6);
}

TEST(MapIoBinaryOcTree, CellsBeyondOctoMapKeyRangeAreSkippedAndCounted) {
  SemanticMap map(testOptions());
  setCell(map, {32767, 0, 0}, "cup", 0.5f);
  setCell(map, {32768, 0, 0}, "cup", 0.5f);
  setCell(map, {0, -32769, 0}, "cup", 0.5f);
  const ExportResult out = exportBinaryOcTree(map);
  EXPECT_EQ(out.cells, 1u);
  EXPECT_EQ(out.skipped, 2u);
  octomap::OcTree tree(0.1);
  std::istringstream ss(out.bytes);
  ASSERT_TRUE(tree.readBinary(ss));
  EXPECT_EQ(tree.getNumLeafNodes(), 1u);
  EXPECT_NE(tree.search(octoKeyOf(VoxelKey{32767, 0, 0})), nullptr);
}

// ------------------------------------------------------------------------------------------
// PLY

TEST(MapIoPly, HeaderDeclaresTheVerticesAndProperties) {
  SemanticMap map(testOptions());
  fillSample(map);
  const Ply ply = parsePly(exportPly(map).bytes);
  ASSERT_GE(ply.header.size(), 3u);
  EXPECT_EQ(ply.header[0], "ply");
  EXPECT_EQ(ply.header[1], "format binary_little_endian 1.0");
  EXPECT_EQ(ply.header.back(), "end_header");
  EXPECT_EQ(ply.vertex_count, 6u);
  const std::vector<std::string> properties_expected = {
      "property float x",      "property float y",          "property float z",
      "property uchar red",    "property uchar green",      "property uchar blue",
      "property ushort class", "property float probability"};
  std::vector<std::string> properties;
  for (const std::string& line : ply.header) {
    if (line.rfind("property ", 0) == 0) properties.push_back(line);
    if (!properties.empty()) {
      EXPECT_TRUE(line.rfind("property ", 0) == 0 || line == "end_header") << line;
    }
  }
  EXPECT_EQ(properties, properties_expected);
  EXPECT_EQ(ply.classes, (std::vector<std::string>{"cup", "bottle", "chair"}));
  EXPECT_EQ(ply.body_bytes, 6 * kPlyVertexBytes);
}

TEST(MapIoPly, BodyHoldsCentresColoursClassesAndProbabilities) {
  SemanticMap map(testOptions());
  fillSample(map);
  const ExportResult out = exportPly(map);
  EXPECT_EQ(out.cells, 6u);
  const Ply ply = parsePly(out.bytes);
  const auto expected = sampleExported();
  ASSERT_EQ(ply.vertices.size(), expected.size());
  std::set<VoxelKey> seen;
  for (const PlyVertex& v : ply.vertices) {
    const VoxelKey key = map.keyOf(v.centre);
    EXPECT_TRUE(seen.insert(key).second);
    const auto it = expected.find(key);
    ASSERT_NE(it, expected.end()) << key.x << "," << key.y << "," << key.z;
    EXPECT_EQ(v.centre, map.centreOf(key));
    ASSERT_LT(v.cls, ply.classes.size());
    EXPECT_EQ(ply.classes[v.cls], it->second.cls);
    EXPECT_EQ(v.colour, map.registry().colourOf(it->second.cls));
    EXPECT_FLOAT_EQ(v.p, it->second.p);
  }
}

TEST(MapIoPly, CommasInClassNamesAreEscaped) {
  SemanticMap map(testOptions());
  setCell(map, {0, 0, 0}, "salt,pepper", 0.5f);
  setCell(map, {1, 0, 0}, "cup", 0.5f);
  const Ply ply = parsePly(exportPly(map).bytes);
  EXPECT_EQ(ply.classes, (std::vector<std::string>{"salt;pepper", "cup"}));
  ASSERT_EQ(ply.vertices.size(), 2u);
}

TEST(MapIoPly, EmptyMapHasZeroVertices) {
  SemanticMap map(testOptions());
  const ExportResult out = exportPly(map);
  EXPECT_EQ(out.cells, 0u);
  const Ply ply = parsePly(out.bytes);
  EXPECT_EQ(ply.vertex_count, 0u);
  EXPECT_EQ(ply.body_bytes, 0u);
}

TEST(MapIoPly, NoOctoMapKeyRangeLimit) {
  SemanticMap map(testOptions());
  setCell(map, {40000, 0, 0}, "cup", 0.5f);
  const ExportResult out = exportPly(map);
  EXPECT_EQ(out.cells, 1u);
  EXPECT_EQ(out.skipped, 0u);
  const Ply ply = parsePly(out.bytes);
  ASSERT_EQ(ply.vertices.size(), 1u);
  EXPECT_EQ(map.keyOf(ply.vertices[0].centre), (VoxelKey{40000, 0, 0}));
}

// ------------------------------------------------------------------------------------------
// JSON

TEST(MapIoJson, HoldsVoxelClassesAndVoxels) {
  ClassRegistry registry;
  ASSERT_TRUE(registry.setColour("bottle", Rgb{0x12, 0xab, 0x0f}).ok());
  SemanticMap map(testOptions(), registry);
  fillSample(map);
  const ExportResult out = exportJson(map);
  EXPECT_EQ(out.cells, 6u);
  const auto j = nlohmann::json::parse(out.bytes);
  EXPECT_DOUBLE_EQ(j.at("voxel_m").get<double>(), 0.05);
  const auto& classes = j.at("classes");
  ASSERT_EQ(classes.size(), 3u);
  const std::vector<std::string> names = {"cup", "bottle", "chair"};
  for (std::size_t i = 0; i < names.size(); ++i) {
    EXPECT_EQ(classes[i].at("name").get<std::string>(), names[i]);
    EXPECT_EQ(classes[i].at("colour").get<std::string>(), toHexColour(registry.colourOf(names[i])));
  }
  EXPECT_EQ(classes[1].at("colour").get<std::string>(), "#12ab0f");
  EXPECT_EQ(classes[0].at("colour").get<std::string>(), "#ff0000");
  const auto expected = sampleExported();
  const auto& voxels = j.at("voxels");
  ASSERT_EQ(voxels.size(), expected.size());
  std::set<VoxelKey> seen;
  for (const auto& v : voxels) {
    ASSERT_EQ(v.size(), 5u);
    const Eigen::Vector3f c(v[0].get<float>(), v[1].get<float>(), v[2].get<float>());
    const VoxelKey key = map.keyOf(c);
    EXPECT_TRUE(seen.insert(key).second);
    const auto it = expected.find(key);
    ASSERT_NE(it, expected.end()) << key.x << "," << key.y << "," << key.z;
    EXPECT_EQ(c, map.centreOf(key));
    const auto cls = v[3].get<std::size_t>();
    ASSERT_LT(cls, names.size());
    EXPECT_EQ(names[cls], it->second.cls);
    EXPECT_FLOAT_EQ(v[4].get<float>(), it->second.p);
  }
}

TEST(MapIoJson, EmptyMapHasEmptyArrays) {
  FusionOptions o = testOptions();
  o.voxel_m = 0.1;
  SemanticMap map(o);
  const auto j = nlohmann::json::parse(exportJson(map).bytes);
  EXPECT_DOUBLE_EQ(j.at("voxel_m").get<double>(), 0.1);
  EXPECT_TRUE(j.at("classes").is_array());
  EXPECT_TRUE(j.at("classes").empty());
  EXPECT_TRUE(j.at("voxels").is_array());
  EXPECT_TRUE(j.at("voxels").empty());
}

// ------------------------------------------------------------------------------------------
// Voxel pages (the viewer's binary format)

/// A page read byte by byte, as the format's comment in map_io.h describes it.
struct ReadPage {
  nlohmann::json header;
  std::vector<std::pair<VoxelKey, std::pair<std::string, float>>> cells;  // in page order
};

ReadPage readPage(const std::string& bytes) {
  ReadPage page;
  EXPECT_EQ(bytes.substr(0, 4), "SMVX");
  std::uint32_t version = 0;
  std::uint32_t n = 0;
  std::memcpy(&version, bytes.data() + 4, 4);
  std::memcpy(&n, bytes.data() + 8, 4);
  EXPECT_EQ(version, 1u);
  const std::size_t start = kVoxelPagePrelude + n;
  EXPECT_EQ(start % 4, 0u) << "records off a 4-byte boundary";
  EXPECT_EQ((bytes.size() - start) % kVoxelRecordBytes, 0u);
  page.header = nlohmann::json::parse(bytes.substr(kVoxelPagePrelude, n));
  for (std::size_t at = start; at + kVoxelRecordBytes <= bytes.size(); at += kVoxelRecordBytes) {
    std::int32_t k[3];
    std::uint16_t cls = 0;
    std::uint16_t p = 0;
    std::memcpy(k, bytes.data() + at, 12);
    std::memcpy(&cls, bytes.data() + at + 12, 2);
    std::memcpy(&p, bytes.data() + at + 14, 2);
    page.cells.push_back({VoxelKey{k[0], k[1], k[2]},
                          {page.header["classes"].at(cls)["name"].get<std::string>(),
                           static_cast<float>(p) / 65535.0f}});
  }
  EXPECT_EQ(page.header["cells"].get<std::size_t>(), page.cells.size());
  return page;
}

TEST(MapIoVoxelPages, PagesHoldEveryExportedCellOnceInKeyOrder) {
  SemanticMap map(testOptions());
  fillSample(map);
  const auto expected = sampleExported();
  std::map<VoxelKey, Expected> seen;
  std::optional<std::uint64_t> after;
  std::vector<std::size_t> sizes;
  std::vector<std::uint64_t> order;  // packed keys as the pages list them
  for (int guard = 0; guard < 10; ++guard) {
    const ExportResult out = exportVoxelPage(map, {}, after, 4);
    const ReadPage page = readPage(out.bytes);
    EXPECT_EQ(out.cells, page.cells.size());
    EXPECT_EQ(page.header["total"], expected.size());
    EXPECT_DOUBLE_EQ(page.header["voxel_m"].get<double>(), 0.05);
    EXPECT_EQ(page.header["sequence"], map.lastSequence());
    sizes.push_back(page.cells.size());
    for (const auto& [key, cell] : page.cells) {
      EXPECT_EQ(seen.count(key), 0u) << "a cell in two pages";
      order.push_back(packVoxelKey(key));
      seen[key] = Expected{cell.first, cell.second};
    }
    if (page.header["next"].is_null()) break;
    after = std::stoull(page.header["next"].get<std::string>());
    EXPECT_EQ(*after, order.back());
  }
  EXPECT_EQ(sizes, (std::vector<std::size_t>{4, 2}));
  EXPECT_TRUE(std::adjacent_find(order.begin(), order.end(), std::greater_equal<>()) == order.end())
      << "cells out of key order";
  ASSERT_EQ(seen.size(), expected.size());
  for (const auto& [key, e] : expected) {
    ASSERT_EQ(seen.count(key), 1u) << key.x << "," << key.y << "," << key.z;
    EXPECT_EQ(seen[key].cls, e.cls);
    EXPECT_NEAR(seen[key].p, e.p, 0.5 / 65535.0 + 1e-7);
  }
}

TEST(MapIoVoxelPages, FiltersApplyAndAnEmptyPageIsWellFormed) {
  SemanticMap map(testOptions());
  fillSample(map);
  ExportFilter chairs;
  chairs.class_name = "chair";
  const ReadPage page = readPage(exportVoxelPage(map, chairs, std::nullopt, 100).bytes);
  EXPECT_EQ(page.header["total"], 2u);
  ASSERT_EQ(page.cells.size(), 2u);
  for (const auto& [key, cell] : page.cells) EXPECT_EQ(cell.first, "chair");
  EXPECT_TRUE(page.header["next"].is_null());
  // After the last cell: an empty last page.
  const std::uint64_t last = packVoxelKey(page.cells.back().first);
  const ReadPage none = readPage(exportVoxelPage(map, chairs, last, 100).bytes);
  EXPECT_TRUE(none.cells.empty());
  EXPECT_EQ(none.header["total"], 2u);
  EXPECT_TRUE(none.header["next"].is_null());
  SemanticMap empty(testOptions());
  const ReadPage nothing = readPage(exportVoxelPage(empty, {}, std::nullopt, 10).bytes);
  EXPECT_TRUE(nothing.cells.empty());
  EXPECT_TRUE(nothing.header["classes"].empty());
}

// ------------------------------------------------------------------------------------------
// ExportFilter

/// The cells each of the four exports writes under `filter`; all must agree.
std::set<VoxelKey> exportedKeys(const SemanticMap& map, const ExportFilter& filter) {
  const ExportResult bt = exportBinaryOcTree(map, filter);
  const ExportResult ply = exportPly(map, filter);
  const ExportResult json = exportJson(map, filter);
  const std::set<VoxelKey> keys = keysOfJson(map, json.bytes);
  EXPECT_EQ(json.cells, keys.size());
  EXPECT_EQ(bt.cells, keys.size());
  EXPECT_EQ(ply.cells, keys.size());
  std::set<VoxelKey> ply_keys;
  for (const PlyVertex& v : parsePly(ply.bytes).vertices) ply_keys.insert(map.keyOf(v.centre));
  EXPECT_EQ(ply_keys, keys);
  // An empty ColorOcTree export is MapIoColorOcTreeDeathTest's business: run in a child process
  // there, since OctoMap crashes on an empty ColorOcTree's updateInnerOccupancy.
  if (keys.empty()) return keys;
  const ExportResult ot = exportColorOcTree(map, filter);
  EXPECT_EQ(ot.cells, keys.size());
  const auto tree = readColourTree(ot.bytes);
  EXPECT_NE(tree, nullptr);
  if (tree) {
    std::set<VoxelKey> ot_keys;
    for (const auto& entry : leavesOf(*tree)) ot_keys.insert(entry.first);
    EXPECT_EQ(ot_keys, keys);
  }
  return keys;
}

TEST(MapIoFilter, DefaultMinProbabilityIsTheMapsOption) {
  FusionOptions o = testOptions();
  o.min_probability = 0.55;
  o.core_probability = 0.6;
  SemanticMap map(o);
  fillSample(map);
  EXPECT_EQ(exportedKeys(map, {}),
            (std::set<VoxelKey>{{0, 0, 0}, {1, 0, 0}, {-1, -1, -1}, {10, 0, -20}}));
}

TEST(MapIoFilter, MinProbabilityOverridesTheMapsOption) {
  SemanticMap map(testOptions());
  fillSample(map);
  ExportFilter f;
  f.min_probability = 0.5;  // 0.5 itself reaches it
  EXPECT_EQ(exportedKeys(map, f),
            (std::set<VoxelKey>{{0, 0, 0}, {1, 0, 0}, {-3, 2, -1}, {-1, -1, -1}, {10, 0, -20}}));
  f.min_probability = 0.05;
  std::set<VoxelKey> all = keysOf(sampleExported());
  all.insert(VoxelKey{2, 2, 2});
  EXPECT_EQ(exportedKeys(map, f), all);
  f.min_probability = 0.96;
  EXPECT_TRUE(exportedKeys(map, f).empty());
}

TEST(MapIoFilter, ClassKeepsCellsWhoseTopClassItIs) {
  SemanticMap map(testOptions());
  fillSample(map);
  ExportFilter f;
  f.class_name = "cup";  // the (-1,-1,-1) cell holds cup, but its top class is bottle
  EXPECT_EQ(exportedKeys(map, f), (std::set<VoxelKey>{{0, 0, 0}, {1, 0, 0}}));
  f.class_name = "  Bottle";
  EXPECT_EQ(exportedKeys(map, f), (std::set<VoxelKey>{{-3, 2, -1}, {-1, -1, -1}}));
  f.class_name = "sofa";
  EXPECT_TRUE(exportedKeys(map, f).empty());
  EXPECT_EQ(map.findClass("sofa"), kNoClass);
}

TEST(MapIoFilter, RegionKeepsCellsWhoseCentreIsInside) {
  SemanticMap map(testOptions());
  fillSample(map);
  ExportFilter f;
  Aabb box;
  box.min = Eigen::Vector3f(-0.2f, -0.2f, -0.2f);
  box.max = Eigen::Vector3f(0.1f, 0.1f, 0.1f);
  f.region = box;
  // Centres (0.025, ...), (0.075, 0.025, 0.025), (-0.025, ...) are inside; (-0.125, 0.125,
  // -0.025) is not (y > 0.1).
  EXPECT_EQ(exportedKeys(map, f), (std::set<VoxelKey>{{0, 0, 0}, {1, 0, 0}, {-1, -1, -1}}));
  f.class_name = "cup";
  EXPECT_EQ(exportedKeys(map, f), (std::set<VoxelKey>{{0, 0, 0}, {1, 0, 0}}));
  f.class_name.reset();
  f.min_probability = 0.7;
  EXPECT_EQ(exportedKeys(map, f), (std::set<VoxelKey>{{0, 0, 0}}));
}

// ------------------------------------------------------------------------------------------
// importOcTree

TEST(MapIoImport, ColorOcTreeRoundTripRestoresCellsClassesAndProbabilities) {
  ClassRegistry registry;
  ASSERT_TRUE(registry.setColour("widget", Rgb{1, 2, 3}).ok());
  SemanticMap source(testOptions(), registry);
  const std::map<VoxelKey, Expected> cells = {
      {{0, 0, 0}, {"cup", 0.8f}},           {{-3, 2, -1}, {"bottle", 0.5f}},
      {{5, -7, 4}, {"chair", 0.25f}},       {{7, 7, 7}, {"widget", 0.45f}},
      {{-32768, 1, 2}, {"cup", 0.7f}},      {{32767, -32768, 32767}, {"chair", 0.66f}},
      {{100, -200, 300}, {"widget", 0.95f}}};
  for (const auto& [k, e] : cells) setCell(source, k, e.cls, e.p);
  const ExportResult out = exportColorOcTree(source);
  ASSERT_EQ(out.cells, cells.size());

  SemanticMap imported(testOptions(), registry);
  const auto n = importOcTree(imported, out.bytes);
  ASSERT_TRUE(n.ok()) << n.error().message;
  EXPECT_EQ(*n, cells.size());
  EXPECT_EQ(imported.size(), cells.size());
  for (const auto& [k, e] : cells) {
    const Expected got = topOf(imported, k);
    EXPECT_EQ(got.cls, e.cls) << k.x << "," << k.y << "," << k.z;
    EXPECT_NEAR(got.p, e.p, 1e-4) << k.x << "," << k.y << "," << k.z;
    EXPECT_EQ(contents(imported)[k].size(), 1u);
  }
  const std::vector<std::string>& names = imported.classNames();
  EXPECT_EQ(std::set<std::string>(names.begin(), names.end()),
            (std::set<std::string>{"cup", "bottle", "chair", "widget"}));
}

TEST(MapIoImport, RoundTripCarriesOnlyTheTopClass) {
  SemanticMap source(testOptions());
  fillSample(source);
  SemanticMap imported(testOptions());
  const auto n = importOcTree(imported, exportColorOcTree(source).bytes);
  ASSERT_TRUE(n.ok()) << n.error().message;
  const auto expected = sampleExported();
  EXPECT_EQ(*n, expected.size());
  const auto got = contents(imported);
  ASSERT_EQ(got.size(), expected.size());
  for (const auto& [k, e] : expected) {
    ASSERT_EQ(got.count(k), 1u);
    ASSERT_EQ(got.at(k).size(), 1u);
    ASSERT_EQ(got.at(k).count(e.cls), 1u) << e.cls;
    EXPECT_NEAR(got.at(k).at(e.cls), e.p, 1e-4);
  }
}

/// A ColorOcTree at 0.05 m with the full block of (2^levels)^3 leaves starting at `origin`
/// (aligned), all with probability p and colour `colour`, then pruned.
std::string prunedBlock(const VoxelKey& origin, int levels, double p, Rgb colour) {
  octomap::ColorOcTree tree(0.05);
  const int n = 1 << levels;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      for (int k = 0; k < n; ++k) {
        const octomap::OcTreeKey key =
            octoKeyOf(VoxelKey{origin.x + i, origin.y + j, origin.z + k});
        tree.setNodeValue(key, octomap::logodds(p), true);
        tree.setNodeColor(key, colour.r, colour.g, colour.b);
      }
    }
  }
  tree.updateInnerOccupancy();
  tree.prune();
  std::size_t leaves = 0;
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    ++leaves;
    EXPECT_EQ(it.getDepth(), 16u - static_cast<unsigned>(levels)) << "block was not pruned";
  }
  EXPECT_EQ(leaves, 1u) << "block was not pruned";
  return writeTree(tree);
}

TEST(MapIoImport, PrunedLeafAtDepth15ExpandsIntoEightCells) {
  const VoxelKey origin{10, -4, 6};  // OctoMap keys 32778, 32764, 32774: even
  const std::string bytes = prunedBlock(origin, 1, 0.7, Rgb{0xFF, 0x00, 0x00});
  SemanticMap map(testOptions());
  const auto n = importOcTree(map, bytes);
  ASSERT_TRUE(n.ok()) << n.error().message;
  EXPECT_EQ(*n, 8u);
  EXPECT_EQ(map.size(), 8u);
  for (int i = 0; i < 8; ++i) {
    const VoxelKey k{origin.x + (i & 1), origin.y + ((i >> 1) & 1), origin.z + ((i >> 2) & 1)};
    const Expected got = topOf(map, k);
    EXPECT_EQ(got.cls, "cup") << k.x << "," << k.y << "," << k.z;
    EXPECT_NEAR(got.p, 0.7, 1e-4);
  }
}

TEST(MapIoImport, PrunedLeafAtDepth14ExpandsInto64Cells) {
  const VoxelKey origin{8, -4, -8};  // OctoMap keys divisible by 4
  const std::string bytes = prunedBlock(origin, 2, 0.6, Rgb{0x00, 0xFF, 0x00});
  SemanticMap map(testOptions());
  const auto n = importOcTree(map, bytes);
  ASSERT_TRUE(n.ok()) << n.error().message;
  EXPECT_EQ(*n, 64u);
  EXPECT_EQ(map.size(), 64u);
  std::size_t found = 0;
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) {
      for (int k = 0; k < 4; ++k) {
        const Expected got = topOf(map, VoxelKey{origin.x + i, origin.y + j, origin.z + k});
        if (got.cls == "bottle" && std::fabs(got.p - 0.6f) < 1e-4f) ++found;
      }
    }
  }
  EXPECT_EQ(found, 64u);
}

TEST(MapIoImport, ResolutionMismatchFailsAndChangesNothing) {
  octomap::ColorOcTree tree(0.1);
  tree.setNodeValue(octomap::point3d(0.01f, 0.01f, 0.01f), octomap::logodds(0.8), true);
  tree.setNodeColor(0.01f, 0.01f, 0.01f, 0xFF, 0x00, 0x00);
  const std::string ot = writeTree(tree);

  SemanticMap map(testOptions());  // voxel 0.05
  setCell(map, {1, 2, 3}, "chair", 0.4f);
  const auto before = contents(map);
  const auto classes = map.classNames();
  const auto r = importOcTree(map, ot);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(contents(map), before);
  EXPECT_EQ(map.classNames(), classes);

  octomap::OcTree binary(0.1);
  binary.updateNode(octomap::point3d(0.01f, 0.01f, 0.01f), true);
  std::ostringstream bt;
  ASSERT_TRUE(binary.writeBinary(bt));
  const auto rb = importOcTree(map, bt.str());
  EXPECT_FALSE(rb.ok());
  EXPECT_EQ(contents(map), before);
  EXPECT_EQ(map.classNames(), classes);
}

TEST(MapIoImport, GarbageBytesFailAndChangeNothing) {
  SemanticMap map(testOptions());
  setCell(map, {1, 2, 3}, "chair", 0.4f);
  const auto before = contents(map);
  const std::string binary_header_only = "# Octomap OcTree binary file\n\x01\x02\x03";
  for (const std::string& bytes :
       {std::string(), std::string("hello world"), std::string("\0\1\2\3\4\5", 6),
        std::string("# Octomap OcTree file\nnot a header at all\n"), binary_header_only}) {
    const auto r = importOcTree(map, bytes);
    EXPECT_FALSE(r.ok()) << bytes.size() << " bytes";
    EXPECT_EQ(contents(map), before);
    EXPECT_EQ(map.classNames().size(), 1u);
  }
}

// Imports `bytes` into a map holding one cell and exits 0 when the import failed (with `code`
// and a message holding `why`, when given) and left the map as it was. Runs in a child process
// with capped resources: OctoMap fills what a truncated stream lacks with garbage nodes, and a
// crafted file can ask for more nodes and cells than memory holds.
[[noreturn]] void importRefusedAndExit(const std::string& bytes,
                                       std::optional<ErrorCode> code = std::nullopt,
                                       const std::string& why = "") {
  test::capChildResources();
  SemanticMap map(testOptions());
  setCell(map, {1, 2, 3}, "chair", 0.4f);
  const auto before = contents(map);
  const auto r = importOcTree(map, bytes);
  if (r.ok()) std::fprintf(stderr, "import succeeded with %zu cells\n", *r);
  if (!r.ok()) std::fprintf(stderr, "import failed: %s\n", r.error().message.c_str());
  const bool as_expected = !r.ok() && (!code || r.error().code == *code) &&
                           r.error().message.find(why) != std::string::npos;
  std::exit(as_expected && contents(map) == before ? 0 : 1);
}

TEST(MapIoImportDeathTest, TruncatedFilesFailAndChangeNothing) {
  SemanticMap source(testOptions());
  fillSample(source);
  for (const bool binary : {false, true}) {
    const std::string bytes =
        binary ? exportBinaryOcTree(source).bytes : exportColorOcTree(source).bytes;
    const std::size_t data = bytes.find("data\n") + 5;  // the end of the text header
    ASSERT_LT(data, bytes.size());
    for (const double kept : {0.0, 0.5, 0.95}) {
      const auto cut =
          data + static_cast<std::size_t>(kept * static_cast<double>(bytes.size() - data));
      EXPECT_EXIT(importRefusedAndExit(bytes.substr(0, cut)), ::testing::ExitedWithCode(0), "")
          << (binary ? ".bt" : ".ot") << " cut to " << cut << " of " << bytes.size() << " bytes";
    }
  }
}

TEST(MapIoImport, BinaryTreeCellsGetTheDefaultClass) {
  SemanticMap source(testOptions());
  fillSample(source);
  std::map<VoxelKey, Expected> expected = sampleExported();
  for (int i = 0; i < 8; ++i) {  // a block the .bt stores pruned
    const VoxelKey k{20 + (i & 1), 30 + ((i >> 1) & 1), -40 + ((i >> 2) & 1)};
    setCell(source, k, "chair", 0.7f);
    expected[k] = {"chair", 0.7f};
  }
  const ExportResult out = exportBinaryOcTree(source);
  ASSERT_EQ(out.cells, expected.size());

  SemanticMap imported(testOptions());
  const auto n = importOcTree(imported, out.bytes, "thing");
  ASSERT_TRUE(n.ok()) << n.error().message;
  EXPECT_EQ(*n, expected.size());
  EXPECT_EQ(imported.size(), expected.size());
  EXPECT_EQ(imported.classNames(), (std::vector<std::string>{"thing"}));
  // A binary tree holds occupied / free only: occupied leaves read back at the clamping maximum.
  const double occupied_p = octomap::OcTree(0.05).getClampingThresMax();
  for (const auto& entry : expected) {
    const Expected got = topOf(imported, entry.first);
    EXPECT_EQ(got.cls, "thing");
    EXPECT_NEAR(got.p, occupied_p, 1e-4);
  }
}

TEST(MapIoImport, BinaryTreeDefaultClassIsUnknown) {
  SemanticMap source(testOptions());
  setCell(source, {0, 0, 0}, "cup", 0.9f);
  SemanticMap imported(testOptions());
  const auto n = importOcTree(imported, exportBinaryOcTree(source).bytes);
  ASSERT_TRUE(n.ok()) << n.error().message;
  EXPECT_EQ(*n, 1u);
  EXPECT_EQ(topOf(imported, VoxelKey{0, 0, 0}).cls, "unknown");
}

TEST(MapIoImport, PlainOcTreeOtGetsTheDefaultClassAndItsOccupancy) {
  octomap::OcTree tree(0.05);
  tree.setNodeValue(octoKeyOf(VoxelKey{3, -3, 3}), octomap::logodds(0.8), true);
  tree.updateInnerOccupancy();
  const std::string bytes = writeTree(tree);
  ASSERT_EQ(bytes.rfind("# Octomap OcTree file", 0), 0u);
  SemanticMap map(testOptions());
  const auto n = importOcTree(map, bytes, "thing");
  ASSERT_TRUE(n.ok()) << n.error().message;
  EXPECT_EQ(*n, 1u);
  const Expected got = topOf(map, VoxelKey{3, -3, 3});
  EXPECT_EQ(got.cls, "thing");
  EXPECT_NEAR(got.p, 0.8, 1e-4);
}

/// A ColorOcTree at 0.05 m with one leaf per (key, p, colour), its clamping wide open.
std::string colourTree(const std::vector<std::pair<VoxelKey, std::pair<double, Rgb>>>& leaves) {
  octomap::ColorOcTree tree(0.05);
  tree.setClampingThresMin(0.001);
  tree.setClampingThresMax(0.9999);
  for (const auto& [k, value] : leaves) {
    const octomap::OcTreeKey key = octoKeyOf(k);
    tree.setNodeValue(key, octomap::logodds(value.first), true);
    tree.setNodeColor(key, value.second.r, value.second.g, value.second.b);
  }
  tree.updateInnerOccupancy();
  return writeTree(tree);
}

TEST(MapIoImport, UnknownColourGetsTheDefaultClass) {
  const std::string bytes = colourTree({{{1, 1, 1}, {0.6, Rgb{3, 3, 3}}}});
  SemanticMap a(testOptions());
  ASSERT_TRUE(importOcTree(a, bytes).ok());
  EXPECT_EQ(topOf(a, VoxelKey{1, 1, 1}).cls, "unknown");
  SemanticMap b(testOptions());
  ASSERT_TRUE(importOcTree(b, bytes, "Mystery_Thing").ok());
  EXPECT_EQ(topOf(b, VoxelKey{1, 1, 1}).cls, "mystery thing");
  EXPECT_NEAR(topOf(b, VoxelKey{1, 1, 1}).p, 0.6, 1e-4);
}

TEST(MapIoImport, ColourMatchesTheMapsClassesBeforeTheRegistrys) {
  ClassRegistry registry;
  ASSERT_TRUE(registry.setColour("alpha", Rgb{10, 20, 30}).ok());
  ASSERT_TRUE(registry.setColour("beta", Rgb{10, 20, 30}).ok());
  const std::string bytes = colourTree({{{1, 1, 1}, {0.6, Rgb{10, 20, 30}}}});

  SemanticMap knows_beta(testOptions(), registry);
  knows_beta.classId("beta");
  ASSERT_TRUE(importOcTree(knows_beta, bytes).ok());
  EXPECT_EQ(topOf(knows_beta, VoxelKey{1, 1, 1}).cls, "beta");

  SemanticMap fresh(testOptions(), registry);  // registry entries, sorted by name
  ASSERT_TRUE(importOcTree(fresh, bytes).ok());
  EXPECT_EQ(topOf(fresh, VoxelKey{1, 1, 1}).cls, "alpha");
}

TEST(MapIoImport, LeavesAtOrUnderPruneBelowAreSkipped) {
  const std::string bytes = colourTree({{{0, 0, 0}, {0.01, Rgb{0xFF, 0, 0}}},
                                        {{1, 0, 0}, {0.5, Rgb{0xFF, 0, 0}}},
                                        {{2, 0, 0}, {0.03, Rgb{0xFF, 0, 0}}}});
  SemanticMap map(testOptions());  // prune_below 0.02
  const auto n = importOcTree(map, bytes);
  ASSERT_TRUE(n.ok()) << n.error().message;
  EXPECT_EQ(*n, 2u);
  EXPECT_EQ(map.size(), 2u);
  EXPECT_EQ(map.find(VoxelKey{0, 0, 0}), nullptr);
  EXPECT_NEAR(topOf(map, VoxelKey{2, 0, 0}).p, 0.03, 1e-5);
}

TEST(MapIoImport, ImportAddsTheClassToAnExistingCell) {
  SemanticMap map(testOptions());
  setCell(map, {4, 4, 4}, "chair", 0.4f);
  const std::string bytes = colourTree({{{4, 4, 4}, {0.7, Rgb{0xFF, 0, 0}}}});
  const auto n = importOcTree(map, bytes);
  ASSERT_TRUE(n.ok()) << n.error().message;
  EXPECT_EQ(map.size(), 1u);
  const auto got = contents(map).at(VoxelKey{4, 4, 4});
  ASSERT_EQ(got.size(), 2u);
  EXPECT_FLOAT_EQ(got.at("chair"), 0.4f);
  EXPECT_NEAR(got.at("cup"), 0.7, 1e-4);
}

TEST(MapIoImport, UnsupportedTreeTypeFailsAndChangesNothing) {
  octomap::OcTreeStamped tree(0.05);
  tree.updateNode(octomap::point3d(0.01f, 0.01f, 0.01f), true);
  const std::string bytes = writeTree(tree);
  ASSERT_EQ(bytes.rfind("# Octomap OcTree file", 0), 0u);
  SemanticMap map(testOptions());
  setCell(map, {1, 2, 3}, "chair", 0.4f);
  const auto before = contents(map);
  const auto r = importOcTree(map, bytes);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kUnsupported);
  EXPECT_EQ(contents(map), before);
}

}  // namespace

TEST(MapIoImport, FreeLeavesOfAnOccupancyTreeAreNotObjects) {
  octomap::OcTree tree(0.05);
  tree.updateNode(octomap::point3d(0.01f, 0.01f, 0.01f), true);   // cell (0, 0, 0)
  tree.updateNode(octomap::point3d(0.51f, 0.01f, 0.01f), false);  // cell (10, 0, 0), free
  std::ostringstream ss;
  tree.writeBinary(ss);
  SemanticMap map(testOptions());
  const auto n = importOcTree(map, ss.str(), "thing");
  ASSERT_TRUE(n.ok()) << n.error().message;
  EXPECT_EQ(*n, 1u);
  EXPECT_NE(map.find({0, 0, 0}), nullptr);
  EXPECT_EQ(map.find({10, 0, 0}), nullptr);
}

TEST(MapIoImport, ALeafStandingForTooManyCellsFailsAndChangesNothing) {
  // A hand-made ColorOcTree whose root is a leaf: one node standing for 65536^3 cells.
  std::string bytes = "# Octomap OcTree file\nid ColorOcTree\nsize 1\nres 0.05\ndata\n";
  const float log_odds = 2.0f;
  bytes.append(reinterpret_cast<const char*>(&log_odds), sizeof(log_odds));
  bytes += std::string("\xff\x00\x00", 3);  // colour
  bytes += std::string(1, '\0');            // no children
  SemanticMap map(testOptions());
  setCell(map, {1, 2, 3}, "chair", 0.4f);
  const auto before = contents(map);
  const auto r = importOcTree(map, bytes);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kTooLarge);
  EXPECT_NE(r.error().message.find("more than 16777216 cells"), std::string::npos);
  EXPECT_EQ(contents(map), before);
}

TEST(MapIoImport, HeadersOctoMapWouldReadDifferentlyCannotSmuggleData) {
  // A size hidden from a line-based reader, with a partial node after "data": the walk of the
  // data decides, whatever the header says.
  for (const std::string header :
       {"# Octomap OcTree file\n size 5\nid ColorOcTree\nres 0.05\ndata\n",
        "# Octomap OcTree file\nid ColorOcTree\nres 0.05 size 5\ndata\n",
        "# Octomap OcTree file\nid ColorOcTree\nsize 0\nres 0.05\ndata\n"}) {
    SemanticMap map(testOptions());
    const auto r = importOcTree(map, header + std::string("\x01\x02\x03", 3));
    EXPECT_FALSE(r.ok()) << header;
    EXPECT_EQ(map.size(), 0u);
  }
}

TEST(MapIoImportDeathTest, AmplifyingFilesAreRefusedBeforeOctoMapBuildsThem) {
  // 2^21 inner nodes at depth 14 with eight occupied leaves of 2^3 cells each: a 4.8 MB file
  // of 2^27 cells, and 19 M nodes OctoMap would allocate first.
  const std::string occupied = test::craftedBinaryTree(7, 14, 0xAA);
  ASSERT_GT(occupied.size(), 4'000'000u);
  EXPECT_EXIT(
      importRefusedAndExit(occupied, ErrorCode::kTooLarge, "expands to more than 16777216 cells"),
      ::testing::ExitedWithCode(0), "");
  // The same of free leaves expands to no cell, yet to 2^24 leaf nodes.
  const std::string free = test::craftedBinaryTree(7, 14, 0x55);
  EXPECT_EXIT(importRefusedAndExit(free, ErrorCode::kTooLarge, "more than 16777216 nodes"),
              ::testing::ExitedWithCode(0), "");
  // Two occupied leaves at depth 7: 14 bytes for 2^28 cells.
  const std::string tiny = test::craftedBinaryTree(6, 6, 0x02);
  EXPECT_LT(tiny.size(), 80u);
  EXPECT_EXIT(importRefusedAndExit(tiny, ErrorCode::kTooLarge, "expands to more than"),
              ::testing::ExitedWithCode(0), "");
}

TEST(MapIoImport, TheCountFollowsWhichLeavesBecomeCells) {
  // Leaves that the import skips do not count: a free root leaf of an OcTree (65536^3 cells of
  // free space), a ColorOcTree root leaf at or under prune_below.
  auto rootLeaf = [](const std::string& id, float log_odds) {
    std::string bytes = "# Octomap OcTree file\nid " + id + "\nsize 1\nres 0.05\ndata\n";
    bytes.append(reinterpret_cast<const char*>(&log_odds), sizeof(log_odds));
    if (id == "ColorOcTree") bytes += std::string("\xff\x00\x00", 3);
    bytes += std::string(1, '\0');
    return bytes;
  };
  SemanticMap map(testOptions());  // prune_below 0.02
  const auto free_space = importOcTree(map, rootLeaf("OcTree", -2.0f));
  ASSERT_TRUE(free_space.ok()) << free_space.error().message;
  EXPECT_EQ(*free_space, 0u);
  const auto faint = importOcTree(map, rootLeaf("ColorOcTree", octomap::logodds(0.01)));
  ASSERT_TRUE(faint.ok()) << faint.error().message;
  EXPECT_EQ(*faint, 0u);
  EXPECT_EQ(map.size(), 0u);
  const auto occupied = importOcTree(map, rootLeaf("OcTree", 0.5f));
  ASSERT_FALSE(occupied.ok());
  EXPECT_EQ(occupied.error().code, ErrorCode::kTooLarge);
  // A tree at the cap's edge in leaves of 8 cells is counted exactly: 8 leaves of 8 cells.
  const std::string small = test::craftedBinaryTree(15, 15, 0xAA);
  const auto n = importOcTree(map, small);
  ASSERT_TRUE(n.ok()) << n.error().message;
  EXPECT_EQ(*n, 8u);  // one node at depth 15 with 8 occupied leaves at depth 16
}

TEST(MapIoImport, ClassNamesUpToTheLimitSurviveAnOtRoundTrip) {
  // 64 code points of two bytes each: 128 bytes, within the class name rule.
  std::string long_name;
  for (int i = 0; i < 64; ++i) long_name += "\xC3\xA9";
  SemanticMap source(testOptions());
  setCell(source, {1, 1, 1}, long_name, 0.8f);
  setCell(source, {2, 1, 1}, "cup", 0.7f);
  const ExportResult ot = exportColorOcTree(source);
  ASSERT_EQ(ot.cells, 2u);
  SemanticMap fresh(testOptions());
  const auto n = importOcTree(fresh, ot.bytes);
  ASSERT_TRUE(n.ok()) << n.error().message;
  EXPECT_EQ(topOf(fresh, VoxelKey{1, 1, 1}).cls, long_name);
  EXPECT_EQ(topOf(fresh, VoxelKey{2, 1, 1}).cls, "cup");
  EXPECT_EQ(fresh.findClass("unknown"), kNoClass);
}
