#include "semmap/nav/occupancy_grid.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

using namespace semmap;

namespace {

constexpr double kPi = 3.14159265358979323846;

// Encodes `m` with OpenCV (".png", ".pgm") into the bytes parseMapServer takes.
std::string encode(const char* ext, const cv::Mat& m) {
  std::vector<uchar> buf;
  EXPECT_TRUE(cv::imencode(ext, m, buf)) << "cv::imencode(" << ext << ") failed";
  return std::string(buf.begin(), buf.end());
}

// A map_server YAML document: the defaults below with `overrides` applied; an override with an
// empty value drops the key.
std::string yamlDoc(const std::vector<std::pair<std::string, std::string>>& overrides = {}) {
  std::vector<std::pair<std::string, std::string>> keys = {
      {"image", "map.png"}, {"resolution", "1.0"},       {"origin", "[0.0, 0.0, 0.0]"},
      {"negate", "0"},      {"occupied_thresh", "0.65"}, {"free_thresh", "0.196"}};
  for (const auto& [key, value] : overrides) {
    bool replaced = false;
    for (auto& kv : keys) {
      if (kv.first == key) {
        kv.second = value;
        replaced = true;
      }
    }
    if (!replaced) keys.emplace_back(key, value);
  }
  std::string out;
  for (const auto& [key, value] : keys) {
    if (!value.empty()) out += key + ": " + value + "\n";
  }
  return out;
}

// Parses `img` (encoded as PNG) with the default YAML plus `overrides`; fails the test on error.
OccupancyGrid parseOk(const cv::Mat& img,
                      const std::vector<std::pair<std::string, std::string>>& overrides = {}) {
  auto r = parseMapServer(yamlDoc(overrides), encode(".png", img));
  EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.error().message);
  return r.ok() ? *r : OccupancyGrid{};
}

// A one-row 8-bit image of `values`.
cv::Mat row(const std::vector<int>& values) {
  cv::Mat m(1, static_cast<int>(values.size()), CV_8UC1);
  for (std::size_t i = 0; i < values.size(); ++i) {
    m.at<std::uint8_t>(0, static_cast<int>(i)) = static_cast<std::uint8_t>(values[i]);
  }
  return m;
}

std::vector<CellState> statesOf(const OccupancyGrid& g) { return g.cells; }

constexpr CellState F = CellState::kFree;
constexpr CellState O = CellState::kOccupied;
constexpr CellState U = CellState::kUnknown;

OccupancyGrid patternGrid() {
  OccupancyGrid g;
  g.width = 7;
  g.height = 5;
  g.resolution_m = 0.1 + 0.2;  // 0.30000000000000004: needs all 17 digits
  g.origin = Eigen::Vector3d(-1.25, 1.0 / 3.0, 0.3);
  g.occupied_thresh = 0.9;
  g.free_thresh = 0.1;
  for (int i = 0; i < g.width * g.height; ++i) {
    g.cells.push_back(i % 3 == 0 ? O : (i % 3 == 1 ? F : U));
  }
  g.cells[3] = F;  // no accidental symmetry between rows
  return g;
}

// A fresh folder under the system's temporary folder, unique to this process and call.
std::filesystem::path tempDir() {
  static int counter = 0;
  const auto dir = std::filesystem::temp_directory_path() /
                   ("semmap-nav-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

void writeFile(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out << bytes;
  ASSERT_TRUE(out.good()) << path;
}

}  // namespace

TEST(OccupancyGrid, YamlAndPgmRoundTripExactly) {
  const OccupancyGrid g = patternGrid();
  auto r = parseMapServer(mapServerYaml(g, "map.pgm"), encodePgm(g));
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->width, g.width);
  EXPECT_EQ(r->height, g.height);
  EXPECT_EQ(r->resolution_m, g.resolution_m);
  EXPECT_EQ(r->origin, g.origin);
  EXPECT_EQ(r->occupied_thresh, g.occupied_thresh);
  EXPECT_EQ(r->free_thresh, g.free_thresh);
  EXPECT_FALSE(r->negate);
  EXPECT_EQ(statesOf(*r), g.cells);
}

