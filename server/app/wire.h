#pragma once
// The mapping library's results in the API's wire forms (proto/): the one place where the
// server turns its own types into answers.

#include <vector>

#include "semmap/language/answer.h"
#include "semmap/language/region.h"
#include "semmap/localization/localize.h"
#include "semmap/mapping/objects.h"
#include "semmap/mapping/session.h"
#include "semmap/proto/frame.h"
#include "semmap/proto/language.h"
#include "semmap/proto/localize.h"
#include "semmap/proto/query.h"

namespace semmap::server {

proto::Object objectOf(const SemanticObject& o);
std::vector<proto::Object> objectsOf(const std::vector<SemanticObject>& objects);
/// The detections, fusion statistics and sensor pose of a fused frame; times and counters are
/// the caller's.
proto::FrameAnswer frameAnswerOf(const FrameResult& r, double stamp_s);

proto::Region regionOf(const Region& r);
Region regionOf(const proto::Region& r);
std::vector<proto::Region> regionsOf(const std::vector<Region>& regions);
/// The answer of `phrase` with its parse.
proto::PhraseAnswer phraseAnswerOf(const PhraseAnswer& a, const std::string& phrase);
/// What the error says about the phrase's words, or the part that found nothing.
proto::PhraseProblem phraseProblemOf(const PhraseError& e);

proto::Localization localizationOf(const LocalizeAnswer& a);
/// The prior of the `prior` part.
PosePrior priorOf(const proto::LocalizePrior& p);

}  // namespace semmap::server
