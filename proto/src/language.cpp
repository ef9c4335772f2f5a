#include "semmap/proto/language.h"

#include <cmath>

#include "reading.h"

namespace semmap::proto {

using detail::arrayOf;
using detail::objectAt;
using detail::reading;

namespace {

// A finite number of `what`, or throws.
double finiteAt(const json& j, const std::string& what) {
  if (!j.is_number()) throw std::runtime_error(what + " is not a number");
  const double v = j.get<double>();
  if (!std::isfinite(v)) throw std::runtime_error(what + " is not finite");
  return v;
}

std::optional<double> optionalFiniteAt(const json& j, const char* key, const std::string& where) {
  if (!j.contains(key) || j[key].is_null()) return std::nullopt;
  return finiteAt(j[key], where + "." + key);
}

Region regionAt(const json& j, const std::string& where) {
  if (!j.is_object()) throw std::runtime_error(where + " is not an object");
  Region r;
  r.name = j.at("name").get<std::string>();
  const json& polygon = j.at("polygon");
  if (!polygon.is_array()) throw std::runtime_error(where + ".polygon is not an array");
  if (polygon.size() > kMaxRegionVertices) {
    throw std::runtime_error(where + ".polygon has more than " +
                             std::to_string(kMaxRegionVertices) + " vertices");
  }
  for (std::size_t i = 0; i < polygon.size(); ++i) {
    const json& v = polygon[i];
    const std::string at = where + ".polygon[" + std::to_string(i) + "]";
    if (!v.is_array() || v.size() != 2) throw std::runtime_error(at + " is not [x, y]");
    r.polygon.emplace_back(finiteAt(v[0], at), finiteAt(v[1], at));
  }
  r.floor_z_m = optionalFiniteAt(j, "floor_z_m", where);
  r.ceiling_z_m = optionalFiniteAt(j, "ceiling_z_m", where);
  return r;
}

json phrasesJson(const std::vector<NounPhrase>& phrases);

json toJson(const PhraseRelation& r) {
  json j = {{"relation", r.relation},
            {"words", r.words},
            {"objects", phrasesJson(r.objects)},
            {"seen_from", phrasesJson(r.seen_from)}};
  if (!r.region.empty()) j["region"] = r.region;
  return j;
}

json toJson(const NounPhrase& np) {
  json relations = json::array();
  for (const PhraseRelation& r : np.relations) relations.push_back(toJson(r));
  return {{"head_class", np.head_class}, {"head_words", np.head_words},
          {"position", np.position},     {"plural", np.plural},
          {"determiner", np.determiner}, {"superlative", np.superlative},
          {"ordinal", np.ordinal},       {"reference", phrasesJson(np.reference)},
          {"relations", relations}};
}

json phrasesJson(const std::vector<NounPhrase>& phrases) {
  json list = json::array();
  for (const NounPhrase& np : phrases) list.push_back(toJson(np));
  return list;
}

// The parse nests as deep as the phrase does; parseRequestJson's depth bound covers a request,
// and an answer read back is one this code wrote.
NounPhrase nounPhraseAt(const json& j);

std::vector<NounPhrase> phrasesAt(const json& j) {
  std::vector<NounPhrase> out;
  for (const json& np : j) out.push_back(nounPhraseAt(np));
  return out;
}

NounPhrase nounPhraseAt(const json& j) {
  NounPhrase np;
  np.head_class = j.at("head_class").get<std::string>();
  np.head_words = j.at("head_words").get<std::string>();
  np.position = j.at("position").get<std::size_t>();
  np.plural = j.at("plural").get<bool>();
  np.determiner = j.at("determiner").get<std::string>();
  np.superlative = j.at("superlative").get<std::string>();
  np.ordinal = j.at("ordinal").get<int>();
  np.reference = phrasesAt(j.at("reference"));
  for (const json& r : j.at("relations")) {
    PhraseRelation rel;
    rel.relation = r.at("relation").get<std::string>();
    rel.words = r.at("words").get<std::string>();
    rel.objects = phrasesAt(r.at("objects"));
    rel.seen_from = phrasesAt(r.at("seen_from"));
    if (r.contains("region")) rel.region = r["region"].get<std::string>();
    np.relations.push_back(std::move(rel));
  }
  return np;
}

json toJson(const PhraseParse& p) {
  json corrections = json::array();
  for (const PhraseCorrection& c : p.corrections) {
    corrections.push_back(
        {{"written", c.written}, {"read_as", c.read_as}, {"position", c.position}});
  }
  json j = {{"order", p.order},
            {"goal", p.goal},
            {"targets_region", p.targets_region},
            {"region", p.region},
            {"corrections", corrections}};
  if (p.object) j["object"] = toJson(*p.object);
  return j;
}

PhraseParse parseAt(const json& j) {
  PhraseParse p;
  p.order = j.at("order").get<std::string>();
  p.goal = j.at("goal").get<bool>();
  p.targets_region = j.at("targets_region").get<bool>();
  p.region = j.at("region").get<std::string>();
  if (j.contains("object")) p.object = nounPhraseAt(j["object"]);
  for (const json& c : j.at("corrections")) {
    p.corrections.push_back({c.at("written").get<std::string>(), c.at("read_as").get<std::string>(),
                             c.at("position").get<std::size_t>()});
  }
  return p;
}

PhraseAnswer answerAt(const json& j) {
  PhraseAnswer a;
  a.phrase = j.at("phrase").get<std::string>();
  a.reading = j.at("reading").get<std::string>();
  a.parse = parseAt(j.at("parse"));
  for (const json& o : j.at("objects")) {
    RankedObject r;
    r.object = objectAt(o.at("object"));
    r.rank_value = o.at("rank_value").get<double>();
    if (o.contains("distance_m")) r.distance_m = o["distance_m"].get<double>();
    a.objects.push_back(std::move(r));
  }
  a.rank_by = j.at("rank_by").get<std::string>();
  if (j.contains("region")) a.region = regionAt(j["region"], "region");
  a.ambiguous = j.at("ambiguous").get<bool>();
  a.count = j.at("count").get<std::size_t>();
  a.goal = j.at("goal").get<bool>();
  a.note = j.at("note").get<std::string>();
  return a;
}

}  // namespace

json toJson(const Region& r) {
  json polygon = json::array();
  for (const Eigen::Vector2d& v : r.polygon) polygon.push_back({v.x(), v.y()});
  json j = {{"name", r.name}, {"polygon", polygon}};
  if (r.floor_z_m) j["floor_z_m"] = *r.floor_z_m;
  if (r.ceiling_z_m) j["ceiling_z_m"] = *r.ceiling_z_m;
  return j;
}

Status fromJson(const json& j, Region& out) {
  return reading("a region", [&]() -> Status {
    out = regionAt(j, "region");
    return {};
  });
}

json toJson(const RegionList& l) { return {{"frame_id", "map"}, {"regions", arrayOf(l.regions)}}; }

Status fromJson(const json& j, RegionList& out) {
  return reading("the regions", [&]() -> Status {
    if (!j.is_object()) throw std::runtime_error("the body is not an object");
    const json& list = j.at("regions");
    if (!list.is_array()) throw std::runtime_error("regions is not an array");
    if (list.size() > kMaxRegions) {
      throw std::runtime_error("more than " + std::to_string(kMaxRegions) + " regions");
    }
    out.regions.clear();
    for (std::size_t i = 0; i < list.size(); ++i) {
      out.regions.push_back(regionAt(list[i], "regions[" + std::to_string(i) + "]"));
    }
    return {};
  });
}

json toJson(const PhraseAnswer& a) {
  json objects = json::array();
  for (const RankedObject& r : a.objects) {
    json o = {{"object", toJson(r.object)}, {"rank_value", r.rank_value}};
    if (r.distance_m) o["distance_m"] = *r.distance_m;
    objects.push_back(std::move(o));
  }
  json j = {{"frame_id", "map"},        {"phrase", a.phrase},
            {"reading", a.reading},     {"parse", toJson(a.parse)},
            {"objects", objects},       {"rank_by", a.rank_by},
            {"ambiguous", a.ambiguous}, {"count", a.count},
            {"goal", a.goal},           {"note", a.note}};
  if (a.region) j["region"] = toJson(*a.region);
  return j;
}

Status fromJson(const json& j, PhraseAnswer& out) {
  return reading("a phrase's answer", [&]() -> Status {
    out = answerAt(j);
    return {};
  });
}

json toJson(const PhraseGoal& g) {
  json j = toJson(g.goal);
  if (g.region) j["region"] = toJson(*g.region);
  j["query"] = toJson(g.query);
  return j;
}

Status fromJson(const json& j, PhraseGoal& out) {
  if (Status s = fromJson(j, out.goal); !s.ok()) return s;
  return reading("a phrase's goal", [&]() -> Status {
    out.region.reset();
    if (j.contains("region")) out.region = regionAt(j["region"], "region");
    out.query = answerAt(j.at("query"));
    return {};
  });
}

json toJson(const PhraseProblem& p) {
  return {{"word", p.word},
          {"position", p.position},
          {"offset", p.offset},
          {"suggestions", p.suggestions},
          {"failed_part", p.failed_part}};
}

Status fromJson(const json& j, PhraseProblem& out) {
  return reading("a phrase's problem", [&]() -> Status {
    out.word = j.at("word").get<std::string>();
    out.position = j.at("position").get<std::size_t>();
    out.offset = j.at("offset").get<std::size_t>();
    out.suggestions = j.at("suggestions").get<std::vector<std::string>>();
    out.failed_part = j.at("failed_part").get<std::string>();
    return {};
  });
}

}  // namespace semmap::proto
