// Unit tests of the service's parts that need no HTTP: the store's block codec and its SQLite
// tables, the JSON forms, semmapd's configuration, the Prometheus text and the event log.

#include <sqlite3.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "app/metrics.h"
#include "app/service.h"
#include "app/session_settings.h"
#include "app/wire.h"
#include "config.h"
#include "pg_test_server.h"
#include "semmap/mapping/block_codec.h"
#include "semmap/proto/query.h"
#include "semmap/proto/session.h"
#include "store/open_store.h"
#include "store/pg_store.h"
#include "store/sqlite_store.h"
#include "test_util.h"

using namespace semmap;
using namespace semmap::server;
using namespace semmap::proto;
using nlohmann::json;

namespace {

// ---------------------------------------------------------------------------------------------
// Helpers

using CellMap = std::map<std::uint64_t, MapCell>;

CellMap cellsOf(const SemanticMap& map) {
  CellMap out;
  map.forEach([&](const VoxelKey& k, const MapCell& c) { out.emplace(packVoxelKey(k), c); });
  return out;
}

std::string keyText(std::uint64_t packed) {
  const VoxelKey k = unpackVoxelKey(packed);
  return "(" + std::to_string(k.x) + ", " + std::to_string(k.y) + ", " + std::to_string(k.z) + ")";
}

// Every field, the probabilities bit for bit: the store promises the cells back exactly.
::testing::AssertionResult sameCell(const MapCell& a, const MapCell& b) {
  if (a.classes != b.classes) return ::testing::AssertionFailure() << "classes differ";
  if (std::memcmp(a.p.data(), b.p.data(), sizeof(float) * MapCell::kSlots) != 0) {
    return ::testing::AssertionFailure()
           << "probabilities differ: " << a.p[0] << " " << a.p[1] << " " << a.p[2] << " " << a.p[3]
           << " vs " << b.p[0] << " " << b.p[1] << " " << b.p[2] << " " << b.p[3];
  }
  if (a.object != b.object) {
    return ::testing::AssertionFailure() << "object " << a.object << " vs " << b.object;
  }
  if (a.last_observed != b.last_observed) {
    return ::testing::AssertionFailure()
           << "last_observed " << a.last_observed << " vs " << b.last_observed;
  }
  if (a.observations != b.observations) {
    return ::testing::AssertionFailure()
           << "observations " << a.observations << " vs " << b.observations;
  }
  if (a.evidence != b.evidence) {
    return ::testing::AssertionFailure()
           << "evidence " << int{a.evidence} << " vs " << int{b.evidence};
  }
  return ::testing::AssertionSuccess();
}

::testing::AssertionResult sameCells(const CellMap& a, const CellMap& b) {
  if (a.size() != b.size()) {
    return ::testing::AssertionFailure() << a.size() << " cells vs " << b.size();
  }
  for (const auto& [key, cell] : a) {
    const auto it = b.find(key);
    if (it == b.end()) return ::testing::AssertionFailure() << "no cell at " << keyText(key);
    if (auto same = sameCell(cell, it->second); !same) {
      return ::testing::AssertionFailure() << "cell " << keyText(key) << ": " << same.message();
    }
  }
  return ::testing::AssertionSuccess();
}

::testing::AssertionResult sameMaps(const SemanticMap& a, const SemanticMap& b) {
  if (a.classNames() != b.classNames()) return ::testing::AssertionFailure() << "classes differ";
  return sameCells(cellsOf(a), cellsOf(b));
}

::testing::AssertionResult sameObject(const SemanticObject& a, const SemanticObject& b) {
  auto fail = [&](const char* field) {
    return ::testing::AssertionFailure() << "object " << a.id << ": " << field << " differs";
  };
  if (a.id != b.id) return fail("id");
  if (a.class_name != b.class_name) return fail("class_name");
  if (a.centroid != b.centroid) return fail("centroid");
  if (a.box.min != b.box.min) return fail("box.min");
  if (a.box.max != b.box.max) return fail("box.max");
  if (a.confidence != b.confidence) return fail("confidence");
  if (a.voxels != b.voxels) return fail("voxels");
  if (a.observations != b.observations) return fail("observations");
  if (a.first_seen != b.first_seen) return fail("first_seen");
  if (a.last_seen != b.last_seen) return fail("last_seen");
  return ::testing::AssertionSuccess();
}

::testing::AssertionResult sameObjects(const std::vector<SemanticObject>& a,
                                       const std::vector<SemanticObject>& b) {
  if (a.size() != b.size()) {
    return ::testing::AssertionFailure() << a.size() << " objects vs " << b.size();
  }
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (auto same = sameObject(a[i], b[i]); !same) return same;
  }
  return ::testing::AssertionSuccess();
}

SemanticObject makeObject(std::uint32_t id, const std::string& cls, float x) {
  SemanticObject o;
  o.id = id;
  o.class_name = cls;
  o.centroid = Eigen::Vector3f(x, -x / 3.0f, 0.1f * x);
  o.box.min = Eigen::Vector3f(x - 0.25f, -1.0f / 7.0f, 0.0f);
  o.box.max = Eigen::Vector3f(x + 0.25f, 0.3f, 1.1f);
  o.confidence = 0.1f * static_cast<float>(id) + 1.0f / 3.0f;
  o.voxels = 10u + id;
  o.observations = 3u * id;
  o.first_seen = 1.25 * id;
  o.last_seen = 1.25 * id + 1.0 / 3.0;
  return o;
}

// Little-endian raw values, as the block layout stores them.
template <class T>
void put(std::string& out, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  out.append(b, sizeof(T));
}

// A cell as blocks held it before cells had evidence: u16 offset, u8 slot mask, per slot (u16
// class, f32 p), u32 object, u32 last_observed, u16 observations.
std::string oldCellBytes(std::uint16_t offset,
                         const std::vector<std::pair<std::uint16_t, float>>& cs,
                         std::uint32_t object, std::uint32_t last_observed,
                         std::uint16_t observations) {
  std::string out;
  put(out, offset);
  // The slot mask of classes in slots 0 .. n - 1 (5 classes give 31, which no cell can have).
  put(out, static_cast<std::uint8_t>((1u << cs.size()) - 1u));
  for (const auto& [c, p] : cs) {
    put(out, c);
    put(out, p);
  }
  put(out, object);
  put(out, last_observed);
  put(out, observations);
  return out;
}

// One stored cell: the same, then u8 evidence.
std::string cellBytes(std::uint16_t offset, const std::vector<std::pair<std::uint16_t, float>>& cs,
                      std::uint32_t object, std::uint32_t last_observed, std::uint16_t observations,
                      std::uint8_t evidence = 0) {
  std::string out = oldCellBytes(offset, cs, object, last_observed, observations);
  put(out, evidence);
  return out;
}

std::uint16_t offsetOf(int dx, int dy, int dz) {
  return static_cast<std::uint16_t>(static_cast<unsigned>(dx) | static_cast<unsigned>(dy) << 3u |
                                    static_cast<unsigned>(dz) << 6u);
}

// Direct SQLite access, for what the Store does not expose.
std::int64_t queryInt(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  std::int64_t v = -1;
  if (sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READWRITE, nullptr) == SQLITE_OK) {
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(db, sql.c_str(), -1, &st, nullptr) == SQLITE_OK &&
        sqlite3_step(st) == SQLITE_ROW) {
      v = sqlite3_column_int64(st, 0);
    }
    sqlite3_finalize(st);
  }
  sqlite3_close(db);
  return v;
}

bool execSql(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  bool ok = sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READWRITE, nullptr) == SQLITE_OK &&
            sqlite3_exec(db, sql.c_str(), nullptr, nullptr, nullptr) == SQLITE_OK;
  sqlite3_close(db);
  return ok;
}

std::vector<std::string> linesOf(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) out.push_back(line);
  return out;
}

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// ---------------------------------------------------------------------------------------------
// Blocks

// A map whose cells straddle block edges on every axis, on both sides of the origin, with one to
// four classes, object ids, observation counts and extreme values.
SemanticMap blockTestMap() {
  SemanticMap map;
  const std::array<ClassId, 5> ids = {map.classId("chair"), map.classId("table"),
                                      map.classId("cup"), map.classId("lamp"), map.classId("sofa")};
  const std::array<float, 8> ps = {0.5f,   1.0f,   0.0f, std::nextafter(1.0f, 0.0f),
                                   1e-40f, 0.125f, 0.3f, 1.0f / 3.0f};
  const int coords[] = {-9, -8, -1, 0, 7, 8};
  int i = 0;
  for (int x : coords) {
    for (int y : coords) {
      for (int z : coords) {
        const VoxelKey key{x, y, z};
        const int n = 1 + i % MapCell::kSlots;
        for (int s = 0; s < n; ++s) {
          map.setProbability(key, ids[static_cast<std::size_t>((i + s) % 5)],
                             ps[static_cast<std::size_t>((i + 3 * s) % 8)]);
        }
        if (i % 3 == 0) map.setObject(key, 1u + static_cast<std::uint32_t>(i));
        if (i % 5 == 0) {
          MapCell c = *map.find(key);
          c.last_observed = 1000u + static_cast<std::uint32_t>(i);
          c.observations = static_cast<std::uint16_t>(300 * i);
          map.restoreCell(key, c);
        }
        ++i;
      }
    }
  }
  // The packed keys' extremes, with every counter at its maximum.
  for (const VoxelKey& key : {VoxelKey{-(1 << 20), -(1 << 20), -(1 << 20)},
                              VoxelKey{(1 << 20) - 1, (1 << 20) - 1, (1 << 20) - 1},
                              VoxelKey{-(1 << 20), 0, (1 << 20) - 1}}) {
    MapCell c;
    c.classes = {ids[4], ids[0], ids[2], ids[1]};
    c.p = {0.25f, 0.5f, 0.75f, 1.0f};
    c.object = 0xFFFFFFFFu;
    c.last_observed = 0xFFFFFFFFu;
    c.observations = 0xFFFF;
    map.restoreCell(key, c);
  }
  return map;
}

TEST(Blocks, BlockOfFloorsNegativeKeysAtEdges) {
  const auto x = [](int v) { return unpackVoxelKey(blockOf(VoxelKey{v, 0, 0})).x; };
  EXPECT_EQ(x(0), 0);
  EXPECT_EQ(x(7), 0);
  EXPECT_EQ(x(8), 1);
  EXPECT_EQ(x(-1), -1);
  EXPECT_EQ(x(-8), -1);
  EXPECT_EQ(x(-9), -2);
  EXPECT_EQ(x(-16), -2);
  EXPECT_EQ(x(-17), -3);
  EXPECT_EQ(unpackVoxelKey(blockOf(VoxelKey{-9, -1, 8})), (VoxelKey{-2, -1, 1}));
  EXPECT_EQ(unpackVoxelKey(blockOf(VoxelKey{-(1 << 20), 0, (1 << 20) - 1})),
            (VoxelKey{-(1 << 17), 0, (1 << 17) - 1}));
}

TEST(Blocks, EveryBlockRoundTripsExactly) {
  const SemanticMap map = blockTestMap();
  ASSERT_EQ(map.size(), 6u * 6u * 6u + 3u);
  std::set<std::uint64_t> blocks;
  map.forEach([&](const VoxelKey& k, const MapCell&) { blocks.insert(blockOf(k)); });
  // 6 coordinates fall in blocks -2, -1, 0, 1 on each axis, plus the extremes.
  EXPECT_EQ(blocks.size(), 4u * 4u * 4u + 3u);

  SemanticMap copy;
  for (const std::string& name : map.classNames()) copy.classId(name);
  for (std::uint64_t b : blocks) {
    const std::string bytes = encodeBlock(map, b);
    ASSERT_FALSE(bytes.empty()) << "block " << keyText(b);
    const Status s = decodeBlock(b, bytes, copy);
    ASSERT_TRUE(s.ok()) << "block " << keyText(b) << ": " << s.error().message;
  }
  EXPECT_TRUE(sameMaps(map, copy));

  // Decoding a block into a map that holds it already puts back the same cells.
  for (std::uint64_t b : blocks) ASSERT_TRUE(decodeBlock(b, encodeBlock(map, b), copy).ok());
  EXPECT_TRUE(sameMaps(map, copy));
}

