#pragma once
// Answers a phrase over a session's objects and regions: the library's entry point for
// "the cup on the table", "how many chairs are in the kitchen", "go to the kitchen".

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "semmap/core/result.h"
#include "semmap/language/phrase.h"
#include "semmap/language/region.h"
#include "semmap/language/relations.h"
#include "semmap/mapping/objects.h"

namespace semmap {

/// Where the phrase is spoken from: the robot's last pose or a given point (map frame, m).
/// nearest/farthest, ordinals and the directional relations need it unless the phrase names
/// its own reference ("from the door", "as seen from the sofa").
struct Viewpoint {
  std::optional<Eigen::Vector3d> position_map;  ///< map frame, m; empty = no viewpoint

  /// No viewpoint.
  static Viewpoint none() { return Viewpoint{}; }
  /// A point in the map frame (m).
  static Viewpoint at(const Eigen::Vector3d& p_map) { return Viewpoint{p_map}; }
  /// The position of a pose T_map_base (the robot's last pose).
  static Viewpoint fromPose(const Eigen::Isometry3d& T_map_base) {
    return Viewpoint{T_map_base.translation()};
  }
};

/// How phrases are answered.
struct PhraseOptions {
  RelationOptions relations;
  /// Two rank values within this are a tie (m or m^3): "the nearest" of two at equal distance
  /// answers both, marked ambiguous.
  double tie_tolerance = 1e-6;
  /// Class names known besides COCO's and the objects' own (the session's configured classes).
  std::vector<std::string> extra_classes;
};

/// One answered object.
struct RankedObject {
  SemanticObject object;
  /// What it was ranked by (see PhraseAnswer::rank_by): a distance (m), a volume (m^3) or the
  /// sum of its relations' measures (m).
  double rank_value = 0.0;
  std::optional<double> distance_m;  ///< centroid distance from the viewpoint, when there is one
};

/// The answer to a phrase.
struct PhraseAnswer {
  ParsedPhrase parse;
  std::string reading;  ///< describeParse(parse)
  /// The objects the phrase denotes, best first (empty for a region and for "how many" of none).
  std::vector<RankedObject> objects;
  /// What objects are ranked by: "distance_m", "volume_m3", "relation_m" (sum of the relations'
  /// measures, then distance from the viewpoint, then id) or "id".
  std::string rank_by;
  std::optional<Region> region;  ///< the region the phrase names ("go to the kitchen")
  /// "the" (or a superlative) met several equally good candidates: all are answered.
  bool ambiguous = false;
  std::size_t count = 0;  ///< how many objects the phrase denotes (the answer to "how many")
  bool goal = false;      ///< an order ("go to X"): the first object or the region is the goal
  /// For "how many" of none: which part found nothing. Otherwise empty.
  std::string note;
};

/// Parses `phrase` and answers it over `objects` and `regions` from `viewpoint`. Errors: a word
/// or construct not understood, or invalid regions, are kInvalidArgument (with the word, its
/// position and the closest known words); a superlative, ordinal or direction without a
/// viewpoint or reference is kInvalidArgument; a phrase that denotes nothing is kNotFound,
/// saying which part found nothing ("there are cups, but none on a dining table").
Result<PhraseAnswer, PhraseError> answerPhrase(std::string_view phrase,
                                               const std::vector<SemanticObject>& objects,
                                               const std::vector<Region>& regions,
                                               const Viewpoint& viewpoint,
                                               const PhraseOptions& options = {});

/// Answers an already parsed phrase (parsePhrase with a Lexicon of the same classes and
/// regions); the same errors, but for the words.
Result<PhraseAnswer, PhraseError> answerParsed(const ParsedPhrase& parse,
                                               const std::vector<SemanticObject>& objects,
                                               const std::vector<Region>& regions,
                                               const Viewpoint& viewpoint,
                                               const PhraseOptions& options = {});

}  // namespace semmap
