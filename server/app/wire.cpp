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

namespace {

proto::NounPhrase nounPhraseOf(const NounPhrase& np);

std::vector<proto::NounPhrase> nounPhrasesOf(const std::vector<NounPhrase>& phrases) {
  std::vector<proto::NounPhrase> out;
  for (const NounPhrase& np : phrases) out.push_back(nounPhraseOf(np));
  return out;
}

proto::NounPhrase nounPhraseOf(const NounPhrase& np) {
  proto::NounPhrase w;
  w.head_class = np.head_class;
  w.head_words = np.head_words;
  w.position = np.position;
  w.plural = np.plural;
  w.determiner = determinerName(np.determiner);
  w.superlative = superlativeName(np.superlative);
  w.ordinal = np.ordinal;
  w.reference = nounPhrasesOf(np.reference);
  for (const Relation& r : np.relations) {
    w.relations.push_back({relationName(r.kind), r.words, nounPhrasesOf(r.objects), r.region,
                           nounPhrasesOf(r.seen_from)});
  }
  return w;
}

}  // namespace

proto::Region regionOf(const Region& r) { return {r.name, r.polygon, r.floor_z_m, r.ceiling_z_m}; }

Region regionOf(const proto::Region& r) { return {r.name, r.polygon, r.floor_z_m, r.ceiling_z_m}; }

std::vector<proto::Region> regionsOf(const std::vector<Region>& regions) {
  std::vector<proto::Region> out;
  for (const Region& r : regions) out.push_back(regionOf(r));
  return out;
}

proto::PhraseAnswer phraseAnswerOf(const PhraseAnswer& a, const std::string& phrase) {
  proto::PhraseAnswer w;
  w.phrase = phrase;
  w.reading = a.reading;
  w.parse.order = a.parse.order;
  w.parse.goal = a.parse.goal;
  w.parse.targets_region = a.parse.targets_region;
  w.parse.region = a.parse.region;
  if (!a.parse.targets_region) w.parse.object = nounPhraseOf(a.parse.object);
  for (const Correction& c : a.parse.corrections) {
    w.parse.corrections.push_back({c.written, c.read_as, c.position});
  }
  for (const RankedObject& r : a.objects) {
    w.objects.push_back({objectOf(r.object), r.rank_value, r.distance_m});
  }
  w.rank_by = a.rank_by;
  if (a.region) w.region = regionOf(*a.region);
  w.ambiguous = a.ambiguous;
  w.count = a.count;
  w.goal = a.goal;
  w.note = a.note;
  return w;
}

proto::PhraseProblem phraseProblemOf(const PhraseError& e) {
  return {e.word, e.position, e.offset, e.suggestions, e.failed_part};
}

namespace {

std::array<double, 36> rowMajor(const Covariance6d& c) {
  std::array<double, 36> out{};
  for (int r = 0; r < 6; ++r) {
    for (int k = 0; k < 6; ++k) out[static_cast<std::size_t>(r * 6 + k)] = c(r, k);
  }
  return out;
}

}  // namespace

proto::Localization localizationOf(const LocalizeAnswer& a) {
  proto::Localization w;
  w.frame = a.frame;
  w.planar = a.planar;
  w.accepted = a.accepted;
  w.ambiguous = a.ambiguous;
  w.detections = a.detections;
  w.matched = a.matched;
  w.segmentation_ms = a.segmentation_ms;
  w.total_ms = a.total_ms;
  for (const LocalizeHypothesis& h : a.hypotheses) {
    proto::LocalizeHypothesis x;
    x.pose = h.T_map_pose;
    x.covariance = rowMajor(h.covariance);
    x.score = h.score;
    x.fitness_m = h.fitness_m;
    x.converged = h.converged;
    for (const LocalizeMatch& m : h.matches) {
      x.matches.push_back({m.instance, m.class_name, m.object, m.residual_m});
    }
    w.hypotheses.push_back(std::move(x));
  }
  return w;
}

PosePrior priorOf(const proto::LocalizePrior& p) {
  PosePrior out;
  out.T_map_pose = p.pose;
  for (int r = 0; r < 6; ++r) {
    for (int k = 0; k < 6; ++k)
      out.covariance(r, k) = p.covariance[static_cast<std::size_t>(r * 6 + k)];
  }
  return out;
}

}  // namespace semmap::server
