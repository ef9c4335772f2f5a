#include "semmap/language/answer.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <utility>

#include "semmap/core/class_registry.h"
#include "semmap/language/lexicon.h"
#include "semmap/language/parser.h"

namespace semmap {

namespace {

struct Candidate {
  const SemanticObject* object = nullptr;
  double relation_m = 0.0;  // sum of the relations' measures
  double rank = 0.0;        // what the final order is by
};

// What a noun phrase denotes: candidates best first, or why there are none.
struct Denotation {
  std::vector<Candidate> items;
  std::string empty_reason;
  std::string empty_part;
  bool tie = false;  // a superlative's pick is shared by several
  std::string rank_by;
};

std::string ordinalWord(int n) {
  static const char* kWords[] = {"first", "second",  "third",  "fourth", "fifth",
                                 "sixth", "seventh", "eighth", "ninth",  "tenth"};
  if (n >= 1 && n <= 10) return kWords[n - 1];
  return std::to_string(n) + "th";
}

// The head as written (after a typo's correction), in the plural when asked.
std::string headWords(const NounPhrase& np, bool plural) {
  if (np.head_words.empty() || (!plural && np.plural)) {
    return plural ? pluralOf(np.head_class) : np.head_class;
  }
  return plural && !np.plural ? pluralOf(np.head_words) : np.head_words;
}

std::string spoken(const NounPhrase& np);

// "a book", "an oven".
std::string withArticle(const std::string& noun) {
  const bool vowel = !noun.empty() && std::string("aeiou").find(noun[0]) != std::string::npos;
  return (vowel ? "an " : "a ") + noun;
}

std::string spokenRelation(const Relation& r) {
  if (r.kind == RelationKind::kInRegion) return r.words + " the " + r.region;
  std::string out = r.words;
  for (std::size_t k = 0; k < r.objects.size(); ++k) {
    out += (k ? " and " : " ") + spoken(r.objects[k]);
  }
  if (!r.seen_from.empty()) out += " as seen from " + spoken(r.seen_from[0]);
  return out;
}

// The noun phrase in words, as messages quote it: "the second nearest chair near a tv".
std::string spoken(const NounPhrase& np) {
  std::string out;
  auto add = [&](const std::string& w) { out += (out.empty() ? "" : " ") + w; };
  switch (np.determiner) {
    case Determiner::kThe:
      add("the");
      break;
    case Determiner::kA:
      add("a");
      break;
    case Determiner::kAll:
      add("all");
      break;
    case Determiner::kHowMany:
      add("how many");
      break;
    case Determiner::kNone:
      if (!np.plural) add("a");
      break;
  }
  if (np.ordinal > 0) add(ordinalWord(np.ordinal));
  if (np.superlative != Superlative::kNone) add(superlativeName(np.superlative));
  add(headWords(np, np.plural));
  if (!np.reference.empty()) add("from " + spoken(np.reference[0]));
  for (const Relation& r : np.relations) add(spokenRelation(r));
  return out;
}

class Evaluator {
 public:
  Evaluator(const std::vector<SemanticObject>& objects, const std::vector<Region>& regions,
            const Viewpoint& viewpoint, const PhraseOptions& options)
      : objects_(objects), regions_(regions), viewpoint_(viewpoint), options_(options) {
    names_.reserve(objects.size());
    for (const SemanticObject& o : objects) names_.push_back(normalizeClassName(o.class_name));
  }