TEST(OccupancyGrid, PgmUsesTheMapSaverValuesTopRowFirst) {
  OccupancyGrid g;
  g.width = 3;
  g.height = 2;
  g.cells = {O, F, U,   // bottom row, cy = 0
             F, F, O};  // top row, cy = 1
  const std::string pgm = encodePgm(g);
  const std::string header = "P5\n3 2\n255\n";
  ASSERT_EQ(pgm.size(), header.size() + 6);
  EXPECT_EQ(pgm.substr(0, header.size()), header);
  const std::string pixels = pgm.substr(header.size());
  EXPECT_EQ(pixels, std::string("\xfe\xfe\x00\x00\xfe\xcd", 6));
}

TEST(OccupancyGrid, YamlIsTheMapServerLayout) {
  OccupancyGrid g;
  g.resolution_m = 0.05;
  g.origin = Eigen::Vector3d(-1.0, 2.5, 0.0);
  EXPECT_EQ(mapServerYaml(g, "map.pgm"),
            "image: map.pgm\nmode: trinary\nresolution: 0.05\norigin: [-1, 2.5, 0]\nnegate: 0\n"
            "occupied_thresh: 0.65\nfree_thresh: 0.196\n");
  const std::string odd = mapServerYaml(g, "a: \"b\".pgm");
  EXPECT_NE(odd.find("image: \"a: \\\"b\\\".pgm\"\n"), std::string::npos) << odd;
}

TEST(OccupancyGrid, UnusableThresholdsFallBackToDefaultsButCellsRoundTrip) {
  OccupancyGrid g = patternGrid();
  g.free_thresh = 0.3;  // would read encodePgm's unknown (p = 0.196) as free
  const std::string yaml = mapServerYaml(g, "map.pgm");
  EXPECT_NE(yaml.find("free_thresh: 0.196"), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("occupied_thresh: 0.65"), std::string::npos) << yaml;
  auto r = parseMapServer(yaml, encodePgm(g));
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(statesOf(*r), g.cells);
}

TEST(OccupancyGrid, TopLeftImagePixelIsTheHighestRow) {
  cv::Mat img(3, 4, CV_8UC1, cv::Scalar(254));
  img.at<std::uint8_t>(0, 0) = 0;    // image top-left
  img.at<std::uint8_t>(2, 3) = 205;  // image bottom-right
  const OccupancyGrid g = parseOk(img);
  ASSERT_EQ(g.width, 4);
  ASSERT_EQ(g.height, 3);
  EXPECT_EQ(g.at(0, 2), O);
  EXPECT_EQ(g.at(3, 0), U);
  int occupied = 0, unknown = 0;
  for (const CellState s : g.cells) {
    occupied += s == O;
    unknown += s == U;
  }
  EXPECT_EQ(occupied, 1);
  EXPECT_EQ(unknown, 1);
  EXPECT_TRUE(g.cellCentre(0, 2).isApprox(Eigen::Vector2d(0.5, 2.5)));
  EXPECT_GT(g.cellCentre(0, 2).y(), g.cellCentre(0, 0).y());
  const auto c = g.cellOf(Eigen::Vector2d(0.1, 2.9));
  ASSERT_TRUE(c.has_value());
  EXPECT_EQ(*c, Eigen::Vector2i(0, 2));
}

TEST(OccupancyGrid, NegateSwapsBlackAndWhite) {
  const cv::Mat img = row({0, 255, 128});
  const OccupancyGrid plain = parseOk(img);
  EXPECT_EQ(statesOf(plain), (std::vector<CellState>{O, F, U}));
  const OccupancyGrid negated = parseOk(img, {{"negate", "1"}});
  EXPECT_TRUE(negated.negate);
  EXPECT_EQ(statesOf(negated), (std::vector<CellState>{F, O, U}));
}

