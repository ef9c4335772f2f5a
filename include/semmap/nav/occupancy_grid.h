#pragma once
// 2D occupancy grids in the ROS map_server format: a YAML file (image, resolution, origin,
// negate, occupied_thresh, free_thresh, mode) beside a PGM or PNG image.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "semmap/core/result.h"

namespace semmap {

/// What a grid cell is known to be.
enum class CellState : std::int8_t { kFree = 0, kOccupied = 1, kUnknown = 2 };

/// A grid in the map frame's z = 0 plane. Cell (0, 0) is the image's bottom-left pixel; its
/// corner lies at `origin` (x, y, yaw), as map_server defines it. Rows go up in y.
struct OccupancyGrid {
  int width = 0;
  int height = 0;
  double resolution_m = 0.05;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  ///< x (m), y (m), yaw (rad)
  double occupied_thresh = 0.65;
  double free_thresh = 0.196;
  bool negate = false;
  std::vector<CellState> cells;  ///< row-major from the bottom row, width * height

  bool inside(int cx, int cy) const { return cx >= 0 && cy >= 0 && cx < width && cy < height; }
  CellState at(int cx, int cy) const {
    return cells[static_cast<std::size_t>(cy) * static_cast<std::size_t>(width) +
                 static_cast<std::size_t>(cx)];
  }
  /// Centre of cell (cx, cy) in the map frame.
  Eigen::Vector2d cellCentre(int cx, int cy) const;
  /// The cell holding map point p, or nothing when p lies outside the grid.
  std::optional<Eigen::Vector2i> cellOf(const Eigen::Vector2d& p_map) const;
};

/// Parses a map_server YAML document and decodes its image (PGM or PNG bytes; the YAML's
/// `image` key is not opened, the caller brings the bytes). Required keys: image, resolution,
/// origin, negate, occupied_thresh, free_thresh; mode is trinary (default), scale or raw (which
/// ignores negate, as ROS does). Resolution in [0.001, 10] m; the image a PNG or PGM of at most
/// 16384 pixels on a side and 2^24 pixels in all. Fails with a message naming the key or the
/// image problem.
Result<OccupancyGrid> parseMapServer(std::string_view yaml_text, std::string_view image_bytes);

/// Reads `yaml_path` and the image it names, relative to the YAML's folder.
Result<OccupancyGrid> loadMapServer(const std::string& yaml_path);

/// The YAML document for `grid` with `image_name` as its image (trinary mode, negate 0). Its
/// thresholds are the grid's when they read encodePgm's values back (free < 50/255 <= occupied),
/// else the ROS defaults 0.65 / 0.196.
std::string mapServerYaml(const OccupancyGrid& grid, const std::string& image_name);

/// The grid as an 8-bit PGM (P5) in trinary mode: 0 occupied, 254 free, 205 unknown.
std::string encodePgm(const OccupancyGrid& grid);

}  // namespace semmap