  Result<Denotation, PhraseError> eval(const NounPhrase& np) {
    Denotation d;
    std::vector<Candidate> cands;
    for (std::size_t i = 0; i < objects_.size(); ++i) {
      if (names_[i] == np.head_class) cands.push_back({&objects_[i], 0.0, 0.0});
    }
    if (cands.empty()) {
      d.empty_reason = "there is no " + np.head_class + " in the map";
      d.empty_part = np.head_class;
      return d;
    }
    for (std::size_t i = 0; i < np.relations.size(); ++i) {
      const Relation& r = np.relations[i];
      auto kept = applyRelation(r, cands, d);
      if (!kept.ok()) return kept.error();
      if (!d.empty_reason.empty()) return d;  // an argument denoted nothing
      if (kept->empty()) {
        // "there are cups, but none on the couch"; "there is a book, but not on the table".
        const bool one = cands.size() == 1;
        std::string so_far = one ? withArticle(headWords(np, false)) : headWords(np, true);
        for (std::size_t j = 0; j < i; ++j) so_far += " " + spokenRelation(np.relations[j]);
        d.empty_reason = std::string(one ? "there is " : "there are ") + so_far +
                         (one ? ", but not " : ", but none ") + spokenRelation(r);
        d.empty_part = spokenRelation(r);
        return d;
      }
      cands = std::move(kept.value());
    }
    const bool by_distance = np.superlative == Superlative::kNearest ||
                             np.superlative == Superlative::kFarthest ||
                             (np.ordinal > 0 && np.superlative == Superlative::kNone);
    if (by_distance || np.superlative != Superlative::kNone) {
      return pick(np, std::move(cands), by_distance);
    }
    // No superlative: by the relations' measures, then distance from the viewpoint, then id.
    const auto at = viewpoint_.position_map;
    for (Candidate& c : cands) {
      c.rank = at ? (c.object->centroid.cast<double>() - *at).norm() : 0.0;
    }
    std::sort(cands.begin(), cands.end(), [](const Candidate& a, const Candidate& b) {
      if (a.relation_m != b.relation_m) return a.relation_m < b.relation_m;
      if (a.rank != b.rank) return a.rank < b.rank;
      return a.object->id < b.object->id;
    });
    d.rank_by = !np.relations.empty() ? "relation_m" : at ? "distance_m" : "id";
    for (Candidate& c : cands) {
      if (d.rank_by == "relation_m") c.rank = c.relation_m;
      if (d.rank_by == "id") c.rank = c.object->id;
    }
    d.items = std::move(cands);
    return d;
  }

 private:
  PhraseError invalid(std::string message) const {
    PhraseError e;
    e.code = ErrorCode::kInvalidArgument;
    e.message = std::move(message);
    return e;
  }

  // The first object of a reference phrase ("from the door", "as seen from the sofa").
  Result<std::optional<Eigen::Vector3d>, PhraseError> referencePoint(const NounPhrase& ref,
                                                                     Denotation& d) {
    auto r = eval(ref);
    if (!r.ok()) return r.error();
    if (r->items.empty()) {
      d.empty_reason = r->empty_reason;
      d.empty_part = r->empty_part;
      return std::optional<Eigen::Vector3d>();
    }
    return std::optional<Eigen::Vector3d>(r->items.front().object->centroid.cast<double>());
  }