TEST(Blocks, LayoutIsTheDocumentedOne) {
  SemanticMap map;
  const ClassId chair = map.classId("chair");
  map.classId("table");
  const ClassId cup = map.classId("cup");
  const VoxelKey key{-7, 2, -5};  // block (-1, 0, -1), offsets (1, 2, 3)
  map.setProbability(key, chair, 0.5f);
  map.setProbability(key, cup, 0.25f);
  map.setObject(key, 7);
  MapCell c = *map.find(key);
  c.last_observed = 9;
  c.observations = 3;
  map.restoreCell(key, c);
  const std::uint64_t b = blockOf(key);
  EXPECT_EQ(encodeBlock(map, b),
            cellBytes(offsetOf(1, 2, 3), {{chair, 0.5f}, {cup, 0.25f}}, 7, 9, 3, 1));
}

TEST(Blocks, BlocksStoredBeforeEvidenceGetOneForEachOwnedCell) {
  SemanticMap map;
  const ClassId chair = map.classId("chair");
  const ClassId cup = map.classId("cup");
  const std::string old = oldCellBytes(offsetOf(1, 2, 3), {{chair, 0.5f}, {cup, 0.25f}}, 7, 9, 3) +
                          oldCellBytes(offsetOf(0, 0, 0), {{cup, 0.125f}}, 0, 4, 1);
  auto upgraded = blockWithEvidence(old);
  ASSERT_TRUE(upgraded.ok()) << upgraded.error().message;
  EXPECT_EQ(*upgraded, cellBytes(offsetOf(1, 2, 3), {{chair, 0.5f}, {cup, 0.25f}}, 7, 9, 3, 1) +
                           cellBytes(offsetOf(0, 0, 0), {{cup, 0.125f}}, 0, 4, 1, 0));
  ASSERT_TRUE(decodeBlock(blockOf(VoxelKey{0, 0, 0}), *upgraded, map).ok());
  EXPECT_EQ(map.find(VoxelKey{1, 2, 3})->evidence, 1);
  EXPECT_EQ(map.find(VoxelKey{1, 2, 3})->object, 7u);
  EXPECT_EQ(blockWithEvidence("").value(), "");
  // Every truncation, and a stray byte, are refused.
  for (std::size_t n = 1; n < old.size(); ++n) {
    if (n == oldCellBytes(offsetOf(1, 2, 3), {{chair, 0.5f}, {cup, 0.25f}}, 7, 9, 3).size()) {
      continue;  // a whole first cell
    }
    EXPECT_FALSE(blockWithEvidence(old.substr(0, n)).ok()) << n << " bytes";
  }
  EXPECT_FALSE(blockWithEvidence(old + std::string(1, '\0')).ok());
}

TEST(Blocks, SlotsKeepTheirPositions) {
  // A cell whose middle slot fusion emptied: restored, its classes stay in their slots.
  SemanticMap map;
  const ClassId a = map.classId("chair");
  const ClassId b = map.classId("cup");
  MapCell cell;
  cell.classes = {a, kNoClass, b, kNoClass};
  cell.p = {0.5f, 0.0f, 0.25f, 0.0f};
  const VoxelKey key{3, -4, 5};
  map.restoreCell(key, cell);
  SemanticMap copy;
  copy.classId("chair");
  copy.classId("cup");
  ASSERT_TRUE(decodeBlock(blockOf(key), encodeBlock(map, blockOf(key)), copy).ok());
  ASSERT_NE(copy.find(key), nullptr);
  EXPECT_EQ(copy.find(key)->classes, cell.classes);
  EXPECT_EQ(copy.find(key)->p, cell.p);
}

TEST(Blocks, EmptyBlockEncodesToNothing) {
  const SemanticMap map = blockTestMap();
  EXPECT_EQ(encodeBlock(map, blockOf(VoxelKey{100, 100, 100})), "");
  EXPECT_EQ(encodeBlock(map, blockOf(VoxelKey{16, 0, 0})), "");
  EXPECT_EQ(encodeBlock(map, blockOf(VoxelKey{-17, 0, 0})), "");
  EXPECT_EQ(encodeBlock(SemanticMap(), blockOf(VoxelKey{0, 0, 0})), "");
  // And the empty string decodes to nothing.
  SemanticMap copy;
  EXPECT_TRUE(decodeBlock(blockOf(VoxelKey{0, 0, 0}), "", copy).ok());
  EXPECT_EQ(copy.size(), 0u);
}

TEST(Blocks, DecodeRejectsCorruptBytesAndChangesNothing) {
  SemanticMap target;
  const ClassId chair = target.classId("chair");
  const ClassId table = target.classId("table");
  const ClassId cup = target.classId("cup");
  target.setProbability(VoxelKey{1, 2, 3}, table, 0.75f);
  target.setProbability(VoxelKey{-3, 0, 0}, chair, 0.5f);
  target.setObject(VoxelKey{1, 2, 3}, 4);
  const CellMap before = cellsOf(target);
  const std::uint64_t block = blockOf(VoxelKey{0, 0, 0});

  // A sound first cell (over an existing one), so that a decoder that applied cells as it read
  // them would show.
  const std::string good = cellBytes(offsetOf(1, 2, 3), {{chair, 0.5f}, {cup, 0.25f}}, 7, 9, 3, 1);
  {
    SemanticMap probe = target;
    ASSERT_TRUE(decodeBlock(block, good, probe).ok());
    const MapCell* c = probe.find(VoxelKey{1, 2, 3});
    ASSERT_NE(c, nullptr);
    EXPECT_EQ(c->classes[0], chair);
    EXPECT_EQ(c->p[1], 0.25f);
    EXPECT_EQ(c->object, 7u);
  }

  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"offset 512", good + cellBytes(512, {{chair, 0.5f}}, 0, 0, 0)},
      {"offset 65535", good + cellBytes(0xFFFF, {{chair, 0.5f}}, 0, 0, 0)},
      {"5 classes",
       good + cellBytes(offsetOf(0, 0, 0),
                        {{chair, 0.1f}, {table, 0.1f}, {cup, 0.1f}, {chair, 0.1f}, {table, 0.1f}},
                        0, 0, 0)},
      {"class 3 of 3", good + cellBytes(offsetOf(0, 0, 0), {{3, 0.5f}}, 0, 0, 0)},
      {"class kNoClass", good + cellBytes(offsetOf(0, 0, 0), {{kNoClass, 0.5f}}, 0, 0, 0)},
      {"p 1.5", good + cellBytes(offsetOf(0, 0, 0), {{chair, 0.1f}, {cup, 1.5f}}, 0, 0, 0)},
      {"p NaN", good + cellBytes(offsetOf(0, 0, 0), {{chair, nan}}, 0, 0, 0)},
      {"p inf", good + cellBytes(offsetOf(0, 0, 0), {{chair, inf}}, 0, 0, 0)},
      {"p -0.25", good + cellBytes(offsetOf(0, 0, 0), {{chair, -0.25f}}, 0, 0, 0)},
      {"one stray byte", good + std::string(1, '\0')},
      {"evidence 16", good + cellBytes(offsetOf(0, 0, 0), {{chair, 0.5f}}, 7, 0, 0, 16)},
      {"evidence without an owner",
       good + cellBytes(offsetOf(0, 0, 0), {{chair, 0.5f}}, 0, 0, 0, 1)},
  };
  for (const auto& [what, bytes] : bad) {
    const Status s = decodeBlock(block, bytes, target);
    EXPECT_FALSE(s.ok()) << what;
    if (!s.ok()) {
      EXPECT_EQ(s.error().code, ErrorCode::kIo) << what;
    }
    EXPECT_TRUE(sameCells(before, cellsOf(target))) << what;
  }
  // Every truncation of a whole cell, of a lone one and of one after a sound cell.
  for (std::size_t n = 1; n < good.size(); ++n) {
    EXPECT_FALSE(decodeBlock(block, good.substr(0, n), target).ok()) << n << " bytes";
    EXPECT_FALSE(decodeBlock(block, good + good.substr(0, n), target).ok())
        << good.size() + n << " bytes";
  }
  EXPECT_TRUE(sameCells(before, cellsOf(target)));
}

// A session specification as the server reads it: the wire form, then the settings.
Result<SessionSettings> parseSessionSpec(const json& j) {
  proto::SessionSpec spec;
  if (Status st = proto::fromJson(j, spec); !st.ok()) return st.error();
  return settingsOf(spec);
}

// The specification the server answers for these settings.
json toJson(const SessionSettings& s) { return proto::toJson(specOf(s)); }

// ---------------------------------------------------------------------------------------------
// Store

// The store's suite runs on both backends: SQLite in a temporary folder, PostgreSQL in a fresh
// database of the tests' private server (tests/pg/pg_test_server.h).
enum class StoreBackend { kSqlite, kPostgres };

void PrintTo(StoreBackend b, std::ostream* out) {
  *out << (b == StoreBackend::kSqlite ? "SQLite" : "PostgreSQL");
}

std::string backendName(const ::testing::TestParamInfo<StoreBackend>& info) {
  return info.param == StoreBackend::kSqlite ? "SQLite" : "PostgreSQL";
}

class StoreTest : public ::testing::TestWithParam<StoreBackend> {
 protected:
  void SetUp() override {
    dir_ = test::uniqueTempDir("semmap-store-test");
    path_ = (dir_ / "semmap.db").string();
    if (postgres()) SEMMAP_PG_DATABASE_OR_SKIP(uri_, "store");
  }
  void TearDown() override {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }

  bool postgres() const { return GetParam() == StoreBackend::kPostgres; }

  Result<std::unique_ptr<SessionStore>> openBackend(SyncMode sync = SyncMode::kNormal) {
    return postgres() ? openPgStore(uri_) : openSqliteStore(path_, sync);
  }
  std::unique_ptr<SessionStore> open() {
    auto s = openBackend();
    EXPECT_TRUE(s.ok()) << s.error().message;
    return s.ok() ? std::move(*s) : nullptr;
  }

  /// Direct access to the backend's database, for what the store does not expose.
  std::int64_t queryInt(const std::string& sql) const {
    return postgres() ? test::PgServer::queryInt(uri_, sql) : ::queryInt(path_, sql);
  }
  bool execSql(const std::string& sql) const {
    return postgres() ? test::PgServer::exec(uri_, sql).empty() : ::execSql(path_, sql);
  }
  std::int64_t schemaVersion() const {
    return postgres() ? queryInt("SELECT max(version) FROM semmap_schema")
                      : queryInt("PRAGMA user_version");
  }
  int currentVersion() const { return postgres() ? kPgSchemaVersion : kSqliteSchemaVersion; }
  bool hasTable(const std::string& table) const {
    return queryInt(postgres() ? "SELECT count(*) FROM pg_tables WHERE schemaname = 'public' AND "
                                 "tablename = '" +
                                     table + "'"
                               : "SELECT count(*) FROM sqlite_master WHERE type = 'table' AND "
                                 "name = '" +
                                     table + "'") == 1;
  }

  static SessionRow row(const std::string& id, const std::string& name, double created) {
    SessionRow r;
    r.id = id;
    r.name = name;
    r.created_s = created;
    auto settings = parseSessionSpec(json{{"name", name}});
    if (settings.ok()) r.settings = *settings;
    return r;
  }

  static FrameRow frame(std::uint32_t sequence) {
    FrameRow f;
    f.sequence = sequence;
    f.stamp_s = 0.5 * sequence + 1.0 / 3.0;
    f.received_s = 1700000000.0 + sequence;
    f.meta = json{{"stamp", f.stamp_s}}.dump();
    f.result = json{{"sequence", sequence}}.dump();
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = Eigen::Vector3d(0.1 * sequence, -0.2, 0.0);
    f.T_map_base = T;
    return f;
  }