TEST(OccupancyGrid, TrinaryAndScaleThresholdsAreStrict) {
  // p = (255 - v) / 255: 89 -> 0.651, 90 -> 0.647, 205 -> 0.19608, 206 -> 0.192.
  const cv::Mat img = row({89, 90, 205, 206});
  const std::vector<CellState> want = {O, U, U, F};
  EXPECT_EQ(statesOf(parseOk(img)), want);
  EXPECT_EQ(statesOf(parseOk(img, {{"mode", "trinary"}})), want);
  EXPECT_EQ(statesOf(parseOk(img, {{"mode", "scale"}})), want);
  // Thresholds from the YAML are used and kept.
  const OccupancyGrid loose = parseOk(img, {{"occupied_thresh", "0.5"}, {"free_thresh", "0.25"}});
  EXPECT_EQ(statesOf(loose), (std::vector<CellState>{O, O, F, F}));
  EXPECT_EQ(loose.occupied_thresh, 0.5);
  EXPECT_EQ(loose.free_thresh, 0.25);
}

TEST(OccupancyGrid, RawModeReadsPercentages) {
  const cv::Mat img = row({0, 19, 20, 64, 65, 100, 101, 255});
  EXPECT_EQ(statesOf(parseOk(img, {{"mode", "raw"}})),
            (std::vector<CellState>{F, F, U, U, O, O, U, U}));
}

TEST(OccupancyGrid, ColourChannelsAreAveragedAndAlphaIgnored) {
  cv::Mat bgr(1, 3, CV_8UC3);
  bgr.at<cv::Vec3b>(0, 0) = cv::Vec3b(0, 0, 0);
  bgr.at<cv::Vec3b>(0, 1) = cv::Vec3b(254, 254, 254);
  bgr.at<cv::Vec3b>(0, 2) = cv::Vec3b(0, 255, 255);  // mean 170: p = 0.333
  EXPECT_EQ(statesOf(parseOk(bgr)), (std::vector<CellState>{O, F, U}));

  cv::Mat bgra(1, 2, CV_8UC4);
  bgra.at<cv::Vec4b>(0, 0) = cv::Vec4b(0, 0, 0, 0);
  bgra.at<cv::Vec4b>(0, 1) = cv::Vec4b(255, 255, 255, 0);
  EXPECT_EQ(statesOf(parseOk(bgra)), (std::vector<CellState>{O, F}));
}

TEST(OccupancyGrid, SixteenBitImagesScaleToTheirRange) {
  cv::Mat img(1, 3, CV_16UC1);
  img.at<std::uint16_t>(0, 0) = 0;
  img.at<std::uint16_t>(0, 1) = 65535;
  img.at<std::uint16_t>(0, 2) = 30000;  // p = 0.54
  EXPECT_EQ(statesOf(parseOk(img)), (std::vector<CellState>{O, F, U}));
}

TEST(OccupancyGrid, PgmImagesDecode) {
  cv::Mat img(2, 2, CV_8UC1, cv::Scalar(254));
  img.at<std::uint8_t>(0, 1) = 0;
  auto r = parseMapServer(yamlDoc({{"image", "map.pgm"}}), encode(".pgm", img));
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(statesOf(*r), (std::vector<CellState>{F, F, F, O}));
}

TEST(OccupancyGrid, OriginYawRotatesTheGridAboutItsCorner) {
  const cv::Mat img(2, 4, CV_8UC1, cv::Scalar(254));
  const OccupancyGrid g =
      parseOk(img, {{"resolution", "0.5"}, {"origin", "[1.0, 2.0, 1.5707963267948966]"}});
  EXPECT_EQ(g.origin, Eigen::Vector3d(1.0, 2.0, kPi / 2));
  // Local (0.75, 0.25) turned by +90 degrees is (-0.25, 0.75).
  EXPECT_TRUE(g.cellCentre(1, 0).isApprox(Eigen::Vector2d(0.75, 2.75), 1e-12));
  EXPECT_TRUE(g.cellCentre(0, 1).isApprox(Eigen::Vector2d(0.25, 2.25), 1e-12));
  for (int cy = 0; cy < g.height; ++cy) {
    for (int cx = 0; cx < g.width; ++cx) {
      const auto c = g.cellOf(g.cellCentre(cx, cy));
      ASSERT_TRUE(c.has_value()) << cx << "," << cy;
      EXPECT_EQ(*c, Eigen::Vector2i(cx, cy));
    }
  }
  const auto corner = g.cellOf(Eigen::Vector2d(0.9, 2.1));  // local (0.1, 0.1)
  ASSERT_TRUE(corner.has_value());
  EXPECT_EQ(*corner, Eigen::Vector2i(0, 0));
  EXPECT_FALSE(g.cellOf(Eigen::Vector2d(1.1, 2.1)).has_value());  // local (0.1, -0.1)
  EXPECT_FALSE(g.cellOf(Eigen::Vector2d(0.9, 4.1)).has_value());  // local x beyond the width
  EXPECT_FALSE(g.cellOf(Eigen::Vector2d(std::nan(""), 2.1)).has_value());
}

