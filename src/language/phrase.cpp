#include "semmap/language/phrase.h"

namespace semmap {

const char* determinerName(Determiner d) {
  switch (d) {
    case Determiner::kNone:
      return "none";
    case Determiner::kThe:
      return "the";
    case Determiner::kA:
      return "a";
    case Determiner::kAll:
      return "all";
    case Determiner::kHowMany:
      return "how many";
  }
  return "none";
}

const char* superlativeName(Superlative s) {
  switch (s) {
    case Superlative::kNone:
      return "none";
    case Superlative::kNearest:
      return "nearest";
    case Superlative::kFarthest:
      return "farthest";
    case Superlative::kLargest:
      return "largest";
    case Superlative::kSmallest:
      return "smallest";
  }
  return "none";
}

const char* relationName(RelationKind k) {
  switch (k) {
    case RelationKind::kNear:
      return "near";
    case RelationKind::kOn:
      return "on";
    case RelationKind::kUnder:
      return "under";
    case RelationKind::kAbove:
      return "above";
    case RelationKind::kBelow:
      return "below";
    case RelationKind::kBetween:
      return "between";
    case RelationKind::kInFrontOf:
      return "in front of";
    case RelationKind::kBehind:
      return "behind";
    case RelationKind::kLeftOf:
      return "left of";
    case RelationKind::kRightOf:
      return "right of";
    case RelationKind::kInRegion:
      return "in region";
    case RelationKind::kInside:
      return "inside";
  }
  return "near";
}

std::string describeNounPhrase(const NounPhrase& np) {
  std::string out = determinerName(np.determiner);
  if (np.determiner == Determiner::kNone) out.clear();
  auto add = [&](const std::string& w) { out += (out.empty() ? "" : " ") + w; };
  if (np.ordinal > 0) add("#" + std::to_string(np.ordinal));
  if (np.superlative != Superlative::kNone) add(superlativeName(np.superlative));
  add(np.head_class + (np.plural ? " (plural)" : ""));
  if (!np.reference.empty()) add("{from: " + describeNounPhrase(np.reference.front()) + "}");
  for (const Relation& r : np.relations) {
    std::string inner = std::string(relationName(r.kind)) + ":";
    if (r.kind == RelationKind::kInRegion) inner += " " + r.region;
    for (std::size_t k = 0; k < r.objects.size(); ++k) {
      inner += (k ? " and " : " ") + describeNounPhrase(r.objects[k]);
    }
    if (!r.seen_from.empty()) inner += " {seen from: " + describeNounPhrase(r.seen_from[0]) + "}";
    add("[" + inner + "]");
  }
  return out;
}

std::string describeParse(const ParsedPhrase& parse) {
  std::string out = parse.order.empty() ? "" : parse.order + ": ";
  if (parse.targets_region) return out + "region " + parse.region;
  return out + describeNounPhrase(parse.object);
}

}  // namespace semmap