  std::size_t blockRows(const std::string& session) const {
    return static_cast<std::size_t>(
        queryInt("SELECT count(*) FROM blocks WHERE session = '" + session + "'"));
  }

  static std::size_t blocksOf(const SemanticMap& map) {
    std::set<std::uint64_t> blocks;
    map.forEach([&](const VoxelKey& k, const MapCell&) { blocks.insert(blockOf(k)); });
    return blocks.size();
  }

  static std::vector<Eigen::Vector3f> centres(const SemanticMap& map,
                                              const std::vector<VoxelKey>& keys) {
    std::vector<Eigen::Vector3f> out;
    for (const VoxelKey& k : keys) out.push_back(map.centreOf(k));
    return out;
  }

  std::filesystem::path dir_;
  std::string path_;
  std::string uri_;
};

INSTANTIATE_TEST_SUITE_P(Backends, StoreTest,
                         ::testing::Values(StoreBackend::kSqlite, StoreBackend::kPostgres),
                         backendName);

TEST_P(StoreTest, OpenCreatesTheSchema) {
  {
    auto store = open();
    ASSERT_NE(store, nullptr);
    auto check = store->integrityCheck();
    ASSERT_TRUE(check.ok());
    EXPECT_EQ(*check, "ok");
    auto rows = store->sessions();
    ASSERT_TRUE(rows.ok());
    EXPECT_TRUE(rows->empty());
  }
  EXPECT_EQ(schemaVersion(), currentVersion());
  for (const char* table : {"sessions", "static_edges", "grids", "classes", "blocks", "object_rows",
                            "frames", "raw_parts", "regions"}) {
    EXPECT_TRUE(hasTable(table)) << table;
  }
  // Opening again migrates nothing and keeps the version.
  { ASSERT_NE(open(), nullptr); }
  EXPECT_EQ(schemaVersion(), currentVersion());
}

// A database of schema 1 (objects, edges and poses as the API's JSON), written by the service of
// that schema from six frames of the recorded cabinet, opens under today's schema with the same
// sessions, objects, transforms, trajectory and map as that service answered for it.
TEST(StoreMigration, ASchema1DatabaseOpensWithTheSameSessions) {
  const std::filesystem::path fixture = SEMMAP_V1_STORE_DIR;
  const auto dir = test::uniqueTempDir("semmap-v1-store");
  std::filesystem::copy_file(fixture / "semmap.db", dir / "semmap.db");
  auto read = [&](const char* name) {
    std::ifstream in(fixture / name);
    return json::parse(in);
  };
  ASSERT_EQ(queryInt((dir / "semmap.db").string(), "PRAGMA user_version"), 1);
  ServiceOptions options;
  options.data_dir = dir.string();
  auto service = Service::open(options);
  ASSERT_TRUE(service.ok()) << service.error().message;
  EXPECT_EQ(queryInt((dir / "semmap.db").string(), "PRAGMA user_version"), kSqliteSchemaVersion);

  proto::SessionList want;
  ASSERT_TRUE(proto::fromJson(read("sessions.json"), want).ok());
  const proto::SessionList got = (*service)->listSessions();
  ASSERT_EQ(got.sessions.size(), want.sessions.size());
  ASSERT_EQ(got.sessions.size(), 2u);
  for (std::size_t i = 0; i < got.sessions.size(); ++i) {
    const auto& g = got.sessions[i];
    const auto& w = want.sessions[i];
    EXPECT_EQ(g.id, w.id);
    EXPECT_EQ(g.name, w.name);
    EXPECT_EQ(g.created_s, w.created_s);
    EXPECT_EQ(g.frames, w.frames);
    EXPECT_EQ(g.cells, w.cells);
    EXPECT_EQ(g.objects, w.objects);
    EXPECT_EQ(g.last_stamp_s, w.last_stamp_s);
  }
  const std::string id = want.sessions[0].id;
  EXPECT_EQ(want.sessions[0].frames, 6u);

  proto::ObjectList want_objects;
  ASSERT_TRUE(proto::fromJson(read("objects.json"), want_objects).ok());
  auto objects = (*service)->objects(id, {});
  ASSERT_TRUE(objects.ok());
  ASSERT_EQ(objects->objects.size(), want_objects.objects.size());
  ASSERT_FALSE(objects->objects.empty());
  for (std::size_t i = 0; i < objects->objects.size(); ++i) {
    const proto::Object& g = objects->objects[i];
    const proto::Object& w = want_objects.objects[i];
    EXPECT_EQ(g.id, w.id);
    EXPECT_EQ(g.class_name, w.class_name);
    EXPECT_EQ(g.centroid, w.centroid);
    EXPECT_EQ(g.box.min, w.box.min);
    EXPECT_EQ(g.box.max, w.box.max);
    EXPECT_EQ(g.confidence, w.confidence);
    EXPECT_EQ(g.voxels, w.voxels);
    EXPECT_EQ(g.observations, w.observations);
    EXPECT_EQ(g.first_seen_s, w.first_seen_s);
    EXPECT_EQ(g.last_seen_s, w.last_seen_s);
  }

  proto::Transforms want_edges;
  ASSERT_TRUE(proto::fromJson(read("transforms.json"), want_edges).ok());
  auto edges = (*service)->statics(id);
  ASSERT_TRUE(edges.ok());
  ASSERT_EQ(edges->transforms.size(), 1u);
  EXPECT_EQ(edges->transforms[0].parent, want_edges.transforms[0].parent);
  EXPECT_EQ(edges->transforms[0].child, want_edges.transforms[0].child);
  EXPECT_TRUE(
      edges->transforms[0].T_parent_child.isApprox(want_edges.transforms[0].T_parent_child, 1e-12));

  proto::Trajectory want_poses;
  ASSERT_TRUE(proto::fromJson(read("trajectory.json"), want_poses).ok());
  auto poses = (*service)->trajectory(id);
  ASSERT_TRUE(poses.ok());
  ASSERT_EQ(poses->poses.size(), want_poses.poses.size());
  for (std::size_t i = 0; i < poses->poses.size(); ++i) {
    EXPECT_EQ(poses->poses[i].sequence, want_poses.poses[i].sequence);
    EXPECT_EQ(poses->poses[i].stamp_s, want_poses.poses[i].stamp_s);
    EXPECT_TRUE(poses->poses[i].T_map_base.isApprox(want_poses.poses[i].T_map_base, 1e-12));
  }

  auto map = (*service)->exportMap(id, "json", {});
  ASSERT_TRUE(map.ok());
  EXPECT_EQ(json::parse(map->bytes), read("map.json"));
  auto check = (*service)->integrityCheck();
  ASSERT_TRUE(check.ok());
  EXPECT_EQ(*check, "ok");
  service->reset();
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
}

TEST_P(StoreTest, NewerSchemaIsRefused) {
  { ASSERT_NE(open(), nullptr); }
  const int newer = currentVersion() + 1;
  ASSERT_TRUE(execSql(postgres() ? "INSERT INTO semmap_schema(version) VALUES(" +
                                       std::to_string(newer) + ")"
                                 : "PRAGMA user_version = " + std::to_string(newer)));
  auto s = openBackend(SyncMode::kFull);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, ErrorCode::kUnsupported);
  EXPECT_TRUE(contains(s.error().message, "schema version " + std::to_string(newer)))
      << s.error().message;
  EXPECT_TRUE(contains(s.error().message, "newer")) << s.error().message;
  // Nothing was changed by the refusal.
  EXPECT_EQ(schemaVersion(), newer);
}

TEST_P(StoreTest, TakenNameIsAConflict) {
  auto store = open();
  ASSERT_NE(store, nullptr);
  ASSERT_TRUE(store->createSession(row("s1", "alpha", 1.0)).ok());
  const Status again = store->createSession(row("s2", "alpha", 2.0));
  ASSERT_FALSE(again.ok());
  EXPECT_EQ(again.error().code, ErrorCode::kConflict);
  EXPECT_TRUE(contains(again.error().message, "alpha")) << again.error().message;
  ASSERT_TRUE(store->createSession(row("s2", "beta", 2.0)).ok());
  auto rows = store->sessions();
  ASSERT_TRUE(rows.ok());
  ASSERT_EQ(rows->size(), 2u);
  EXPECT_EQ((*rows)[0].name, "alpha");
  EXPECT_EQ((*rows)[1].name, "beta");
}

