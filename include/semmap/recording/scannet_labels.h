#pragma once
// ScanNet's label map, scannetv2-labels.combined.tsv: the class names of the ids in
// label-filt/N.png and of the raw labels of the aggregated instances (*.aggregation.json), as
// COCO names where COCO has one.

#include <map>
#include <string>

#include "semmap/core/result.h"

namespace semmap::recording {

/// The rows of the tsv, each as the class name the readers give it.
struct ScanNetLabels {
  /// Label id (the "id" column, or "nyu40id") -> class name: what label-filt/ holds.
  std::map<int, std::string> by_id;
  /// Raw annotation label (the "raw_category" column, what *.aggregation.json's segGroups
  /// carry) -> class name, when the tsv has that column.
  std::map<std::string, std::string> by_raw_category;
};

/// Reads scannetv2-labels.combined.tsv. A class is the row's "category" (with `nyu40`, its
/// "nyu40class", and the ids are the "nyu40id" column) as scanNetClassName() names it.
Result<ScanNetLabels> readScanNetLabels(const std::string& path, bool nyu40);

/// The COCO name of a ScanNet category where COCO has one (sofa -> couch, television -> tv,
/// ...), else the category itself, normalized.
std::string scanNetClassName(const std::string& category);

/// The label map of the scene folder `dir`: scannetv2-labels.combined.tsv in it or beside it;
/// empty when there is none.
std::string findScanNetLabelTsv(const std::string& dir);

}  // namespace semmap::recording