  Result<Denotation, PhraseError> pick(const NounPhrase& np, std::vector<Candidate> cands,
                                       bool by_distance) {
    Denotation d;
    const Superlative s =
        np.superlative == Superlative::kNone ? Superlative::kNearest : np.superlative;
    if (by_distance) {
      std::optional<Eigen::Vector3d> from = viewpoint_.position_map;
      if (!np.reference.empty()) {
        auto ref = referencePoint(np.reference[0], d);
        if (!ref.ok()) return ref.error();
        if (!d.empty_reason.empty()) return d;
        from = *ref;
      }
      if (!from) {
        return invalid("\"" + spoken(np) +
                       "\" ranks by distance and needs a viewpoint: the robot's pose, a from "
                       "point, or a reference (\"nearest to the tv\")");
      }
      for (Candidate& c : cands) c.rank = (c.object->centroid.cast<double>() - *from).norm();
      d.rank_by = "distance_m";
    } else {
      for (Candidate& c : cands) c.rank = boxVolume_m3(c.object->box);
      d.rank_by = "volume_m3";
    }
    const bool descending = s == Superlative::kFarthest || s == Superlative::kLargest;
    std::sort(cands.begin(), cands.end(), [&](const Candidate& a, const Candidate& b) {
      if (a.rank != b.rank) return descending ? a.rank > b.rank : a.rank < b.rank;
      return a.object->id < b.object->id;
    });
    const std::size_t k = static_cast<std::size_t>(std::max(np.ordinal, 1));
    if (k > cands.size()) {
      std::string what = headWords(np, true);
      for (const Relation& r : np.relations) what += " " + spokenRelation(r);
      d.empty_reason = "there " + std::string(cands.size() == 1 ? "is" : "are") + " only " +
                       std::to_string(cands.size()) + " " +
                       (cands.size() == 1 ? headWords(np, false) : what) + ", so no " +
                       ordinalWord(static_cast<int>(k)) + " " + superlativeName(s);
      d.empty_part = ordinalWord(static_cast<int>(k)) + " " + superlativeName(s);
      return d;
    }
    const double chosen = cands[k - 1].rank;
    for (const Candidate& c : cands) {
      if (std::fabs(c.rank - chosen) <= options_.tie_tolerance) d.items.push_back(c);
    }
    // Tied values differ by float rounding only: the tie is in id order.
    std::sort(d.items.begin(), d.items.end(),
              [](const Candidate& a, const Candidate& b) { return a.object->id < b.object->id; });
    d.tie = d.items.size() > 1;
    return d;
  }

  Result<std::vector<Candidate>, PhraseError> applyRelation(const Relation& r,
                                                            const std::vector<Candidate>& cands,
                                                            Denotation& d) {
    std::vector<Candidate> kept;
    if (r.kind == RelationKind::kInRegion) {
      const Region* region = nullptr;
      for (const Region& g : regions_) {
        if (normalizeClassName(g.name) == r.region) region = &g;
      }
      if (region == nullptr) return invalid("there is no region named \"" + r.region + "\"");
      for (const Candidate& c : cands) {
        if (regionContains(*region, c.object->centroid.cast<double>())) kept.push_back(c);
      }
      return kept;
    }
    std::vector<Denotation> args;
    for (const NounPhrase& a : r.objects) {
      auto e = eval(a);
      if (!e.ok()) return e.error();
      if (e->items.empty()) {
        d.empty_reason = e->empty_reason;
        d.empty_part = e->empty_part;
        return kept;
      }
      args.push_back(std::move(e.value()));
    }
    const bool directional = r.kind == RelationKind::kInFrontOf ||
                             r.kind == RelationKind::kBehind || r.kind == RelationKind::kLeftOf ||
                             r.kind == RelationKind::kRightOf;
    Eigen::Vector2d viewer = Eigen::Vector2d::Zero();
    if (directional) {
      std::optional<Eigen::Vector3d> v = viewpoint_.position_map;
      if (!r.seen_from.empty()) {
        auto ref = referencePoint(r.seen_from[0], d);
        if (!ref.ok()) return ref.error();
        if (!d.empty_reason.empty()) return kept;
        v = *ref;
      }
      if (!v) {
        return invalid("\"" + r.words +
                       "\" needs a viewpoint: the robot's pose, a from point, or \"as seen "
                       "from\" an object");
      }
      viewer = v->head<2>();
    }
    const RelationOptions& ro = options_.relations;
    for (const Candidate& c : cands) {
      std::optional<double> best;
      auto consider = [&](std::optional<double> m) {
        if (m && (!best || *m < *best)) best = m;
      };
      if (r.kind == RelationKind::kBetween) {
        for (const Candidate& p : args[0].items) {
          for (const Candidate& q : args[1].items) {
            consider(betweenMeasure(*c.object, *p.object, *q.object, ro));
          }
        }
      } else {
        for (const Candidate& b : args[0].items) {
          consider(directional ? directionMeasure(r.kind, *c.object, *b.object, viewer, ro)
                               : binaryMeasure(r.kind, *c.object, *b.object, ro));
        }
      }
      if (best) {
        Candidate k = c;
        k.relation_m += *best;
        kept.push_back(k);
      }
    }
    return kept;
  }