TEST_P(StoreTest, FramesMapsObjectsAndSessionsPersist) {
  FusionOptions opts;
  opts.voxel_m = 0.05;
  auto store = open();
  ASSERT_NE(store, nullptr);
  SessionRow a = row("a", "alpha", 10.5);
  ASSERT_TRUE(store->createSession(a).ok());

  // Frame 1: a chair cluster across the origin, a table across x = 8, and cells set directly.
  SemanticMap map(opts);
  const std::vector<VoxelKey> cluster = {{-2, -1, 0}, {-1, -1, 0}, {0, -1, 0}, {1, -1, 0},
                                         {-2, 0, 1},  {-1, 0, 1},  {0, 0, 1},  {1, 0, 1}};
  const std::vector<VoxelKey> table = {{7, 7, -9}, {8, 7, -9}, {9, 7, -9}, {8, 8, -8}};
  const VoxelKey lone{40, 40, 40};   // alone in its block
  const VoxelKey shared{-3, -1, 0};  // in a block with chair cells
  const VoxelKey direct{-9, 8, -1};
  const ClassId lamp = map.classId("lamp");
  map.setProbability(lone, lamp, 0.021f);
  map.setProbability(shared, lamp, 0.021f);
  map.setProbability(direct, lamp, 0.6f);
  map.setProbability(direct, map.classId("chair"), 0.3f);
  map.setObject(direct, 5);
  FrameUpdate f1;
  f1.sequence = 1;
  f1.stamp = 0.5;
  f1.detections = {{"chair", 0.9f, centres(map, cluster)}, {"table", 0.8f, centres(map, table)}};
  ASSERT_TRUE(map.integrate(f1).ok());
  ASSERT_EQ(map.size(), cluster.size() + table.size() + 3);
  for (const VoxelKey& k : cluster) map.setObject(k, 1);
  for (const VoxelKey& k : table) map.setObject(k, 2);

  std::vector<SemanticObject> objects = {makeObject(1, "chair", -0.05f),
                                         makeObject(2, "table", 0.4f)};
  FrameRow r1 = frame(1);
  r1.raw_parts = {{"cloud", std::string("\0\1\2binary", 9)}, {"mask", "m"}};
  ASSERT_TRUE(store->commitFrame("a", r1, map, map.takeTouched(), objects, 3).ok());
  EXPECT_EQ(blockRows("a"), blocksOf(map));
  {
    SemanticMap loaded(opts);
    ASSERT_TRUE(store->loadMap("a", loaded).ok());
    EXPECT_TRUE(sameMaps(map, loaded));
    // Loading is no change: the next commit writes only what a frame changes.
    const SemanticMap::Touched t = loaded.takeTouched();
    EXPECT_FALSE(t.all);
    EXPECT_TRUE(t.keys.empty());
    auto stored = store->objects("a");
    ASSERT_TRUE(stored.ok()) << stored.error().message;
    EXPECT_TRUE(sameObjects(objects, *stored));
  }

  // Frame 2: a weak cup observation prunes the lone and the shared lamp cells, the chair
  // cluster's (0, -1, 0) gets stronger, and a new class appears in a new block.
  FrameUpdate f2;
  f2.sequence = 2;
  f2.stamp = 1.0;
  f2.detections = {{"cup", 0.1f, centres(map, {lone, shared})},
                   {"chair", 0.9f, centres(map, {VoxelKey{0, -1, 0}})}};
  ASSERT_TRUE(map.integrate(f2).ok());
  ASSERT_EQ(map.find(lone), nullptr);
  ASSERT_EQ(map.find(shared), nullptr);
  const VoxelKey sofa_key{100, -100, 3};
  map.setProbability(sofa_key, map.classId("sofa"), 0.9f);
  map.setObject(VoxelKey{-2, 0, 1}, 3);
  const SemanticMap::Touched t2 = map.takeTouched();
  ASSERT_FALSE(t2.all);
  std::set<std::uint64_t> touched(t2.keys.begin(), t2.keys.end());
  EXPECT_TRUE(touched.count(packVoxelKey(lone)));
  EXPECT_TRUE(touched.count(packVoxelKey(shared)));
  EXPECT_LT(touched.size(), map.size());
  objects = {makeObject(1, "chair", -0.1f), makeObject(3, "chair", 0.2f)};
  FrameRow r2 = frame(2);
  ASSERT_TRUE(store->commitFrame("a", r2, map, t2, objects, 4).ok());
  EXPECT_EQ(blockRows("a"), blocksOf(map));  // the lone cell's block is gone
  {
    SemanticMap loaded(opts);
    ASSERT_TRUE(store->loadMap("a", loaded).ok());
    EXPECT_TRUE(sameMaps(map, loaded));
    EXPECT_EQ(loaded.find(lone), nullptr);
    EXPECT_EQ(loaded.find(shared), nullptr);
    auto stored = store->objects("a");
    ASSERT_TRUE(stored.ok());
    EXPECT_TRUE(sameObjects(objects, *stored));
  }

  // Reopening keeps everything.
  store.reset();
  store = open();
  ASSERT_NE(store, nullptr);
  {
    auto rows = store->sessions();
    ASSERT_TRUE(rows.ok());
    ASSERT_EQ(rows->size(), 1u);
    const SessionRow& got = (*rows)[0];
    EXPECT_EQ(got.id, "a");
    EXPECT_EQ(got.name, "alpha");
    EXPECT_EQ(got.created_s, 10.5);
    EXPECT_EQ(settingRows(got.settings), settingRows(a.settings));
    EXPECT_EQ(got.frames, 2u);
    EXPECT_EQ(got.next_object_id, 4u);
    ASSERT_TRUE(got.T_map_base.has_value());
    EXPECT_TRUE(got.T_map_base->matrix() == r2.T_map_base.matrix());
    SemanticMap loaded(opts);
    ASSERT_TRUE(store->loadMap("a", loaded).ok());
    EXPECT_TRUE(sameMaps(map, loaded));
    auto stored = store->objects("a");
    ASSERT_TRUE(stored.ok());
    EXPECT_TRUE(sameObjects(objects, *stored));
    auto raw = store->rawParts("a", 1);
    ASSERT_TRUE(raw.ok());
    EXPECT_EQ(*raw, r1.raw_parts);  // already in name order
  }

  // Frames 3 to 7 change nothing in the map; then the log pages.
  for (std::uint32_t s = 3; s <= 7; ++s) {
    ASSERT_TRUE(store->commitFrame("a", frame(s), map, map.takeTouched(), objects, 4).ok());
  }
  {
    auto all = store->frames("a", 0, 100);
    ASSERT_TRUE(all.ok());
    ASSERT_EQ(all->size(), 7u);
    const FrameRow want = frame(1);
    EXPECT_EQ((*all)[0].stamp_s, want.stamp_s);
    EXPECT_EQ((*all)[0].received_s, want.received_s);
    EXPECT_EQ((*all)[0].meta, want.meta);
    EXPECT_EQ((*all)[0].result, want.result);
    EXPECT_TRUE((*all)[0].T_map_base.matrix() == want.T_map_base.matrix());
    EXPECT_TRUE((*all)[0].has_raw);
    for (std::size_t i = 1; i < all->size(); ++i) EXPECT_FALSE((*all)[i].has_raw) << i;

    std::vector<std::uint32_t> seen;
    std::uint32_t after = 0;
    std::vector<std::size_t> pages;
    for (int guard = 0; guard < 10; ++guard) {
      auto page = store->frames("a", after, 3);
      ASSERT_TRUE(page.ok());
      if (page->empty()) break;
      pages.push_back(page->size());
      for (const auto& e : *page) seen.push_back(e.sequence);
      after = page->back().sequence;
    }
    EXPECT_EQ(pages, (std::vector<std::size_t>{3, 3, 1}));
    EXPECT_EQ(seen, (std::vector<std::uint32_t>{1, 2, 3, 4, 5, 6, 7}));
    auto none = store->frames("a", 7, 3);
    ASSERT_TRUE(none.ok());
    EXPECT_TRUE(none->empty());
    auto zero = store->frames("a", 0, 0);
    ASSERT_TRUE(zero.ok());
    EXPECT_TRUE(zero->empty());
    auto traj = store->trajectory("a");
    ASSERT_TRUE(traj.ok());
    ASSERT_EQ(traj->size(), 7u);
    EXPECT_TRUE((*traj)[6].T_map_base.matrix() == frame(7).T_map_base.matrix());
  }

  // replaceMap: other classes in another order, other cells and objects.
  SemanticMap other(opts);
  const ClassId vase = other.classId("vase");
  const ClassId chair2 = other.classId("chair");
  other.setProbability(VoxelKey{-1, -1, -1}, vase, 0.7f);
  other.setProbability(VoxelKey{500, 0, -500}, chair2, 0.4f);
  other.setProbability(VoxelKey{500, 0, -500}, vase, 0.2f);
  other.setObject(VoxelKey{500, 0, -500}, 9);
  const std::vector<SemanticObject> imported = {makeObject(9, "chair", 25.0f)};
  ASSERT_TRUE(store->replaceMap("a", other, imported, 10).ok());
  EXPECT_EQ(blockRows("a"), blocksOf(other));
  {
    SemanticMap loaded(opts);
    ASSERT_TRUE(store->loadMap("a", loaded).ok());
    EXPECT_TRUE(sameMaps(other, loaded));
    auto stored = store->objects("a");
    ASSERT_TRUE(stored.ok());
    EXPECT_TRUE(sameObjects(imported, *stored));
    auto rows = store->sessions();
    ASSERT_TRUE(rows.ok());
    EXPECT_EQ((*rows)[0].next_object_id, 10u);
    EXPECT_EQ((*rows)[0].frames, 7u);  // the frame log stays
  }
  // A frame after the import adds to the imported classes.
  other.takeTouched();
  other.setProbability(VoxelKey{0, 0, 0}, other.classId("bottle"), 0.8f);
  ASSERT_TRUE(store->commitFrame("a", frame(8), other, other.takeTouched(), imported, 10).ok());
  {
    SemanticMap loaded(opts);
    const Status s = store->loadMap("a", loaded);
    ASSERT_TRUE(s.ok()) << s.error().message;
    EXPECT_TRUE(sameMaps(other, loaded));
  }

  auto check = store->integrityCheck();
  ASSERT_TRUE(check.ok());
  EXPECT_EQ(*check, "ok");
}

TEST_P(StoreTest, DeleteSessionRemovesItsRowsOnly) {
  auto store = open();
  ASSERT_NE(store, nullptr);
  ASSERT_TRUE(store->createSession(row("a", "alpha", 1.0)).ok());
  ASSERT_TRUE(store->createSession(row("b", "beta", 2.0)).ok());
  for (const std::string id : {"a", "b"}) {
    SemanticMap map;
    map.setProbability(VoxelKey{-1, 2, -3}, map.classId("chair"), 0.5f);
    map.setProbability(VoxelKey{9, 2, -3}, map.classId("table"), 0.5f);
    FrameRow r = frame(1);
    r.raw_parts = {{"depth", "bytes"}};
    ASSERT_TRUE(
        store->commitFrame(id, r, map, map.takeTouched(), {makeObject(1, "chair", 0.0f)}, 2).ok());
    ASSERT_TRUE(store->commitFrame(id, frame(2), map, map.takeTouched(), {}, 2).ok());
    FrameEdge e;
    e.parent = "base_link";
    e.child = "camera_optical_frame";
    e.T_parent_child.translation() = Eigen::Vector3d(0.1, 0.0, 1.2);
    ASSERT_TRUE(store->putStatics(id, {e}).ok());
    ASSERT_TRUE(store->putGrid(id, {"image: grid.pgm\n", "P5 1 1 255\n\x01"}).ok());
  }
  ASSERT_TRUE(store->deleteSession("a").ok());

  auto rows = store->sessions();
  ASSERT_TRUE(rows.ok());
  ASSERT_EQ(rows->size(), 1u);
  EXPECT_EQ((*rows)[0].id, "b");
  auto frames = store->frames("a", 0, 100);
  ASSERT_TRUE(frames.ok());
  EXPECT_TRUE(frames->empty());
  auto objects = store->objects("a");
  ASSERT_TRUE(objects.ok());
  EXPECT_TRUE(objects->empty());
  auto raw = store->rawParts("a", 1);
  ASSERT_TRUE(raw.ok());
  EXPECT_TRUE(raw->empty());
  auto statics = store->statics("a");
  ASSERT_TRUE(statics.ok());
  EXPECT_TRUE(statics->empty());
  auto grid = store->grid("a");
  ASSERT_TRUE(grid.ok());
  EXPECT_FALSE(grid->has_value());
  SemanticMap empty;
  ASSERT_TRUE(store->loadMap("a", empty).ok());
  EXPECT_EQ(empty.size(), 0u);
  EXPECT_TRUE(empty.classNames().empty());
  for (const char* table :
       {"static_edges", "grids", "classes", "blocks", "object_rows", "frames", "raw_parts"}) {
    EXPECT_EQ(queryInt(std::string("SELECT count(*) FROM ") + table + " WHERE session = 'a'"), 0)
        << table;
  }

  // The other session is whole.
  auto b_frames = store->frames("b", 0, 100);
  ASSERT_TRUE(b_frames.ok());
  EXPECT_EQ(b_frames->size(), 2u);
  SemanticMap b_map;
  ASSERT_TRUE(store->loadMap("b", b_map).ok());
  EXPECT_EQ(b_map.size(), 2u);
  auto b_statics = store->statics("b");
  ASSERT_TRUE(b_statics.ok());
  ASSERT_EQ(b_statics->size(), 1u);
  EXPECT_EQ((*b_statics)[0].T_parent_child.translation(), Eigen::Vector3d(0.1, 0.0, 1.2));
  auto b_grid = store->grid("b");
  ASSERT_TRUE(b_grid.ok());
  ASSERT_TRUE(b_grid->has_value());
  EXPECT_EQ((*b_grid)->image, "P5 1 1 255\n\x01");

  ASSERT_TRUE(store->deleteSession("b").ok());
  rows = store->sessions();
  ASSERT_TRUE(rows.ok());
  EXPECT_TRUE(rows->empty());
  EXPECT_TRUE(store->frames("b", 0, 100)->empty());
  auto check = store->integrityCheck();
  ASSERT_TRUE(check.ok());
  EXPECT_EQ(*check, "ok");
}