TEST(OccupancyGrid, BadYamlIsRejectedNamingTheProblem) {
  const std::string png = encode(".png", row({254}));
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"image: [unclosed", "not valid YAML"},
      {"", "mapping"},
      {"- a\n- b\n", "mapping"},
      {yamlDoc({{"image", ""}}), "'image'"},
      {yamlDoc({{"image", "{a: 1}"}}), "'image'"},
      {yamlDoc({{"image", "\"\""}}), "'image' is empty"},
      {yamlDoc({{"resolution", ""}}), "'resolution'"},
      {yamlDoc({{"resolution", "0"}}), "'resolution'"},
      {yamlDoc({{"resolution", "-0.05"}}), "'resolution'"},
      {yamlDoc({{"resolution", "fine"}}), "'resolution' must be a number"},
      {yamlDoc({{"resolution", ".nan"}}), "'resolution' must be a finite"},
      {yamlDoc({{"resolution", "[0.05]"}}), "'resolution'"},
      {yamlDoc({{"origin", ""}}), "'origin'"},
      {yamlDoc({{"origin", "[0.0, 0.0]"}}), "'origin'"},
      {yamlDoc({{"origin", "0.0"}}), "'origin'"},
      {yamlDoc({{"origin", "[0.0, x, 0.0]"}}), "'origin[1]'"},
      {yamlDoc({{"origin", "[0.0, 0.0, .inf]"}}), "'origin[2]'"},
      {yamlDoc({{"negate", ""}}), "'negate'"},
      {yamlDoc({{"negate", "2"}}), "'negate'"},
      {yamlDoc({{"occupied_thresh", ""}}), "'occupied_thresh'"},
      {yamlDoc({{"free_thresh", "low"}}), "'free_thresh'"},
      {yamlDoc({{"occupied_thresh", "0.1"}, {"free_thresh", "0.5"}}), "free_thresh <"},
      {yamlDoc({{"occupied_thresh", "1.5"}}), "occupied_thresh <= 1"},
      {yamlDoc({{"free_thresh", "-0.1"}}), "0 <= free_thresh"},
      {yamlDoc({{"mode", "fancy"}}), "'mode'"},
  };
  for (const auto& [yaml, want] : cases) {
    auto r = parseMapServer(yaml, png);
    ASSERT_FALSE(r.ok()) << yaml;
    EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument) << yaml;
    EXPECT_NE(r.error().message.find(want), std::string::npos)
        << yaml << " -> " << r.error().message;
  }
}

TEST(OccupancyGrid, NegateAcceptsBooleans) {
  EXPECT_TRUE(parseOk(row({0}), {{"negate", "true"}}).negate);
  EXPECT_FALSE(parseOk(row({0}), {{"negate", "false"}}).negate);
}

TEST(OccupancyGrid, BadImagesAreRejected) {
  const std::string yaml = yamlDoc();
  const std::string png = encode(".png", cv::Mat(16, 16, CV_8UC1, cv::Scalar(254)));
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"", "empty"},
      {"this is not an image", "PNG or a PGM"},
      {png.substr(0, png.size() / 2), "not a readable"},
      {encode(".png", cv::Mat(1, 16385, CV_8UC1, cv::Scalar(254))), "16384"},
      {"P5\n20000 2\n255\n\x01\x02", "16384"},
  };
  for (const auto& [bytes, want] : cases) {
    auto r = parseMapServer(yaml, bytes);
    ASSERT_FALSE(r.ok()) << want;
    EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
    EXPECT_NE(r.error().message.find(want), std::string::npos) << r.error().message;
  }
}

