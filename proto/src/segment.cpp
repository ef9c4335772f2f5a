#include "semmap/proto/segment.h"

#include "reading.h"

namespace semmap::proto {

using detail::boxAt;
using detail::pointAt;
using detail::reading;

json toJson(const Segmentation& s) {
  json detections = json::array();
  for (const SegmentDetection& d : s.detections) {
    json voxels = json::array();
    for (const Eigen::Vector3i& k : d.voxels) voxels.push_back({k.x(), k.y(), k.z()});
    json det = {{"id", d.id},         {"class", d.class_name}, {"score", number(d.score)},
                {"colour", d.colour}, {"points", d.points},    {"voxels", voxels}};
    if (!d.dropped.empty()) {
      det["dropped"] = d.dropped;
    } else {
      det["centroid"] = toJson(d.centroid_C);
      det["box"] = toJson(d.box_C);
    }
    detections.push_back(det);
  }
  json body = {{"method", s.method},
               {"voxel_m", s.voxel_m},
               {"frame_id", s.frame_id},
               {"detections", detections}};
  if (s.support_plane) {
    const Eigen::Vector4d& p = *s.support_plane;
    body["support_plane"] = {{"normal", {p.x(), p.y(), p.z()}}, {"d", p.w()}};
  }
  return body;
}

Status fromJson(const json& j, Segmentation& out) {
  return reading("a segmentation", [&]() -> Status {
    out = Segmentation{};
    out.method = j.at("method").get<std::string>();
    out.voxel_m = j.at("voxel_m").get<double>();
    out.frame_id = j.at("frame_id").get<std::string>();
    for (const json& d : j.at("detections")) {
      SegmentDetection x;
      x.id = d.at("id").get<std::uint32_t>();
      x.class_name = d.at("class").get<std::string>();
      x.score = d.at("score").get<float>();
      x.colour = d.at("colour").get<std::string>();
      x.points = d.at("points").get<std::uint64_t>();
      for (const json& k : d.at("voxels")) {
        x.voxels.emplace_back(k.at(0).get<int>(), k.at(1).get<int>(), k.at(2).get<int>());
      }
      if (d.contains("dropped")) {
        x.dropped = d["dropped"].get<std::string>();
      } else {
        x.centroid_C = pointAt(d.at("centroid"), "centroid");
        x.box_C = boxAt(d.at("box"), "box");
      }
      out.detections.push_back(std::move(x));
    }
    if (j.contains("support_plane")) {
      const json& p = j["support_plane"];
      out.support_plane =
          Eigen::Vector4d(p.at("normal").at(0).get<double>(), p.at("normal").at(1).get<double>(),
                          p.at("normal").at(2).get<double>(), p.at("d").get<double>());
    }
    return {};
  });
}

}  // namespace semmap::proto