// store.h: a frame writes "the classes the map gained", not the whole class table each time.
TEST_P(StoreTest, CommitFrameWritesOnlyTheClassesGained) {
  auto store = open();
  ASSERT_NE(store, nullptr);
  ASSERT_TRUE(store->createSession(row("a", "alpha", 1.0)).ok());
  // Counts every row written to the class table.
  ASSERT_TRUE(execSql(
      postgres() ? "CREATE TABLE class_writes(name TEXT);"
                   "CREATE FUNCTION count_class_write() RETURNS trigger LANGUAGE plpgsql AS "
                   "$$BEGIN INSERT INTO class_writes VALUES(NEW.name); RETURN NEW; END$$;"
                   "CREATE TRIGGER count_class_writes AFTER INSERT OR UPDATE ON classes "
                   "FOR EACH ROW EXECUTE FUNCTION count_class_write();"
                 : "CREATE TABLE class_writes(name TEXT);"
                   "CREATE TRIGGER count_class_writes AFTER INSERT ON classes "
                   "BEGIN INSERT INTO class_writes VALUES(NEW.name); END;"));
  SemanticMap map;
  for (const char* c : {"chair", "table", "cup"}) {
    map.setProbability(VoxelKey{0, 0, 0}, map.classId(c), 0.3f);
  }
  ASSERT_TRUE(store->commitFrame("a", frame(1), map, map.takeTouched(), {}, 1).ok());
  EXPECT_EQ(queryInt("SELECT count(*) FROM class_writes"), 3);
  // No new class: nothing to write.
  map.setProbability(VoxelKey{1, 0, 0}, map.findClass("cup"), 0.4f);
  ASSERT_TRUE(store->commitFrame("a", frame(2), map, map.takeTouched(), {}, 1).ok());
  EXPECT_EQ(queryInt("SELECT count(*) FROM class_writes"), 3);
  // One new class: one row.
  map.setProbability(VoxelKey{2, 0, 0}, map.classId("lamp"), 0.4f);
  ASSERT_TRUE(store->commitFrame("a", frame(3), map, map.takeTouched(), {}, 1).ok());
  EXPECT_EQ(queryInt("SELECT count(*) FROM class_writes"), 4);
  SemanticMap loaded;
  ASSERT_TRUE(store->loadMap("a", loaded).ok());
  EXPECT_TRUE(sameMaps(map, loaded));
}

// ---------------------------------------------------------------------------------------------
// Wire

json customSpec() {
  return {{"name", "lab 3"},
          {"voxel_m", 0.1},
          {"segmentation",
           {{"method", "erosion"},
            {"voxel_m", 0.03},
            {"erosion_kernel_px", 7},
            {"floor", "ransac"},
            {"floor_distance_m", 0.01},
            {"contact_voxels", 4},
            {"min_points_per_voxel", 2},
            {"seed", "centre_pixel"}}},
          {"fusion",
           {{"k", 0.7},
            {"samples", 25},
            {"min_probability", 0.2},
            {"core_probability", 0.4},
            {"prune_below", 0.05},
            {"surface_band_m", 0.04},
            {"max_view_depth_m", 5.0},
            {"decay", false},
            {"min_object_voxels", 5},
            {"noise_model", "diagonal"},
            {"noise_at", "odom"},
            {"seed", std::numeric_limits<std::uint64_t>::max()}}},
          {"frames",
           {{"map", "world"},
            {"odom", "odom_combined"},
            {"base_footprint", "base_fp"},
            {"base_link", "base_link_2"},
            {"sensor", "head_camera"}}},
          {"classes", {{"chair", "#ff0000"}, {"potted plant", "#00ff80"}}},
          {"navigation", {{"robot_radius_m", 0.3}, {"standoff_m", 0.8}, {"unknown_is_free", true}}},
          {"keep_raw_frames", true},
          {"segmenter_2d", "yolo"}};
}

TEST(Wire, SessionSpecRoundTrips) {
  const json custom = customSpec();
  auto spec = parseSessionSpec(custom);
  ASSERT_TRUE(spec.ok()) << spec.error().message;
  const json written = toJson(*spec);
  EXPECT_EQ(written, custom) << written.dump(1);

  // Every value differs from its default, so that each one is known to be read and written.
  auto defaults = parseSessionSpec(json{{"name", "x"}});
  ASSERT_TRUE(defaults.ok());
  const json d = toJson(*defaults);
  ASSERT_EQ(d.size(), custom.size());
  for (auto it = d.begin(); it != d.end(); ++it) {
    ASSERT_TRUE(custom.contains(it.key())) << it.key();
    if (it->is_object() && !it->empty()) {
      ASSERT_EQ(it->size(), custom[it.key()].size()) << it.key();
      for (auto leaf = it->begin(); leaf != it->end(); ++leaf) {
        EXPECT_NE(*leaf, custom[it.key()][leaf.key()]) << it.key() << "." << leaf.key();
      }
    } else {
      EXPECT_NE(*it, custom[it.key()]) << it.key();
    }
  }

  // And what was written parses back to the same specification.
  auto again = parseSessionSpec(written);
  ASSERT_TRUE(again.ok()) << again.error().message;
  EXPECT_EQ(toJson(*again), written);
  EXPECT_EQ(again->name, "lab 3");
  EXPECT_EQ(again->config.fusion.k, 0.7);
  EXPECT_EQ(again->config.samples, 25);
  EXPECT_EQ(again->config.seed, std::numeric_limits<std::uint64_t>::max());
  EXPECT_EQ(again->config.noise_at, NoiseAt::kOdomFrame);
  EXPECT_EQ(again->config.frames.sensor, "head_camera");
  EXPECT_TRUE(again->nav.unknown_is_free);
  EXPECT_TRUE(again->keep_raw_frames);
  EXPECT_EQ(again->segmenter_2d, "yolo");
  ASSERT_EQ(again->colours.size(), 2u);
  // The defaults also round-trip.
  auto def_again = parseSessionSpec(d);
  ASSERT_TRUE(def_again.ok()) << def_again.error().message;
  EXPECT_EQ(toJson(*def_again), d);
}

TEST(Wire, SessionSpecRejectsUnknownKeysAtEveryLevel) {
  struct Case {
    json spec;
    std::string key;
  };
  const std::vector<Case> cases = {
      {{{"name", "a"}, {"colour_scheme", 1}}, "colour_scheme"},
      {{{"name", "a"}, {"segmentation", {{"erosion_px", 9}}}}, "erosion_px"},
      {{{"name", "a"}, {"fusion", {{"K", 0.5}}}}, "K"},
      {{{"name", "a"}, {"frames", {{"camera", "cam"}}}}, "camera"},
      {{{"name", "a"}, {"navigation", {{"radius_m", 0.2}}}}, "radius_m"},
  };
  for (const Case& c : cases) {
    auto s = parseSessionSpec(c.spec);
    ASSERT_FALSE(s.ok()) << c.spec.dump();
    EXPECT_EQ(s.error().code, ErrorCode::kInvalidArgument) << c.spec.dump();
    EXPECT_TRUE(contains(s.error().message, "\"" + c.key + "\"")) << s.error().message;
  }
}

TEST(Wire, SessionSpecRejectsBadValues) {
  struct Case {
    json spec;
    std::string mentions;
  };
  const std::vector<Case> cases = {
      {{{"name", ""}}, "name"},
      {json::object(), "name"},
      {{{"name", 7}}, "name"},
      {{{"name", "a"}, {"fusion", {{"k", 1}}}}, "k"},
      {{{"name", "a"}, {"fusion", {{"samples", 0}}}}, "samples"},
      {{{"name", "a"}, {"fusion", {{"samples", 2.5}}}}, "samples"},
      {{{"name", "a"}, {"segmentation", {{"floor", "sky"}}}}, "floor"},
      {{{"name", "a"}, {"classes", {{"chair", "#zzz"}}}}, "chair"},
      {{{"name", "a"}, {"classes", {{"chair", "#zzzzzz"}}}}, "chair"},
      {{{"name", "a"}, {"navigation", {{"standoff_m", 0}}}}, "standoff"},
      {{{"name", "a"}, {"frames", {{"map", "odom"}}}}, "map"},
      {{{"name", "a"}, {"keep_raw_frames", "yes"}}, "keep_raw_frames"},
  };
  for (const Case& c : cases) {
    auto s = parseSessionSpec(c.spec);
    ASSERT_FALSE(s.ok()) << c.spec.dump();
    EXPECT_TRUE(contains(s.error().message, c.mentions))
        << c.spec.dump() << ": " << s.error().message;
  }
}

TEST(Wire, ParseTransform) {
  const double h = std::sqrt(0.5);
  auto T = parseTransform(json{{"translation", {1, -2, 0.5}}, {"rotation", {0, 0, h, h}}}, "t");
  ASSERT_TRUE(T.ok()) << T.error().message;
  EXPECT_EQ(T->translation(), Eigen::Vector3d(1, -2, 0.5));
  EXPECT_LT((T->linear() * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(), 1e-12);
  // Within 1e-3 of unit norm: normalized, so that the rotation is exactly orthonormal.
  auto near =
      parseTransform(json{{"translation", {0, 0, 0}}, {"rotation", {0, 0, 0, 1.0005}}}, "t");
  ASSERT_TRUE(near.ok()) << near.error().message;
  EXPECT_LT((near->linear() * near->linear().transpose() - Eigen::Matrix3d::Identity()).norm(),
            1e-12);

  const std::vector<std::pair<json, std::string>> bad = {
      {{{"translation", {0, 0, 0}}, {"rotation", {0, 0, 0, 2}}}, "unit quaternion"},
      {{{"translation", {0, 0, 0}}, {"rotation", {0, 0, 0, 0}}}, "unit quaternion"},
      {{{"rotation", {0, 0, 0, 1}}}, "translation"},
      {{{"translation", {0, 0, 0}}, {"rotation", {0, 0, 1}}}, "rotation"},
      {{{"translation", {0, 0}}, {"rotation", {0, 0, 0, 1}}}, "translation"},
      {{{"translation", {0, "0", 0}}, {"rotation", {0, 0, 0, 1}}}, "translation"},
      {{{"translation", {0, 0, 0}}, {"rotation", {0, 0, 0, "1"}}}, "rotation"},
      {json::array({1, 2, 3}), "translation"},
  };
  for (const auto& [j, mentions] : bad) {
    auto r = parseTransform(j, "edge");
    ASSERT_FALSE(r.ok()) << j.dump();
    EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
    EXPECT_TRUE(contains(r.error().message, mentions)) << j.dump() << ": " << r.error().message;
    EXPECT_TRUE(contains(r.error().message, "edge")) << r.error().message;
  }
}

TEST_P(StoreTest, PosesRoundTripBitExactly) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(1.2345678901234567, Eigen::Vector3d(1, 2, 3).normalized())
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(0.1, -1.0 / 3.0, 1e-300);
  auto store = open();
  ASSERT_NE(store, nullptr);
  ASSERT_TRUE(store->createSession(row("a", "alpha", 1.0)).ok());
  SemanticMap map;
  FrameRow f = frame(1);
  f.T_map_base = T;
  ASSERT_TRUE(store->commitFrame("a", f, map, map.takeTouched(), {}, 1).ok());
  FrameEdge e{"base_link", "camera_optical_frame", T, true};
  ASSERT_TRUE(store->putStatics("a", {e}).ok());
  store.reset();
  store = open();
  ASSERT_NE(store, nullptr);
  auto same = [&](const Eigen::Isometry3d& back) {
    return std::memcmp(T.matrix().data(), back.matrix().data(), sizeof(double) * 16) == 0;
  };
  auto rows = store->sessions();
  ASSERT_TRUE(rows.ok());
  ASSERT_TRUE(rows->at(0).T_map_base.has_value());
  EXPECT_TRUE(same(*rows->at(0).T_map_base));
  auto log = store->frames("a", 0, 10);
  ASSERT_TRUE(log.ok());
  EXPECT_TRUE(same(log->at(0).T_map_base));
  auto traj = store->trajectory("a");
  ASSERT_TRUE(traj.ok());
  EXPECT_TRUE(same(traj->at(0).T_map_base));
  auto edges = store->statics("a");
  ASSERT_TRUE(edges.ok());
  ASSERT_EQ(edges->size(), 1u);
  EXPECT_TRUE(same(edges->at(0).T_parent_child));
  EXPECT_EQ(edges->at(0).parent, "base_link");
}