TEST(OccupancyGrid, LoadResolvesTheImageAgainstTheYamlFolder) {
  const auto dir = tempDir();
  const OccupancyGrid g = patternGrid();
  std::filesystem::create_directories(dir / "maps" / "png");
  writeFile(dir / "maps" / "floor 1: east.pgm", encodePgm(g));
  writeFile(dir / "maps" / "relative.yaml", mapServerYaml(g, "floor 1: east.pgm"));
  auto rel = loadMapServer((dir / "maps" / "relative.yaml").string());
  ASSERT_TRUE(rel.ok()) << rel.error().message;
  EXPECT_EQ(statesOf(*rel), g.cells);
  EXPECT_EQ(rel->resolution_m, g.resolution_m);

  const auto absolute_image = dir / "maps" / "png" / "map.png";
  cv::Mat img(2, 3, CV_8UC1, cv::Scalar(0));
  writeFile(absolute_image, encode(".png", img));
  writeFile(dir / "absolute.yaml", yamlDoc({{"image", "\"" + absolute_image.string() + "\""}}));
  auto abs = loadMapServer((dir / "absolute.yaml").string());
  ASSERT_TRUE(abs.ok()) << abs.error().message;
  EXPECT_EQ(abs->width, 3);
  EXPECT_EQ(statesOf(*abs), std::vector<CellState>(6, O));

  writeFile(dir / "nested.yaml", yamlDoc({{"image", "maps/png/map.png"}}));
  auto nested = loadMapServer((dir / "nested.yaml").string());
  ASSERT_TRUE(nested.ok()) << nested.error().message;
  EXPECT_EQ(nested->height, 2);
  std::filesystem::remove_all(dir);
}

TEST(OccupancyGrid, LoadReportsMissingAndBrokenFiles) {
  const auto dir = tempDir();
  auto no_yaml = loadMapServer((dir / "absent.yaml").string());
  ASSERT_FALSE(no_yaml.ok());
  EXPECT_EQ(no_yaml.error().code, ErrorCode::kIo);
  EXPECT_NE(no_yaml.error().message.find("absent.yaml"), std::string::npos);

  writeFile(dir / "map.yaml", yamlDoc({{"image", "absent.png"}}));
  auto no_image = loadMapServer((dir / "map.yaml").string());
  ASSERT_FALSE(no_image.ok());
  EXPECT_EQ(no_image.error().code, ErrorCode::kIo);
  EXPECT_NE(no_image.error().message.find("absent.png"), std::string::npos);

  writeFile(dir / "broken.yaml", "image: [");
  auto broken = loadMapServer((dir / "broken.yaml").string());
  ASSERT_FALSE(broken.ok());
  EXPECT_EQ(broken.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(broken.error().message.find("broken.yaml"), std::string::npos);

  writeFile(dir / "bad.png", "\x89PNG\r\n\x1a\n truncated");
  writeFile(dir / "bad.yaml", yamlDoc({{"image", "bad.png"}}));
  auto bad_image = loadMapServer((dir / "bad.yaml").string());
  ASSERT_FALSE(bad_image.ok());
  EXPECT_EQ(bad_image.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(bad_image.error().message.find("bad.png"), std::string::npos);
  std::filesystem::remove_all(dir);
}

TEST(OccupancyGridLimits, ResolutionAndImageFormatAreBounded) {
  const std::string png = [] {
    std::vector<uchar> out;
    cv::imencode(".png", cv::Mat(4, 4, CV_8UC1, cv::Scalar(254)), out);
    return std::string(out.begin(), out.end());
  }();
  const std::string yaml =
      "image: m.png\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";
  EXPECT_TRUE(parseMapServer(yaml + "resolution: 0.05\n", png).ok());
  EXPECT_FALSE(parseMapServer(yaml + "resolution: 1e-30\n", png).ok());
  EXPECT_FALSE(parseMapServer(yaml + "resolution: 100\n", png).ok());
  std::vector<uchar> jpg;
  cv::imencode(".jpg", cv::Mat(4, 4, CV_8UC1, cv::Scalar(254)), jpg);
  const auto r = parseMapServer(yaml + "resolution: 0.05\n", std::string(jpg.begin(), jpg.end()));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("PNG or a PGM"), std::string::npos) << r.error().message;
}
