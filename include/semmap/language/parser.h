#pragma once
// The phrase grammar (no model): orders, determiners, superlatives and ordinals, class names,
// relations with their arguments, regions, nesting. The grammar is in README.md, "Goals in
// words".

#include <string_view>

#include "semmap/core/result.h"
#include "semmap/language/lexicon.h"
#include "semmap/language/phrase.h"

namespace semmap {

/// Parses a phrase with the session's lexicon. A word that is not known and is not one edit
/// from exactly one known word (words of 4 letters or more; at most one such correction per
/// phrase), or a known word where the grammar expects another, is kInvalidArgument with the
/// word, its position and the closest known (or the expected) words.
Result<ParsedPhrase, PhraseError> parsePhrase(std::string_view phrase, const Lexicon& lexicon);

}  // namespace semmap