// Regions come back as put, bit for bit and in order, across a reopen; a put replaces them all,
// an empty one removes them, and deleting the session deletes its regions only.
TEST_P(StoreTest, RegionsRoundTripReplaceAndDelete) {
  const semmap::Region kitchen{
      "kitchen", {{-2.0, 0.2}, {0.0, 0.2}, {0.0, 1.0 / 3.0}, {-2.0, 2.6}}, 0.0, 2.5};
  const semmap::Region hall{
      "living room", {{0.0, 0.2}, {2.0, 0.2}, {2.0, 2.6}}, std::nullopt, std::nullopt};
  const semmap::Region floor_only{
      "hall", {{5.0, 5.0}, {6.0, 5.0}, {6.0, 6.0}}, -0.25, std::nullopt};
  auto store = open();
  ASSERT_NE(store, nullptr);
  ASSERT_TRUE(store->createSession(row("a", "alpha", 1.0)).ok());
  ASSERT_TRUE(store->createSession(row("b", "beta", 2.0)).ok());
  auto none = store->regions("a");
  ASSERT_TRUE(none.ok());
  EXPECT_TRUE(none->empty());
  ASSERT_TRUE(store->putRegions("a", {kitchen, hall}).ok());
  ASSERT_TRUE(store->putRegions("b", {floor_only}).ok());
  store.reset();
  store = open();
  ASSERT_NE(store, nullptr);
  auto back = store->regions("a");
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(*back, (std::vector<semmap::Region>{kitchen, hall}));
  ASSERT_TRUE(store->putRegions("a", {hall}).ok());
  back = store->regions("a");
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(*back, (std::vector<semmap::Region>{hall}));
  ASSERT_TRUE(store->putRegions("a", {}).ok());
  back = store->regions("a");
  ASSERT_TRUE(back.ok());
  EXPECT_TRUE(back->empty());
  ASSERT_TRUE(store->putRegions("a", {kitchen}).ok());
  ASSERT_TRUE(store->deleteSession("a").ok());
  EXPECT_EQ(queryInt("SELECT count(*) FROM regions WHERE session = 'a'"), 0);
  back = store->regions("b");
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(*back, (std::vector<semmap::Region>{floor_only}));
}

// A database of the schema before setting rows and regions (what the previous release wrote:
// the specification as its JSON in sessions.spec) migrates to today's: the settings come back
// as they were, the column and the JSON are gone, and regions can be stored.
TEST_P(StoreTest, TheSchemaBeforeSettingRowsMigrates) {
  auto custom = parseSessionSpec(customSpec());
  ASSERT_TRUE(custom.ok()) << custom.error().message;
  {
    auto store = open();
    ASSERT_NE(store, nullptr);
    SessionRow r = row("a", "lab 3", 1.0);
    r.settings = *custom;
    ASSERT_TRUE(store->createSession(r).ok());
    ASSERT_TRUE(store->commitFrame("a", frame(1), SemanticMap(), {}, {}, 1).ok());
  }
  // Back to the earlier schema, with the specification as that release wrote it.
  // PostgreSQL's version 1, SQLite's 2 (PostgreSQL's later tables, the replicas', go too).
  const int before = postgres() ? 1 : 2;
  const std::string spec = toJson(*custom).dump();
  std::vector<std::string> downgrade = {
      "DROP TABLE regions", "DROP TABLE session_settings",
      "ALTER TABLE sessions ADD COLUMN spec TEXT NOT NULL DEFAULT ''",
      "UPDATE sessions SET spec = '" + spec + "'",
      postgres() ? "DELETE FROM semmap_schema WHERE version > " + std::to_string(before)
                 : "PRAGMA user_version = " + std::to_string(before)};
  if (postgres()) {
    downgrade.insert(downgrade.begin(), {"DROP TABLE session_leases", "DROP TABLE replicas"});
  }
  for (const std::string& sql : downgrade) {
    ASSERT_TRUE(execSql(sql)) << sql;
  }
  ASSERT_FALSE(hasTable("regions"));
  auto store = open();
  ASSERT_NE(store, nullptr);
  EXPECT_EQ(schemaVersion(), currentVersion());
  EXPECT_TRUE(hasTable("regions"));
  EXPECT_TRUE(hasTable("session_settings"));
  auto rows = store->sessions();
  ASSERT_TRUE(rows.ok()) << rows.error().message;
  ASSERT_EQ(rows->size(), 1u);
  EXPECT_EQ(rows->at(0).frames, 1u);
  EXPECT_EQ(toJson(rows->at(0).settings), toJson(*custom));
  EXPECT_EQ(queryInt(postgres() ? "SELECT count(*) FROM information_schema.columns WHERE "
                                  "table_name = 'sessions' AND column_name = 'spec'"
                                : "SELECT count(*) FROM pragma_table_info('sessions') WHERE "
                                  "name = 'spec'"),
            0);
  ASSERT_TRUE(
      store->putRegions("a", {semmap::Region{"kitchen", {{0, 0}, {1, 0}, {0, 1}}, {}, {}}}).ok());
  auto back = store->regions("a");
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(back->size(), 1u);
}

// A database of the schema before instances (blocks without the owner's evidence) migrates to
// today's: every block is rewritten, each owned cell with an evidence of 1, and the map reads back
// as it was otherwise.
TEST_P(StoreTest, BlocksStoredBeforeInstancesMigrate) {
  FusionOptions opts;
  SemanticMap map(opts);
  const ClassId chair = map.classId("chair");
  const ClassId cup = map.classId("cup");
  map.setProbability(VoxelKey{1, 2, 3}, chair, 0.5f);
  map.setProbability(VoxelKey{0, 0, 0}, cup, 0.25f);
  map.setProbability(VoxelKey{9, 0, 0}, chair, 0.75f);
  map.setObject(VoxelKey{1, 2, 3}, 7);
  map.setObject(VoxelKey{9, 0, 0}, 7);
  {
    auto store = open();
    ASSERT_NE(store, nullptr);
    ASSERT_TRUE(store->createSession(row("a", "lab 3", 1.0)).ok());
    ASSERT_TRUE(store->commitFrame("a", frame(1), map, map.takeTouched(), {}, 8).ok());
  }
  // The blocks as the release before instances wrote them.
  const std::string first = oldCellBytes(offsetOf(0, 0, 0), {{cup, 0.25f}}, 0, 0, 0) +
                            oldCellBytes(offsetOf(1, 2, 3), {{chair, 0.5f}}, 7, 0, 0);
  const std::string second = oldCellBytes(offsetOf(1, 0, 0), {{chair, 0.75f}}, 7, 0, 0);
  auto hex = [](const std::string& bytes) {
    static const char* digits = "0123456789abcdef";
    std::string out;
    for (unsigned char c : bytes) {
      out += digits[c >> 4];
      out += digits[c & 15];
    }
    return out;
  };
  auto literal = [&](const std::string& bytes) {
    return postgres() ? "decode('" + hex(bytes) + "', 'hex')" : "X'" + hex(bytes) + "'";
  };
  const int before = currentVersion() - 1;
  for (const std::string& sql :
       {"UPDATE blocks SET cells = " + literal(first) + " WHERE session = 'a' AND block = " +
            std::to_string(static_cast<std::int64_t>(blockOf(VoxelKey{0, 0, 0}))),
        "UPDATE blocks SET cells = " + literal(second) + " WHERE session = 'a' AND block = " +
            std::to_string(static_cast<std::int64_t>(blockOf(VoxelKey{9, 0, 0}))),
        postgres() ? "DELETE FROM semmap_schema WHERE version > " + std::to_string(before)
                   : "PRAGMA user_version = " + std::to_string(before)}) {
    ASSERT_TRUE(execSql(sql)) << sql;
  }
  {
    // Read by today's code before migrating, the old blocks are corrupt.
    SemanticMap probe(opts);
    probe.classId("chair");
    probe.classId("cup");
    EXPECT_FALSE(decodeBlock(blockOf(VoxelKey{0, 0, 0}), first, probe).ok());
  }
  auto store = open();
  ASSERT_NE(store, nullptr);
  EXPECT_EQ(schemaVersion(), currentVersion());
  SemanticMap loaded(opts);
  ASSERT_TRUE(store->loadMap("a", loaded).ok());
  EXPECT_TRUE(sameMaps(map, loaded));
  EXPECT_EQ(loaded.find(VoxelKey{1, 2, 3})->evidence, 1);
  EXPECT_EQ(loaded.find(VoxelKey{9, 0, 0})->evidence, 1);
  EXPECT_EQ(loaded.find(VoxelKey{0, 0, 0})->evidence, 0);
}

// The store's setting rows: every setting written and read back, each in a key of its own, and
// a row that does not read is a corrupt store naming its key.
TEST(SettingRows, EverySettingRoundTripsAndBadRowsAreRefused) {
  auto custom = parseSessionSpec(customSpec());
  ASSERT_TRUE(custom.ok()) << custom.error().message;
  auto defaults = parseSessionSpec(json{{"name", "x"}});
  ASSERT_TRUE(defaults.ok());
  const SettingRows rows = settingRows(*custom);
  auto back = settingsOfRows("lab 3", rows);
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(toJson(*back), toJson(*custom));
  EXPECT_EQ(back->config.seed, std::numeric_limits<std::uint64_t>::max());
  EXPECT_EQ(back->config.fusion.k, 0.7);
  // Every row differs from the defaults' row of the same key: each setting has its own key.
  const SettingRows plain = settingRows(*defaults);
  std::map<std::string, std::string> plain_by_key(plain.begin(), plain.end());
  std::size_t compared = 0;
  for (const auto& [key, value] : rows) {
    if (key.rfind("classes.", 0) == 0) continue;
    ASSERT_TRUE(plain_by_key.count(key)) << key;
    EXPECT_NE(value, plain_by_key[key]) << key;
    ++compared;
  }
  EXPECT_EQ(compared, 31u);
  EXPECT_EQ(rows.back(), (std::pair<std::string, std::string>("classes.potted plant", "#00ff80")));
  // Missing rows keep the defaults.
  auto none = settingsOfRows("x", {});
  ASSERT_TRUE(none.ok());
  EXPECT_EQ(toJson(*none), toJson(*defaults));
  // Rows that do not read.
  for (const auto& [key, value] :
       std::vector<std::pair<std::string, std::string>>{{"fusion.kk", "0.5"},
                                                        {"fusion.k", "abc"},
                                                        {"fusion.k", "nan"},
                                                        {"fusion.k", ""},
                                                        {"fusion.samples", "2.5"},
                                                        {"fusion.samples", "99999999999"},
                                                        {"fusion.seed", "-1"},
                                                        {"fusion.decay", "yes"},
                                                        {"segmentation.floor", "lava"},
                                                        {"fusion.noise_at", "map"},
                                                        {"classes.chair", "red"},
                                                        {"classes.", "#ff0000"}}) {
    auto bad = settingsOfRows("x", {{key, value}});
    ASSERT_FALSE(bad.ok()) << key << " = " << value;
    EXPECT_EQ(bad.error().code, ErrorCode::kIo);
    EXPECT_NE(bad.error().message.find(key), std::string::npos) << bad.error().message;
  }
  // The migrations' reading of the earlier JSON gives the same rows.
  auto migrated = settingRowsOfSpecJson(toJson(*custom).dump());
  ASSERT_TRUE(migrated.ok()) << migrated.error().message;
  EXPECT_EQ(*migrated, rows);
  EXPECT_FALSE(settingRowsOfSpecJson("[1, 2]").ok());
  EXPECT_FALSE(settingRowsOfSpecJson(R"({"name": "x", "fusion": {"kk": 1}})").ok());
  EXPECT_FALSE(settingRowsOfSpecJson(R"({"name": "x", "fusion": {"k": [1]}})").ok());
}

