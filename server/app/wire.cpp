#include "wire.h"

namespace semmap::server {

proto::Object objectOf(const SemanticObject& o) {
  proto::Object w;
  w.id = o.id;
  w.class_name = o.class_name;
  w.centroid = o.centroid;
  w.box = o.box;
  w.confidence = o.confidence;
  w.voxels = o.voxels;
  w.observations = o.observations;
  w.first_seen_s = o.first_seen;
  w.last_seen_s = o.last_seen;
  return w;
}

std::vector<proto::Object> objectsOf(const std::vector<SemanticObject>& objects) {
  std::vector<proto::Object> out;
  out.reserve(objects.size());
  for (const SemanticObject& o : objects) out.push_back(objectOf(o));
  return out;
}

proto::FrameAnswer frameAnswerOf(const FrameResult& r, double stamp_s) {
  proto::FrameAnswer a;
  a.sequence = r.sequence;
  a.stamp_s = stamp_s;
  for (const DetectionResult& d : r.detections) {
    proto::DetectionAnswer w;
    w.instance = d.instance;
    w.class_name = d.class_name;
    w.score = d.score;
    w.points = d.points;
    w.voxels = d.voxels;
    w.dropped = d.dropped_reason;
    w.centroid_S = d.centroid_sensor;
    w.box_S = d.box_sensor;
    w.centroid_map = d.centroid_map;
    w.box_map = d.box_map;
    a.detections.push_back(std::move(w));
  }
  a.fusion = {r.fusion.observed_cells, r.fusion.decayed_cells, r.fusion.pruned_cells,
              r.fusion.cells};
  a.T_map_sensor = r.T_map_sensor;
  return a;
}

}  // namespace semmap::server
