// scannetv2-labels.combined.tsv, read once for the masks' label ids and the aggregated
// instances' raw labels.
#include "semmap/recording/scannet_labels.h"

#include <algorithm>
#include <filesystem>
#include <sstream>
#include <vector>

#include "semmap/core/class_registry.h"
#include "semmap/recording/recording.h"

namespace semmap::recording {

// The COCO name of a ScanNet category where COCO has one.
std::string scanNetClassName(const std::string& category) {
  static const std::map<std::string, std::string> kAlias = {{"sofa", "couch"},
                                                            {"sofa chair", "chair"},
                                                            {"office chair", "chair"},
                                                            {"armchair", "chair"},
                                                            {"television", "tv"},
                                                            {"monitor", "tv"},
                                                            {"refridgerator", "refrigerator"},
                                                            {"fridge", "refrigerator"},
                                                            {"table", "dining table"},
                                                            {"dining table", "dining table"},
                                                            {"books", "book"},
                                                            {"mug", "cup"},
                                                            {"plant", "potted plant"},
                                                            {"potted plant", "potted plant"},
                                                            {"bathroom sink", "sink"},
                                                            {"kitchen sink", "sink"},
                                                            {"stove", "oven"},
                                                            {"phone", "cell phone"},
                                                            {"computer keyboard", "keyboard"},
                                                            {"bag", "backpack"},
                                                            {"luggage", "suitcase"},
                                                            {"bicycle", "bicycle"},
                                                            {"toilet", "toilet"},
                                                            {"bed", "bed"}};
  const std::string name = normalizeClassName(category);
  if (auto it = kAlias.find(name); it != kAlias.end()) return it->second;
  const auto& coco = cocoClassNames();
  if (std::find(coco.begin(), coco.end(), name) != coco.end()) return name;
  return name;
}

Result<ScanNetLabels> readScanNetLabels(const std::string& path, bool nyu40) {
  auto text = readFile(path);
  if (!text) return text.error();
  std::istringstream in(*text);
  std::string line;
  auto split = [](const std::string& l) {
    std::vector<std::string> cells;
    std::string cell;
    std::istringstream ls(l);
    while (std::getline(ls, cell, '\t')) {
      if (!cell.empty() && cell.back() == '\r') cell.pop_back();
      cells.push_back(cell);
    }
    return cells;
  };
  if (!std::getline(in, line)) {
    return makeError(ErrorCode::kInvalidArgument, path + " is empty");
  }
  const auto header = split(line);
  const auto col = [&](const char* name) {
    return static_cast<std::size_t>(std::find(header.begin(), header.end(), name) - header.begin());
  };
  const char* id_name = nyu40 ? "nyu40id" : "id";
  const char* class_name = nyu40 ? "nyu40class" : "category";
  const std::size_t id_col = col(id_name);
  const std::size_t name_col = col(class_name);
  if (id_col >= header.size() || name_col >= header.size()) {
    return makeError(ErrorCode::kInvalidArgument, path + ": its header has no \"" + id_name +
                                                      "\" and \"" + class_name + "\" columns");
  }
  const std::size_t raw_col = col("raw_category");
  ScanNetLabels out;
  for (int n = 2; std::getline(in, line); ++n) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const auto cells = split(line);
    if (cells.size() <= std::max(id_col, name_col) || cells[name_col].empty()) {
      return makeError(ErrorCode::kInvalidArgument,
                       path + ":" + std::to_string(n) + ": too few columns");
    }
    char* end = nullptr;
    const long id = std::strtol(cells[id_col].c_str(), &end, 10);
    if (end == cells[id_col].c_str() || id < 1 || id > 65535) {
      return makeError(ErrorCode::kInvalidArgument,
                       path + ":" + std::to_string(n) + ": bad id " + cells[id_col]);
    }
    const std::string name = scanNetClassName(cells[name_col]);
    out.by_id[static_cast<int>(id)] = name;
    if (raw_col < cells.size() && !cells[raw_col].empty())
      out.by_raw_category[cells[raw_col]] = name;
  }
  return out;
}

std::string findScanNetLabelTsv(const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path root(dir);
  for (const fs::path& p : {root / "scannetv2-labels.combined.tsv",
                            root.parent_path() / "scannetv2-labels.combined.tsv"}) {
    if (fs::is_regular_file(p, ec)) return p.string();
  }
  return "";
}

}  // namespace semmap::recording