TEST(Wire, ObjectRoundTripsExactly) {
  SemanticObject o;
  o.id = 0xFFFFFFFFu;
  o.class_name = "potted plant";
  o.centroid = Eigen::Vector3f(0.1f, -1.0f / 3.0f, 12345.678f);
  o.box.min = Eigen::Vector3f(-0.3f, -1e-7f, 0.0f);
  o.box.max = Eigen::Vector3f(1e30f, 0.7f, 2.5f);
  o.confidence = 0.123456789f;
  o.voxels = std::size_t{1} << 40;
  o.observations = 65537;
  o.first_seen = 1700000000.123456789;
  o.last_seen = 1700000123.987654321;
  auto parseObject = [](const json& j) -> Result<SemanticObject> {
    proto::Object w;
    if (Status st = proto::fromJson(j, w); !st.ok()) return st.error();
    SemanticObject b;
    b.id = w.id;
    b.class_name = w.class_name;
    b.centroid = w.centroid;
    b.box = w.box;
    b.confidence = w.confidence;
    b.voxels = w.voxels;
    b.observations = w.observations;
    b.first_seen = w.first_seen_s;
    b.last_seen = w.last_seen_s;
    return b;
  };
  const json written = proto::toJson(objectOf(o));
  auto back = parseObject(json::parse(written.dump()));
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_TRUE(sameObject(o, *back));

  json missing = written;
  missing.erase("voxels");
  EXPECT_FALSE(parseObject(missing).ok());
  json wrong = written;
  wrong["class"] = 3;
  EXPECT_FALSE(parseObject(wrong).ok());
  EXPECT_FALSE(parseObject(json()).ok());
}

TEST(Wire, ParsePointAndBox) {
  auto p = parsePoint("1,2,3", "point");
  ASSERT_TRUE(p.ok()) << p.error().message;
  EXPECT_EQ(*p, Eigen::Vector3f(1, 2, 3));
  auto q = parsePoint("-1.5,0,2e3", "point");
  ASSERT_TRUE(q.ok());
  EXPECT_EQ(*q, Eigen::Vector3f(-1.5f, 0.0f, 2000.0f));
  for (const char* bad : {"1,2", "1,2,3,4", "a,b,c", "1,,3", "", "1,2,3,", ",1,2,3", "1,2,nan",
                          "1,2,inf", "1,2,3x"}) {
    auto r = parsePoint(bad, "point");
    EXPECT_FALSE(r.ok()) << '"' << bad << '"';
    if (!r.ok()) {
      EXPECT_TRUE(contains(r.error().message, "point")) << r.error().message;
    }
  }

  auto b = parseBox("0,0,0,1,1,1", "region");
  ASSERT_TRUE(b.ok()) << b.error().message;
  EXPECT_EQ(b->min, Eigen::Vector3f(0, 0, 0));
  EXPECT_EQ(b->max, Eigen::Vector3f(1, 1, 1));
  auto flat = parseBox("-1,2,3,-1,2,3", "region");
  ASSERT_TRUE(flat.ok());
  EXPECT_EQ(flat->min, flat->max);
  for (const char* bad :
       {"0,0,0,1,1", "0,0,0,1,1,1,1", "1,0,0,0,1,1", "0,0,2,1,1,1", "0,0,0,1,a,1", "0,0,0,,1,1"}) {
    auto r = parseBox(bad, "region");
    EXPECT_FALSE(r.ok()) << '"' << bad << '"';
    if (!r.ok()) {
      EXPECT_TRUE(contains(r.error().message, "region")) << r.error().message;
    }
  }
}

// The message promises finite numbers; a double beyond float's range must not become inf.
TEST(Wire, ParsePointRejectsNumbersBeyondFloat) {
  auto p = parsePoint("1e39,0,0", "point");
  EXPECT_TRUE(!p.ok() || p->allFinite()) << "parsed as " << p->x();
  auto b = parseBox("-1e39,0,0,1,1,1", "region");
  EXPECT_TRUE(!b.ok() || (b->min.allFinite() && b->max.allFinite())) << "parsed as " << b->min.x();
}

// ---------------------------------------------------------------------------------------------
// Config

class ConfigTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ::unsetenv("SEMMAP_TOKEN");  // the environment must not leak into the defaults
    dir_ = test::uniqueTempDir("semmap-config-test");
  }
  void TearDown() override {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  std::string writeFile(const std::string& name, const std::string& text) {
    const std::string path = (dir_ / name).string();
    std::ofstream(path) << text;
    return path;
  }
  std::filesystem::path dir_;
};

TEST_F(ConfigTest, Defaults) {
  bool help = true;
  auto c = parseConfig({}, help);
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_FALSE(help);
  EXPECT_EQ(c->host, "127.0.0.1");
  EXPECT_EQ(c->port, 8080);
  EXPECT_TRUE(c->http.token.empty());
  EXPECT_EQ(c->service.sync, SyncMode::kFull);
  EXPECT_TRUE(c->http.log_requests);
}

TEST_F(ConfigTest, TheStoreIsSqliteOrAPostgresUri) {
  bool help = false;
  {
    auto c = parseConfig({}, help);
    ASSERT_TRUE(c.ok());
    EXPECT_EQ(c->service.store, "");  // data_dir/semmap.db
  }
  const std::string file =
      writeFile("store.json", R"({"store": "postgresql://semmap@127.0.0.1:5432/semmap"})");
  {
    auto c = parseConfig({"--config", file}, help);
    ASSERT_TRUE(c.ok()) << c.error().message;
    EXPECT_EQ(c->service.store, "postgresql://semmap@127.0.0.1:5432/semmap");
  }
  {
    auto c = parseConfig({"--config", file, "--store", "sqlite:/tmp/x.db"}, help);
    ASSERT_TRUE(c.ok()) << c.error().message;
    EXPECT_EQ(c->service.store, "sqlite:/tmp/x.db");
  }
  for (const char* bad : {"mysql://x", "sqlite:", "/var/lib/semmap.db"}) {
    auto c = parseConfig({"--store", bad}, help);
    ASSERT_FALSE(c.ok()) << bad;
    EXPECT_EQ(c.error().code, ErrorCode::kInvalidArgument);
    EXPECT_TRUE(contains(c.error().message, "store")) << c.error().message;
  }
  EXPECT_EQ(describeStore("postgresql://semmap:secret@db.example:5432/semmap", ""),
            "postgresql://semmap@db.example:5432/semmap");
  EXPECT_EQ(describeStore("", "data"), "sqlite:data/semmap.db");
}

TEST_F(ConfigTest, FlagsOverrideTheFileWhereverItStands) {
  const std::string file =
      writeFile("semmapd.json",
                R"({"port": 9000, "data_dir": "x", "sync": "normal", "log_requests": false})");
  bool help = false;
  {
    auto c = parseConfig({"--config", file}, help);
    ASSERT_TRUE(c.ok()) << c.error().message;
    EXPECT_EQ(c->port, 9000);
    EXPECT_EQ(c->service.data_dir, "x");
    EXPECT_EQ(c->service.sync, SyncMode::kNormal);
    EXPECT_FALSE(c->http.log_requests);
    EXPECT_EQ(c->host, "127.0.0.1");
  }
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"--port", "9100", "--config", file, "--sync", "full"},
        std::vector<std::string>{"--config", file, "--port", "9100", "--sync", "full"},
        std::vector<std::string>{"--port", "9100", "--sync", "full", "--config", file}}) {
    auto c = parseConfig(args, help);
    ASSERT_TRUE(c.ok()) << c.error().message;
    EXPECT_EQ(c->port, 9100);
    EXPECT_EQ(c->service.sync, SyncMode::kFull);
    EXPECT_EQ(c->service.data_dir, "x");  // from the file
    EXPECT_FALSE(c->http.log_requests);
    EXPECT_FALSE(help);
  }
}

TEST_F(ConfigTest, BadInputIsAnError) {
  bool help = false;
  const std::vector<std::pair<std::vector<std::string>, std::string>> bad = {
      {{"--bogus", "1"}, "bogus"},
      {{"--port", "70000"}, "port"},
      {{"--port", "-1"}, "port"},
      {{"--port", "80a"}, "port"},
      {{"--sync", "fast"}, "sync"},
      {{"--log-requests", "yes"}, "log-requests"},
      {{"--port"}, "--port"},
      {{"stray"}, "stray"},
      {{"--config"}, "--config"},
      {{"--config", (dir_ / "missing.json").string()}, "missing.json"},
  };
  for (const auto& [args, mentions] : bad) {
    auto c = parseConfig(args, help);
    ASSERT_FALSE(c.ok()) << args[0];
    EXPECT_TRUE(contains(c.error().message, mentions)) << c.error().message;
  }
  const std::vector<std::pair<std::string, std::string>> bad_files = {
      {R"({"bogus": 1})", "bogus"},
      {R"({"port": 70000})", "port"},
      {R"({"port": 80.5})", "port"},
      {R"({"sync": "fast"})", "sync"},
      {R"({"config": "other.json"})", "unknown key \"config\""},
      {R"([1, 2])", "JSON object"},
      {R"({"port": )", "JSON object"},
  };
  int i = 0;
  for (const auto& [text, mentions] : bad_files) {
    const std::string file = writeFile("bad" + std::to_string(i++) + ".json", text);
    auto c = parseConfig({"--config", file}, help);
    ASSERT_FALSE(c.ok()) << text;
    EXPECT_TRUE(contains(c.error().message, mentions)) << text << ": " << c.error().message;
  }
}

TEST_F(ConfigTest, WebRootMustHoldTheViewer) {
  bool help = false;
  auto unset = parseConfig({}, help);
  ASSERT_TRUE(unset.ok());
  EXPECT_FALSE(unset->web_root.has_value());  // the default beside the executable, if built
  auto none = parseConfig({"--web-root", "none"}, help);
  ASSERT_TRUE(none.ok()) << none.error().message;
  EXPECT_EQ(none->web_root, "none");
  auto empty_dir = parseConfig({"--web-root", dir_.string()}, help);
  ASSERT_FALSE(empty_dir.ok());
  EXPECT_TRUE(contains(empty_dir.error().message, "index.html")) << empty_dir.error().message;
  writeFile("index.html", "<!doctype html>");
  auto built = parseConfig({"--web-root", dir_.string()}, help);
  ASSERT_TRUE(built.ok()) << built.error().message;
  EXPECT_EQ(built->web_root, dir_.string());
  const std::string file = writeFile("web.json", R"({"web_root": ")" + dir_.string() + R"("})");
  auto from_file = parseConfig({"--config", file}, help);
  ASSERT_TRUE(from_file.ok()) << from_file.error().message;
  EXPECT_EQ(from_file->web_root, dir_.string());
}

TEST_F(ConfigTest, HelpAndUsage) {
  bool help = false;
  auto c = parseConfig({"--help"}, help);
  ASSERT_TRUE(c.ok());
  EXPECT_TRUE(help);
  help = false;
  auto h = parseConfig({"--port", "9000", "-h"}, help);
  ASSERT_TRUE(h.ok());
  EXPECT_TRUE(help);

  const std::string u = usage();
  for (const char* option :
       {"config", "host", "port", "token", "data-dir", "sync", "max-body-mb", "web-root",
        "max-image-pixels", "max-instances", "queue-frames", "frame-workers", "frame-nice",
        "threads", "max-event-streams", "dnn-threads", "log-requests", "store"}) {
    EXPECT_TRUE(contains(u, std::string("--") + option + " ")) << option;
  }
  // Every option the usage names is one parseConfig knows.
  std::size_t at = 0;
  int named = 0;
  while ((at = u.find("  --", at)) != std::string::npos) {
    const std::size_t start = at + 4;
    const std::size_t end = u.find(' ', start);
    const std::string name = u.substr(start, end - start);
    at = end;
    ++named;
    if (name == "config") continue;
    auto r = parseConfig({"--" + name, "definitely not valid\n"}, help);
    if (!r.ok()) {
      EXPECT_FALSE(contains(r.error().message, "unknown option")) << name;
    }
  }
  EXPECT_EQ(named, 23);
}

// ---------------------------------------------------------------------------------------------
// Metrics

