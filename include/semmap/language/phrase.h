#pragma once
// The parse of a phrase ("the cup on the table in the kitchen"): what the grammar read, as
// plain structs, so that a person (or the API's JSON form) can see how the phrase was understood.

#include <cstddef>
#include <string>
#include <vector>

#include "semmap/core/result.h"

namespace semmap {

/// How many objects a noun phrase asks for.
enum class Determiner {
  kNone,     ///< bare noun: "cup" reads as "a cup", "cups" as "all cups"
  kThe,      ///< "the": one object; several candidates are all answered, marked ambiguous
  kA,        ///< "a", "an", "any": any one, best first
  kAll,      ///< "all", "every": every match (so does "the" before a plural)
  kHowMany,  ///< "how many": every match and their count (zero is an answer)
};

/// A ranking that picks one object ("the nearest", "the second largest").
enum class Superlative {
  kNone,
  kNearest,   ///< smallest centroid distance from the reference point
  kFarthest,  ///< largest centroid distance from the reference point
  kLargest,   ///< largest box volume
  kSmallest,  ///< smallest box volume
};

/// A relation between the head of a noun phrase and its arguments; definitions in README.md,
/// "Goals in words", and in relations.h.
enum class RelationKind {
  kNear,       ///< near, next to, beside, close to
  kOn,         ///< on, on top of: supported by
  kUnder,      ///< under, underneath, beneath: below the top, inside the footprint
  kAbove,      ///< above, over
  kBelow,      ///< below
  kBetween,    ///< between A and B
  kInFrontOf,  ///< in front of, from a viewer
  kBehind,     ///< behind, from a viewer
  kLeftOf,     ///< left of, to the left of, from a viewer
  kRightOf,    ///< right of, to the right of, from a viewer
  kInRegion,   ///< in / inside REGION
  kInside,     ///< in / inside an object: centroid within its box
};

struct Relation;

/// A noun phrase: a head class with its determiner, ranking and relations.
struct NounPhrase {
  std::string head_class;    ///< canonical class name ("dining table")
  std::string head_words;    ///< the words as written ("tables")
  std::size_t position = 0;  ///< index of the head's first word in the phrase
  bool plural = false;
  Determiner determiner = Determiner::kNone;
  Superlative superlative = Superlative::kNone;
  int ordinal = 0;  ///< 0 = none, 1 = first, 2 = second, ...
  /// 0 or 1 phrases: the reference of nearest/farthest/ordinal ("from the door"); without it,
  /// the viewpoint.
  std::vector<NounPhrase> reference;
  std::vector<Relation> relations;  ///< all must hold, in the order written
};

/// One relation of a noun phrase and its arguments.
struct Relation {
  RelationKind kind = RelationKind::kNear;
  std::string words;                  ///< as written: "next to", "on top of"
  std::vector<NounPhrase> objects;    ///< 1 argument, 2 for between, 0 for kInRegion
  std::string region;                 ///< kInRegion: the region's name
  std::vector<NounPhrase> seen_from;  ///< 0 or 1: the viewer of a directional relation
};

/// A word read as another one (a typo within edit distance 1).
struct Correction {
  std::string written;
  std::string read_as;
  std::size_t position = 0;  ///< index of the word in the phrase
};

/// The whole phrase as read.
struct ParsedPhrase {
  std::string order;  ///< "go to", "bring me to", "take me to", "navigate to", "find" or empty
  bool goal = false;  ///< an order: the answer is a place to go to
  bool targets_region = false;  ///< the phrase names a region ("go to the kitchen")
  std::string region;           ///< that region's name
  NounPhrase object;            ///< the noun phrase, when !targets_region
  std::vector<Correction> corrections;
};

/// Why a phrase got no answer: the code (kInvalidArgument for a word or a construct not
/// understood, kNotFound when the phrase denotes nothing) and a message for the person who wrote
/// it, with the details a client may show.
struct PhraseError {
  ErrorCode code = ErrorCode::kInvalidArgument;
  std::string message;
  std::string word;          ///< the word not understood (empty when not a word's fault)
  std::size_t position = 0;  ///< its index among the phrase's words (0 = first)
  std::size_t offset = 0;    ///< its first character in the phrase (bytes)
  std::vector<std::string> suggestions;  ///< closest known words, closest first
  std::string failed_part;               ///< kNotFound: the part of the parse that found nothing
  /// The same as a plain Error (code and message).
  Error toError() const { return Error{code, message}; }
};

/// Stable lower-case names for the enums ("the", "how many", "nearest", "next to"...), as the
/// JSON form of the parse should spell them.
const char* determinerName(Determiner d);
const char* superlativeName(Superlative s);
const char* relationName(RelationKind k);

/// A one-line bracketed reading of the parse, e.g.
/// `find: the cup [on: a dining table [in region: kitchen]]`.
std::string describeParse(const ParsedPhrase& parse);

/// The same for one noun phrase.
std::string describeNounPhrase(const NounPhrase& np);

}  // namespace semmap
