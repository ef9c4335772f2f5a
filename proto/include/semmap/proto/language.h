#pragma once
// Goals in words on the wire: a session's named regions, the answer of a phrase with its parse
// ("the cup on the table in the kitchen"), and what an error says about the phrase's words.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "semmap/proto/json.h"
#include "semmap/proto/query.h"

namespace semmap::proto {

/// At most this many regions per session, and vertices per region.
inline constexpr std::size_t kMaxRegions = 256;
inline constexpr std::size_t kMaxRegionVertices = 1024;

/// A named region: a polygon in the map frame's x-y plane (m), optionally between a floor and a
/// ceiling height (map z, m).
struct Region {
  std::string name;
  std::vector<Eigen::Vector2d> polygon;  ///< vertices in order, not closed
  std::optional<double> floor_z_m;
  std::optional<double> ceiling_z_m;
};
json toJson(const Region& r);
/// The shape only: a string name, finite vertices, finite heights. The geometry (three
/// vertices, a positive area, no crossing edges, unique names) is the server's to check.
Status fromJson(const json& j, Region& out);

/// PUT and GET /v1/sessions/{id}/regions.
struct RegionList {
  std::vector<Region> regions;
};
json toJson(const RegionList& l);
/// At most kMaxRegions regions of at most kMaxRegionVertices vertices each.
Status fromJson(const json& j, RegionList& out);

struct PhraseRelation;

/// A noun phrase as read: its head class, determiner, ranking and relations.
struct NounPhrase {
  std::string head_class;  ///< canonical ("dining table")
  std::string head_words;  ///< as written ("tables")
  std::size_t position = 0;
  bool plural = false;
  std::string determiner = "none";        ///< "none", "the", "a", "all", "how many"
  std::string superlative = "none";       ///< "none", "nearest", "farthest", "largest", "smallest"
  int ordinal = 0;                        ///< 0 = none, 2 = "the second ..."
  std::vector<NounPhrase> reference;      ///< 0 or 1: "from the door"
  std::vector<PhraseRelation> relations;  ///< all hold, in the order written
};

/// One relation of a noun phrase and its arguments.
struct PhraseRelation {
  std::string relation;               ///< "near", "on", "between", "in region", ...
  std::string words;                  ///< as written: "next to"
  std::vector<NounPhrase> objects;    ///< 1 argument, 2 for between, 0 for "in region"
  std::string region;                 ///< "in region": its name
  std::vector<NounPhrase> seen_from;  ///< 0 or 1: the viewer of a directional relation
};

/// A word read as another one.
struct PhraseCorrection {
  std::string written;
  std::string read_as;
  std::size_t position = 0;
};

/// The whole phrase as read.
struct PhraseParse {
  std::string order;  ///< "go to", "find", ... or empty
  bool goal = false;
  bool targets_region = false;
  std::string region;
  std::optional<NounPhrase> object;  ///< absent when the phrase names a region
  std::vector<PhraseCorrection> corrections;
};

/// One object a phrase denotes.
struct RankedObject {
  Object object;
  double rank_value = 0.0;  ///< what rank_by names
  std::optional<double> distance_m;
};

/// GET .../query?q=PHRASE.
struct PhraseAnswer {
  std::string phrase;
  std::string reading;  ///< one line: `find: the cup [on: a dining table]`
  PhraseParse parse;
  std::vector<RankedObject> objects;  ///< best first
  std::string rank_by;                ///< "distance_m", "volume_m3", "relation_m" or "id"
  std::optional<Region> region;       ///< the region the phrase names
  bool ambiguous = false;             ///< "the" met several equally good candidates
  std::size_t count = 0;              ///< how many objects the phrase denotes
  bool goal = false;                  ///< an order ("go to X")
  std::string note;                   ///< "how many" of none: which part found nothing
};
json toJson(const PhraseAnswer& a);
Status fromJson(const json& j, PhraseAnswer& out);

/// GET .../goal?q=PHRASE: a goal next to the phrase's first object, or inside its region.
struct PhraseGoal {
  Goal goal;  ///< object is empty for a region goal
  std::optional<Region> region;
  PhraseAnswer query;
};
json toJson(const PhraseGoal& g);
Status fromJson(const json& j, PhraseGoal& out);

/// What an error about a phrase adds to the error body: the word not understood with its
/// position and the closest known words, or the part of the parse that found nothing.
struct PhraseProblem {
  std::string word;
  std::size_t position = 0;  ///< index among the phrase's words
  std::size_t offset = 0;    ///< first byte in the phrase
  std::vector<std::string> suggestions;
  std::string failed_part;
};
json toJson(const PhraseProblem& p);
Status fromJson(const json& j, PhraseProblem& out);

}  // namespace semmap::proto