// Whether `line` is `name{labels} value` or `name value`, with a valid metric name and a
// number the text format allows.
bool validSample(const std::string& line, std::string& name, std::string& labels, double& value) {
  std::size_t i = 0;
  auto name_char = [](char c, bool first) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_' || c == ':' ||
           (!first && c >= '0' && c <= '9');
  };
  while (i < line.size() && name_char(line[i], i == 0)) ++i;
  if (i == 0) return false;
  name = line.substr(0, i);
  labels.clear();
  if (i < line.size() && line[i] == '{') {
    const std::size_t close = line.find("} ", i);
    if (close == std::string::npos) return false;
    labels = line.substr(i + 1, close - i - 1);
    i = close + 1;
  }
  if (i >= line.size() || line[i] != ' ') return false;
  const std::string number = line.substr(i + 1);
  if (number == "+Inf" || number == "-Inf") {
    value = number[0] == '+' ? HUGE_VAL : -HUGE_VAL;
    return true;
  }
  char* end = nullptr;
  value = std::strtod(number.c_str(), &end);
  return !number.empty() && end == number.c_str() + number.size();
}

TEST(Metrics, RenderIsValidPrometheusText) {
  Metrics m;
  m.describe("semmap_requests_total", "counter", "Requests served");
  m.add("semmap_requests_total", "route=\"/v1/sessions\",code=\"200\"");
  m.add("semmap_requests_total", "route=\"/v1/sessions\",code=\"200\"", 2.0);
  m.add("semmap_requests_total", "route=\"/v1/sessions/{id}\",code=\"404\"");
  m.set("semmap_sessions", "", 3.0);
  m.set("semmap_sessions", "", 2.0);
  m.describe("semmap_frame_seconds", "histogram", "Time to fuse a frame");
  const std::vector<double> seen = {0.0001, 0.003, 0.003, 0.7, 50.0};
  double sum = 0.0;
  for (double s : seen) {
    m.observe("semmap_frame_seconds", "stage=\"fusion\"", s);
    sum += s;
  }
  const std::string text = m.render();
  const std::vector<std::string> lines = linesOf(text);
  ASSERT_FALSE(lines.empty());
  EXPECT_EQ(text.back(), '\n');

  std::map<std::string, std::string> types;  // family -> type, from # TYPE lines
  std::map<std::string, double> samples;     // name{labels} -> value
  std::vector<std::pair<std::string, double>> buckets;
  for (const std::string& line : lines) {
    if (line.rfind("# TYPE ", 0) == 0) {
      std::istringstream in(line.substr(7));
      std::string family, type;
      in >> family >> type;
      EXPECT_FALSE(types.count(family)) << "second TYPE line for " << family;
      types[family] = type;
      continue;
    }
    if (line.rfind("# HELP ", 0) == 0) continue;
    ASSERT_NE(line.rfind('#', 0), 0u) << line;
    std::string name, labels;
    double value = 0.0;
    ASSERT_TRUE(validSample(line, name, labels, value)) << line;
    // Its family's TYPE line came first.
    std::string family = name;
    for (const char* suffix : {"_bucket", "_sum", "_count"}) {
      const std::string s = suffix;
      if (family.size() > s.size() && family.compare(family.size() - s.size(), s.size(), s) == 0 &&
          types.count(family.substr(0, family.size() - s.size()))) {
        family = family.substr(0, family.size() - s.size());
      }
    }
    EXPECT_TRUE(types.count(family)) << line;
    samples[name + "{" + labels + "}"] = value;
    if (name == "semmap_frame_seconds_bucket") buckets.emplace_back(labels, value);
  }
  EXPECT_EQ(types["semmap_requests_total"], "counter");
  EXPECT_EQ(types["semmap_sessions"], "gauge");
  EXPECT_EQ(types["semmap_frame_seconds"], "histogram");
  EXPECT_TRUE(contains(text, "# HELP semmap_requests_total Requests served\n"));
  EXPECT_EQ(samples["semmap_requests_total{route=\"/v1/sessions\",code=\"200\"}"], 3.0);
  EXPECT_EQ(samples["semmap_requests_total{route=\"/v1/sessions/{id}\",code=\"404\"}"], 1.0);
  EXPECT_EQ(samples["semmap_sessions{}"], 2.0);

  // One bucket per bound plus +Inf, cumulative, the last equal to _count.
  ASSERT_EQ(buckets.size(), Metrics::buckets().size() + 1);
  for (std::size_t i = 1; i < buckets.size(); ++i) {
    EXPECT_GE(buckets[i].second, buckets[i - 1].second) << buckets[i].first;
  }
  EXPECT_EQ(buckets.back().first, "stage=\"fusion\",le=\"+Inf\"");
  EXPECT_EQ(buckets.back().second, static_cast<double>(seen.size()));
  EXPECT_EQ(samples["semmap_frame_seconds_count{stage=\"fusion\"}"],
            static_cast<double>(seen.size()));
  EXPECT_NEAR(samples["semmap_frame_seconds_sum{stage=\"fusion\"}"], sum, 1e-9);
  for (std::size_t i = 0; i < Metrics::buckets().size(); ++i) {
    const double bound = Metrics::buckets()[i];
    double below = 0.0;
    for (double s : seen) below += s <= bound ? 1.0 : 0.0;
    EXPECT_EQ(buckets[i].second, below) << "le " << bound;
    char* end = nullptr;
    const std::string& l = buckets[i].first;
    const std::size_t le = l.find("le=\"");
    ASSERT_NE(le, std::string::npos) << l;
    EXPECT_EQ(std::strtod(l.c_str() + le + 4, &end), bound) << l;
  }
}

TEST(Metrics, LabelValueEscapes) {
  EXPECT_EQ(labelValue("plain/route"), "plain/route");
  EXPECT_EQ(labelValue("a\"b\\c\nd"), "a\\\"b\\\\c\\nd");
  EXPECT_EQ(labelValue(""), "");
  EXPECT_EQ(labelValue("\\\\"), "\\\\\\\\");
}

// ---------------------------------------------------------------------------------------------
// EventLog

TEST(EventLog, PublishThenWaitReturnsEventsInOrder) {
  EventLog log;
  const std::uint64_t base = log.lastId();  // ids start above frame 0's, not from 1
  log.publish("frame", json{{"n", 1}});
  log.publish("objects", json{{"n", 2}});
  log.publish("frame", json{{"n", 3}});
  EXPECT_EQ(log.lastId(), base + 3);
  const auto all = log.waitAfter(base, std::chrono::milliseconds(0));
  ASSERT_EQ(all.size(), 3u);
  const char* types[] = {"frame", "objects", "frame"};
  for (std::size_t i = 0; i < all.size(); ++i) {
    EXPECT_EQ(all[i].type, types[i]);
    EXPECT_EQ(json::parse(all[i].data), (json{{"n", i + 1}}));
    if (i > 0) {
      EXPECT_GT(all[i].id, all[i - 1].id);
    }
  }
  EXPECT_EQ(all.back().id, log.lastId());
  const auto later = log.waitAfter(all[0].id, std::chrono::milliseconds(0));
  ASSERT_EQ(later.size(), 2u);
  EXPECT_EQ(later[0].id, all[1].id);
}

TEST(EventLog, WaitTimesOutEmpty) {
  EventLog log;
  log.publish("frame", json{{"n", 1}});
  const auto start = std::chrono::steady_clock::now();
  const auto none = log.waitAfter(log.lastId(), std::chrono::milliseconds(100));
  const auto waited = std::chrono::steady_clock::now() - start;
  EXPECT_TRUE(none.empty());
  EXPECT_GE(waited, std::chrono::milliseconds(90));
}

TEST(EventLog, PublishWakesAWaiter) {
  EventLog log;
  std::vector<EventLog::Event> got;
  const std::uint64_t base = log.lastId();
  std::thread waiter([&] { got = log.waitAfter(base, std::chrono::seconds(20)); });
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  const auto start = std::chrono::steady_clock::now();
  log.publish("frame", json{{"n", 1}});
  waiter.join();
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(5));
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].type, "frame");
}

TEST(EventLog, MissedEventsStartWithAResync) {
  EventLog log;
  const std::uint64_t base = log.lastId();
  for (int i = 1; i <= 300; ++i) log.publish("frame", json{{"n", i}});
  const auto events = log.waitAfter(base, std::chrono::milliseconds(0));
  ASSERT_FALSE(events.empty());
  EXPECT_EQ(events[0].type, "resync");
  ASSERT_EQ(events.size(), 257u);  // the resync, then the 256 kept
  EXPECT_LT(events[0].id, events[1].id);
  EXPECT_EQ(events.back().id, base + 300);
  for (std::size_t i = 2; i < events.size(); ++i) {
    EXPECT_EQ(events[i].id, events[i - 1].id + 1);
    EXPECT_EQ(events[i].type, "frame");
  }
  // From just before the oldest kept event nothing was missed.
  const auto from_oldest = log.waitAfter(events[1].id - 1, std::chrono::milliseconds(0));
  ASSERT_EQ(from_oldest.size(), 256u);
  EXPECT_EQ(from_oldest[0].type, "frame");
  // From one earlier, one was missed.
  const auto missed_one = log.waitAfter(events[1].id - 2, std::chrono::milliseconds(0));
  ASSERT_FALSE(missed_one.empty());
  EXPECT_EQ(missed_one[0].type, "resync");
}

// A client that reconnects after semmapd restarted, or to the replica that took the session
// over, sends the id it saw last (Last-Event-ID). Ids say which frame they follow, so the new log
// knows: an id of the frame the session was loaded at misses nothing, an older one gets a resync,
// and so does one above every id the session has had.
TEST(EventLog, IdsFollowTheFramesAcrossServers) {
  EventLog before;  // the server that fused frames 1 to 7
  for (std::uint32_t f = 1; f <= 7; ++f) {
    before.beginFrame(f);
    before.publish("frame", json{{"n", f}});
    before.publish("objects", json{{"n", f}});
  }
  const std::uint64_t seen_seventh = before.lastId();
  const std::uint64_t seen_sixth = seen_seventh - 2;
  EventLog log(7);  // the session loaded again, with its 7 frames
  EXPECT_GT(log.lastId(), seen_seventh);
  // Nothing new yet: a client that saw frame 7 waits, as on the server before.
  const auto start = std::chrono::steady_clock::now();
  EXPECT_TRUE(log.waitAfter(seen_seventh, std::chrono::milliseconds(100)).empty());
  EXPECT_GE(std::chrono::steady_clock::now() - start, std::chrono::milliseconds(90));
  log.beginFrame(8);
  log.publish("frame", json{{"n", 8}});
  EXPECT_EQ(log.lastId(), std::uint64_t{8} << 20);
  auto events = log.waitAfter(seen_seventh, std::chrono::milliseconds(100));
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].type, "frame");
  events = log.waitAfter(seen_sixth, std::chrono::milliseconds(100));
  ASSERT_EQ(events.size(), 2u);
  EXPECT_EQ(events[0].type, "resync");
  EXPECT_LT(events[0].id, events[1].id);
  events = log.waitAfter(log.lastId() + 1000, std::chrono::milliseconds(100));
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].type, "resync");
  // The ids stay exact in JavaScript for any sequence a session can reach in years.
  EventLog late(100000000);
  late.beginFrame(100000001);
  late.publish("frame", json{{"n", 1}});
  EXPECT_LT(late.lastId(), std::uint64_t{1} << 53);
}

TEST(EventLog, CloseWakesAWaiterPromptly) {
  EventLog log;
  log.publish("frame", json{{"n", 1}});
  std::vector<EventLog::Event> got{EventLog::Event{}};
  std::chrono::steady_clock::duration waited{};
  std::thread waiter([&] {
    const auto start = std::chrono::steady_clock::now();
    got = log.waitAfter(log.lastId(), std::chrono::seconds(20));
    waited = std::chrono::steady_clock::now() - start;
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_FALSE(log.closed());
  log.close();
  waiter.join();
  EXPECT_TRUE(got.empty());
  EXPECT_LT(waited, std::chrono::seconds(5));
  EXPECT_TRUE(log.closed());
  // Closed for good: later waits return at once.
  const auto start = std::chrono::steady_clock::now();
  EXPECT_TRUE(log.waitAfter(log.lastId(), std::chrono::seconds(20)).empty());
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(5));
}

}  // namespace