  const std::vector<SemanticObject>& objects_;
  const std::vector<Region>& regions_;
  const Viewpoint& viewpoint_;
  const PhraseOptions& options_;
  std::vector<std::string> names_;  // the objects' class names, canonical
};

}  // namespace

Result<PhraseAnswer, PhraseError> answerParsed(const ParsedPhrase& parse,
                                               const std::vector<SemanticObject>& objects,
                                               const std::vector<Region>& regions,
                                               const Viewpoint& viewpoint,
                                               const PhraseOptions& options) {
  if (Status s = validateRegions(regions); !s.ok()) {
    PhraseError e;
    e.code = s.error().code;
    e.message = s.error().message;
    return e;
  }
  PhraseAnswer answer;
  answer.parse = parse;
  answer.reading = describeParse(parse);
  answer.goal = parse.goal;
  if (parse.targets_region) {
    for (const Region& g : regions) {
      if (normalizeClassName(g.name) == parse.region) answer.region = g;
    }
    if (!answer.region) {
      PhraseError e;
      e.code = ErrorCode::kNotFound;
      e.message = "there is no region named \"" + parse.region + "\"";
      e.failed_part = parse.region;
      return e;
    }
    answer.rank_by = "id";
    return answer;
  }
  Evaluator evaluator(objects, regions, viewpoint, options);
  auto d = evaluator.eval(parse.object);
  if (!d.ok()) return d.error();
  const NounPhrase& np = parse.object;
  if (d->items.empty()) {
    if (np.determiner == Determiner::kHowMany) {
      answer.note = d->empty_reason;
      answer.rank_by = "id";
      return answer;
    }
    PhraseError e;
    e.code = ErrorCode::kNotFound;
    e.message = d->empty_reason;
    e.failed_part = d->empty_part;
    return e;
  }
  answer.rank_by = d->rank_by;
  for (const Candidate& c : d->items) {
    RankedObject r;
    r.object = *c.object;
    r.rank_value = c.rank;
    if (viewpoint.position_map) {
      r.distance_m = (c.object->centroid.cast<double>() - *viewpoint.position_map).norm();
    }
    answer.objects.push_back(std::move(r));
  }
  answer.count = answer.objects.size();
  const bool picks_one = np.superlative != Superlative::kNone || np.ordinal > 0;
  answer.ambiguous =
      picks_one ? d->tie
                : np.determiner == Determiner::kThe && !np.plural && answer.objects.size() > 1;
  return answer;
}

Result<PhraseAnswer, PhraseError> answerPhrase(std::string_view phrase,
                                               const std::vector<SemanticObject>& objects,
                                               const std::vector<Region>& regions,
                                               const Viewpoint& viewpoint,
                                               const PhraseOptions& options) {
  std::set<std::string> classes(options.extra_classes.begin(), options.extra_classes.end());
  for (const SemanticObject& o : objects) classes.insert(o.class_name);
  std::vector<std::string> region_names;
  for (const Region& g : regions) region_names.push_back(g.name);
  const Lexicon lexicon(std::vector<std::string>(classes.begin(), classes.end()), region_names);
  auto parsed = parsePhrase(phrase, lexicon);
  if (!parsed.ok()) return parsed.error();
  auto answer = answerParsed(parsed.value(), objects, regions, viewpoint, options);
  if (answer.ok() || parsed->corrections.empty()) return answer;
  // Say how a misspelt word was read: "the tabel" finds no dining table because of that reading.
  PhraseError e = answer.error();
  for (const Correction& c : parsed->corrections) {
    e.message += " (read \"" + c.written + "\" as \"" + c.read_as + "\")";
  }
  return e;
}

}  // namespace semmap
