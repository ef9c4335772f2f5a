#pragma once
// The words the phrase grammar knows: class names (COCO and the session's own), their plurals
// and synonyms, region names and the grammar's own words; the tokenizer; edit distances for
// typos and suggestions.

#include <cstddef>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

namespace semmap {

/// One word of a phrase.
struct Token {
  std::string text;          ///< lower case
  std::size_t offset = 0;    ///< first character in the phrase (bytes)
  std::size_t position = 0;  ///< index among the phrase's words
};

/// Splits a phrase into lower-case words of letters, digits and apostrophes; anything else
/// separates words.
std::vector<Token> tokenizePhrase(std::string_view phrase);

/// Edit distance with adjacent transpositions (optimal string alignment): insertions,
/// deletions, substitutions and swaps of two neighbours each cost 1.
std::size_t editDistance(std::string_view a, std::string_view b);

/// Plural of a lower-case noun or noun phrase (its last word): "cup" -> "cups", "glass" ->
/// "glasses", "knife" -> "knives", "person" -> "people".
std::string pluralOf(std::string_view noun);

/// The synonym table: a word or words -> a COCO class name (sofa -> couch, fridge ->
/// refrigerator, table -> dining table, ...).
const std::vector<std::pair<std::string, std::string>>& classSynonyms();

/// The grammar's own words (determiners, relations, orders, fillers).
const std::set<std::string>& grammarWords();

/// Class and region names, with their plurals and synonyms, for one session.
class Lexicon {
 public:
  /// The COCO names, the given session classes and regions; session classes win over a synonym
  /// spelled the same ("table" is the session's class "table" if it has one).
  Lexicon(const std::vector<std::string>& session_classes,
          const std::vector<std::string>& region_names);

  /// A class name matched in a phrase.
  struct ClassMatch {
    std::string class_name;  ///< canonical
    std::size_t words = 0;   ///< how many words it took
    bool plural = false;     ///< written in the plural
  };
  /// The class name at the start of `words[at..]` (the longest match), or nothing.
  std::optional<ClassMatch> matchClass(const std::vector<Token>& words, std::size_t at) const;

  /// A region name found at the start of `words[at..]` (longest match): its canonical name and
  /// how many words it took.
  std::optional<std::pair<std::string, std::size_t>> matchRegion(const std::vector<Token>& words,
                                                                 std::size_t at) const;

  /// Whether a single word appears in any known name or in the grammar.
  bool knows(const std::string& word) const {
    return own_.words.count(word) > 0 || base_->words.count(word) > 0;
  }

  /// The known words at edit distance exactly 1 from `word`, sorted.
  std::vector<std::string> wordsAtDistance1(const std::string& word) const;

  /// Up to `n` known words closest to `word` (edit distance, then alphabetical).
  std::vector<std::string> closestWords(const std::string& word, std::size_t n) const;

 private:
  struct Entry {
    std::string class_name;
    bool plural = false;
  };
  // Word sequences -> classes and regions, and every single word known.
  struct Tables {
    std::map<std::vector<std::string>, Entry> classes;
    std::map<std::vector<std::string>, std::string> regions;
    std::set<std::string> words;
    std::size_t longest_class = 1;
    std::size_t longest_region = 1;
  };
  static void addClass(Tables& tables, const std::string& phrase, const std::string& class_name,
                       const Tables* below);
  static std::shared_ptr<const Tables> sharedBase();  // COCO, synonyms, grammar: built once

  std::shared_ptr<const Tables> base_;
  Tables own_;  // the session's classes and regions, looked up first
};

}  // namespace semmap
