#include "semmap/eval/scannet_truth.h"

#include <filesystem>
#include <map>
#include <unordered_map>

#include <pcl/PolygonMesh.h>
#include <pcl/conversions.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <nlohmann/json.hpp>

#include "semmap/recording/recording.h"
#include "semmap/recording/scannet_labels.h"

namespace semmap::eval {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

Result<json> readJson(const std::string& path) {
  auto text = recording::readFile(path);
  if (!text) return text.error();
  json j = json::parse(*text, nullptr, false);
  if (j.is_discarded()) {
    return makeError(ErrorCode::kInvalidArgument, path + " is not JSON");
  }
  if (!j.is_object()) return makeError(ErrorCode::kInvalidArgument, path + " is not a JSON object");
  return j;
}

bool isIndex(const json& v) { return v.is_number_integer() && v.get<std::int64_t>() >= 0; }

}  // namespace

ScanNetTruthFiles scanNetTruthFiles(const std::string& dir) {
  const fs::path root(dir);
  // The folder's own name, also when `dir` ends in a separator.
  const std::string scene =
      (root.filename().empty() ? root.parent_path().filename() : root.filename()).string();
  ScanNetTruthFiles files;
  files.aggregation = (root / (scene + "_vh_clean.aggregation.json")).string();
  std::error_code ec;
  if (!fs::is_regular_file(files.aggregation, ec) &&
      fs::is_regular_file(root / (scene + ".aggregation.json"), ec)) {
    files.aggregation = (root / (scene + ".aggregation.json")).string();
  }
  files.segs = (root / (scene + "_vh_clean_2.0.010000.segs.json")).string();
  files.mesh = (root / (scene + "_vh_clean_2.ply")).string();
  return files;
}

Result<std::optional<ScanNetTruth>> readScanNetTruth(const std::string& dir, bool nyu40_labels) {
  const ScanNetTruthFiles files = scanNetTruthFiles(dir);
  std::error_code ec;
  if (!fs::is_regular_file(files.aggregation, ec)) return std::optional<ScanNetTruth>();
  for (const std::string& f : {files.segs, files.mesh}) {
    if (!fs::is_regular_file(f, ec)) {
      return makeError(ErrorCode::kNotFound, files.aggregation + " needs " + f + " beside it");
    }
  }
  ScanNetTruth truth;
  truth.aggregation_file = files.aggregation;
  truth.segs_file = files.segs;
  truth.mesh_file = files.mesh;
  truth.label_tsv = recording::findScanNetLabelTsv(dir);
  if (truth.label_tsv.empty()) {
    return makeError(ErrorCode::kNotFound, files.aggregation +
                                               " needs the label map "
                                               "scannetv2-labels.combined.tsv, in " +
                                               dir + " or beside it");
  }
  auto labels = recording::readScanNetLabels(truth.label_tsv, nyu40_labels);
  if (!labels) return labels.error();
  if (labels->by_raw_category.empty()) {
    return makeError(
        ErrorCode::kInvalidArgument,
        truth.label_tsv + " has no raw_category column to name " + files.aggregation + "'s labels");
  }

  // The over-segmentation: the segment of each mesh vertex.
  auto segs = readJson(files.segs);
  if (!segs) return segs.error();
  const auto indices = segs->find("segIndices");
  if (indices == segs->end() || !indices->is_array()) {
    return makeError(ErrorCode::kInvalidArgument, files.segs + " has no \"segIndices\" list");
  }
  // Read as a mesh, so that PCL takes the faces too (only the vertices are used).
  pcl::PolygonMesh polygons;
  if (pcl::io::loadPLYFile(files.mesh, polygons) < 0) {
    return makeError(ErrorCode::kInvalidArgument, "cannot read " + files.mesh + " as a PLY mesh");
  }
  pcl::PointCloud<pcl::PointXYZ> mesh;
  pcl::fromPCLPointCloud2(polygons.cloud, mesh);
  if (indices->size() != mesh.size()) {
    return makeError(ErrorCode::kInvalidArgument,
                     files.segs + " lists " + std::to_string(indices->size()) + " vertices, but " +
                         files.mesh + " has " + std::to_string(mesh.size()));
  }
  // Each segment's box and vertex count.
  std::unordered_map<std::int64_t, std::pair<Aabb, std::size_t>> segments;
  for (std::size_t v = 0; v < indices->size(); ++v) {
    const json& s = (*indices)[v];
    if (!s.is_number_integer()) {
      return makeError(ErrorCode::kInvalidArgument,
                       files.segs + ": segIndices[" + std::to_string(v) + "] is not an integer");
    }
    auto& seg = segments[s.get<std::int64_t>()];
    seg.first.extend(mesh[v].getVector3fMap());
    ++seg.second;
  }

  auto agg = readJson(files.aggregation);
  if (!agg) return agg.error();
  const auto groups = agg->find("segGroups");
  if (groups == agg->end() || !groups->is_array()) {
    return makeError(ErrorCode::kInvalidArgument, files.aggregation + " has no \"segGroups\" list");
  }
  std::map<std::uint32_t, std::size_t> seen;  // objectId -> index in segGroups
  for (std::size_t g = 0; g < groups->size(); ++g) {
    const json& group = (*groups)[g];
    const std::string where = files.aggregation + ": segGroups[" + std::to_string(g) + "]";
    if (!group.is_object())
      return makeError(ErrorCode::kInvalidArgument, where + " is not an object");
    const auto object_id = group.find("objectId");
    const auto list = group.find("segments");
    const auto label = group.find("label");
    if (object_id == group.end() || !isIndex(*object_id) ||
        object_id->get<std::int64_t>() >= 65535) {
      return makeError(ErrorCode::kInvalidArgument,
                       where + " has no \"objectId\" (an integer from 0 to 65534)");
    }
    if (list == group.end() || !list->is_array()) {
      return makeError(ErrorCode::kInvalidArgument, where + " has no \"segments\" list");
    }
    if (label == group.end() || !label->is_string()) {
      return makeError(ErrorCode::kInvalidArgument, where + " has no \"label\" string");
    }
    ScanNetInstance inst;
    inst.object_id = object_id->get<std::uint32_t>();
    inst.instance_id = inst.object_id + 1;
    inst.label = label->get<std::string>();
    if (!seen.emplace(inst.object_id, g).second) {
      return makeError(ErrorCode::kInvalidArgument,
                       where + ": objectId " + std::to_string(inst.object_id) +
                           " is also segGroups[" + std::to_string(seen[inst.object_id]) + "]'s");
    }
    const auto name = labels->by_raw_category.find(inst.label);
    if (name == labels->by_raw_category.end()) {
      return makeError(
          ErrorCode::kInvalidArgument,
          where + ": label \"" + inst.label + "\" is not a raw_category of " + truth.label_tsv);
    }
    inst.class_name = name->second;
    for (const json& s : *list) {
      if (!s.is_number_integer()) {
        return makeError(ErrorCode::kInvalidArgument, where + ": a segment is not an integer");
      }
      const auto seg = segments.find(s.get<std::int64_t>());
      if (seg == segments.end()) {
        return makeError(ErrorCode::kInvalidArgument, where + ": segment " +
                                                          std::to_string(s.get<std::int64_t>()) +
                                                          " has no vertex in " + files.segs);
      }
      inst.box.extend(seg->second.first.min);
      inst.box.extend(seg->second.first.max);
      inst.vertices += seg->second.second;
    }
    if (inst.vertices > 0) truth.instances.push_back(std::move(inst));
  }
  return std::optional<ScanNetTruth>(std::move(truth));
}

}  // namespace semmap::eval
