#include "semmap/language/parser.h"

#include <algorithm>
#include <cctype>
#include <utility>

namespace semmap {

namespace {

constexpr std::size_t kMinCorrectableLength = 4;
constexpr std::size_t kSuggestions = 3;

// Multi-word phrases of the grammar, longest first where one is a prefix of another.
struct RelationWords {
  std::vector<std::string> words;
  RelationKind kind;
};

const std::vector<RelationWords>& relationTable() {
  static const std::vector<RelationWords> kTable = {
      {{"to", "the", "left", "of"}, RelationKind::kLeftOf},
      {{"on", "the", "left", "of"}, RelationKind::kLeftOf},
      {{"to", "the", "right", "of"}, RelationKind::kRightOf},
      {{"on", "the", "right", "of"}, RelationKind::kRightOf},
      {{"in", "front", "of"}, RelationKind::kInFrontOf},
      {{"on", "top", "of"}, RelationKind::kOn},
      {{"inside", "of"}, RelationKind::kInside},
      {{"next", "to"}, RelationKind::kNear},
      {{"close", "to"}, RelationKind::kNear},
      {{"left", "of"}, RelationKind::kLeftOf},
      {{"right", "of"}, RelationKind::kRightOf},
      {{"near"}, RelationKind::kNear},
      {{"beside"}, RelationKind::kNear},
      {{"on"}, RelationKind::kOn},
      {{"under"}, RelationKind::kUnder},
      {{"underneath"}, RelationKind::kUnder},
      {{"beneath"}, RelationKind::kUnder},
      {{"above"}, RelationKind::kAbove},
      {{"over"}, RelationKind::kAbove},
      {{"below"}, RelationKind::kBelow},
      {{"between"}, RelationKind::kBetween},
      {{"behind"}, RelationKind::kBehind},
      {{"in"}, RelationKind::kInside},
      {{"inside"}, RelationKind::kInside},
  };
  return kTable;
}

const std::vector<std::pair<std::vector<std::string>, std::string>>& orderTable() {
  static const std::vector<std::pair<std::vector<std::string>, std::string>> kOrders = {
      {{"bring", "me", "to"}, "bring me to"},
      {{"take", "me", "to"}, "take me to"},
      {{"navigate", "to"}, "navigate to"},
      {{"go", "to"}, "go to"},
      {{"find"}, "find"},
  };
  return kOrders;
}

int ordinalOf(const std::string& w) {
  static const std::vector<std::string> kWords = {"first", "second",  "third",  "fourth", "fifth",
                                                  "sixth", "seventh", "eighth", "ninth",  "tenth"};
  for (std::size_t i = 0; i < kWords.size(); ++i) {
    if (w == kWords[i]) return static_cast<int>(i) + 1;
  }
  // 1st, 2nd, 3rd, 4th, ... 99th
  std::size_t digits = 0;
  while (digits < w.size() && std::isdigit(static_cast<unsigned char>(w[digits])) != 0) ++digits;
  if (digits == 0 || digits > 2 || w.size() != digits + 2) return 0;
  const std::string suffix = w.substr(digits);
  if (suffix != "st" && suffix != "nd" && suffix != "rd" && suffix != "th") return 0;
  const int n = std::stoi(w.substr(0, digits));
  return n >= 1 ? n : 0;
}

Superlative superlativeOf(const std::string& w) {
  if (w == "nearest" || w == "closest") return Superlative::kNearest;
  if (w == "farthest" || w == "furthest") return Superlative::kFarthest;
  if (w == "largest" || w == "biggest") return Superlative::kLargest;
  if (w == "smallest") return Superlative::kSmallest;
  return Superlative::kNone;
}

bool isFiller(const std::string& w) {
  return w == "that" || w == "which" || w == "is" || w == "are" || w == "there";
}

std::string joinWords(const std::vector<Token>& t, std::size_t from, std::size_t n) {
  std::string out;
  for (std::size_t i = from; i < from + n && i < t.size(); ++i) {
    out += (out.empty() ? "" : " ") + t[i].text;
  }
  return out;
}

class Parser {
 public:
  Parser(std::vector<Token> tokens, const Lexicon& lexicon, std::string_view phrase)
      : t_(std::move(tokens)), lex_(lexicon), phrase_size_(phrase.size()) {}

  Result<ParsedPhrase, PhraseError> run() {
    ParsedPhrase out;
    if (t_.empty()) return fail("the phrase has no words", std::nullopt, {});
    if (peek("please")) ++i_;
    for (const auto& [words, name] : orderTable()) {
      if (matches(words)) {
        i_ += words.size();
        out.order = name;
        out.goal = true;
        break;
      }
    }
    // A region alone: "the kitchen", "go to the kitchen".
    {
      std::size_t j = i_;
      if (j < t_.size() && t_[j].text == "the") ++j;
      if (auto region = lex_.matchRegion(t_, j); region && j + region->second == t_.size()) {
        out.targets_region = true;
        out.region = region->first;
        return out;
      }
    }
    auto np = nounPhrase(true);
    if (!np.ok()) return np.error();
    out.object = std::move(np.value());
    while (i_ < t_.size() && isFiller(t_[i_].text)) ++i_;  // "how many chairs are there"
    if (i_ < t_.size()) {
      return fail("did not understand \"" + t_[i_].text + "\" after \"" + joinWords(t_, 0, i_) +
                      "\": expected a relation or the end",
                  i_, expectedAfterNoun());
    }
    return out;
  }

 private:
  std::vector<std::string> expectedAfterNoun() const {
    return {"near",        "on",     "under",   "above",    "below", "between",
            "in front of", "behind", "left of", "right of", "in"};
  }

  bool peek(const char* w) const { return i_ < t_.size() && t_[i_].text == w; }

  bool matches(const std::vector<std::string>& words) const {
    if (i_ + words.size() > t_.size()) return false;
    for (std::size_t k = 0; k < words.size(); ++k) {
      if (t_[i_ + k].text != words[k]) return false;
    }
    return true;
  }

  PhraseError fail(std::string message, std::optional<std::size_t> at,
                   std::vector<std::string> suggestions) const {
    PhraseError e;
    e.code = ErrorCode::kInvalidArgument;
    if (at && *at < t_.size()) {
      e.word = t_[*at].text;
      e.position = *at;
      e.offset = t_[*at].offset;
      message += " (word " + std::to_string(*at + 1) + ", at character " +
                 std::to_string(t_[*at].offset) + ")";
    } else {
      e.position = t_.size();
      e.offset = phrase_size_;
    }
    if (!suggestions.empty()) {
      message += "; expected one of: ";
      for (std::size_t k = 0; k < suggestions.size(); ++k) {
        message += (k ? ", " : "") + suggestions[k];
      }
    }
    e.message = std::move(message);
    e.suggestions = std::move(suggestions);
    return e;
  }

  // A determiner, then ordinal and superlative, then the class, then a postposed superlative
  // or a "from" reference, then relations (each argument takes its own relations first: a
  // modifier belongs to the noun just before it).
  Result<NounPhrase, PhraseError> nounPhrase(bool top) {
    NounPhrase np;
    if (top && matches({"how", "many"})) {
      np.determiner = Determiner::kHowMany;
      i_ += 2;
    } else if (matches({"all", "of", "the"})) {
      np.determiner = Determiner::kAll;
      i_ += 3;
    } else if (matches({"all", "the"})) {
      np.determiner = Determiner::kAll;
      i_ += 2;
    } else if (peek("all") || peek("every")) {
      np.determiner = Determiner::kAll;
      ++i_;
    } else if (peek("the")) {
      np.determiner = Determiner::kThe;
      ++i_;
    } else if (peek("a") || peek("an") || peek("any")) {
      np.determiner = Determiner::kA;
      ++i_;
    }
    if (i_ < t_.size()) {
      if (const int n = ordinalOf(t_[i_].text); n > 0) {
        np.ordinal = n;
        ++i_;
      }
    }
    if (i_ < t_.size()) {
      if (const Superlative s = superlativeOf(t_[i_].text); s != Superlative::kNone) {
        np.superlative = s;
        ++i_;
      }
    }
    if (i_ >= t_.size()) {
      return fail("the phrase ends where a class name was expected", std::nullopt,
                  {"a class name such as cup, chair, dining table"});
    }
    const auto cls = lex_.matchClass(t_, i_);
    if (!cls) {
      if (auto region = lex_.matchRegion(t_, i_)) {
        return fail("\"" + region->first + "\" is a region, not an object: say \"in the " +
                        region->first + "\"",
                    i_, {});
      }
      return fail("expected a class name, got \"" + t_[i_].text + "\"", i_,
                  {"a class name such as cup, chair, dining table"});
    }
    np.head_class = cls->class_name;
    np.head_words = joinWords(t_, i_, cls->words);
    np.position = i_;
    np.plural = cls->plural;
    i_ += cls->words;

    // "the cup nearest to the tv", "the chair closest to the door".
    if (np.superlative == Superlative::kNone && i_ < t_.size()) {
      const Superlative s = superlativeOf(t_[i_].text);
      if ((s == Superlative::kNearest || s == Superlative::kFarthest) && i_ + 1 < t_.size() &&
          (t_[i_ + 1].text == "to" || t_[i_ + 1].text == "from")) {
        np.superlative = s;
        ++i_;
      }
    }
    const bool ranks_by_distance = np.superlative == Superlative::kNearest ||
                                   np.superlative == Superlative::kFarthest ||
                                   (np.ordinal > 0 && np.superlative == Superlative::kNone);
    if (ranks_by_distance && (peek("from") || peek("to"))) {
      ++i_;
      auto ref = nounPhrase(false);
      if (!ref.ok()) return ref.error();
      np.reference.push_back(std::move(ref.value()));
    }

    while (i_ < t_.size()) {
      const std::size_t start = i_;
      while (i_ < t_.size() && isFiller(t_[i_].text)) ++i_;
      const RelationWords* rel = nullptr;
      for (const auto& r : relationTable()) {
        if (matches(r.words)) {
          rel = &r;
          break;
        }
      }
      if (rel == nullptr) {
        i_ = start;
        break;
      }
      Relation relation;
      relation.kind = rel->kind;
      relation.words = joinWords(t_, i_, rel->words.size());
      i_ += rel->words.size();
      if (relation.kind == RelationKind::kInside) {
        std::size_t j = i_;
        if (j < t_.size() && t_[j].text == "the") ++j;
        if (auto region = lex_.matchRegion(t_, j)) {
          relation.kind = RelationKind::kInRegion;
          relation.region = region->first;
          i_ = j + region->second;
          np.relations.push_back(std::move(relation));
          continue;
        }
      }
      auto arg = nounPhrase(false);
      if (!arg.ok()) return arg.error();
      relation.objects.push_back(std::move(arg.value()));
      if (relation.kind == RelationKind::kBetween) {
        if (!peek("and")) {
          return fail("\"between\" needs two objects: \"between A and B\"",
                      i_ < t_.size() ? std::optional<std::size_t>(i_) : std::nullopt, {"and"});
        }
        ++i_;
        auto second = nounPhrase(false);
        if (!second.ok()) return second.error();
        relation.objects.push_back(std::move(second.value()));
      }
      const bool directional =
          relation.kind == RelationKind::kInFrontOf || relation.kind == RelationKind::kBehind ||
          relation.kind == RelationKind::kLeftOf || relation.kind == RelationKind::kRightOf;
      if (directional) {
        std::size_t skip = 0;
        if (matches({"as", "seen", "from"})) skip = 3;
        if (matches({"seen", "from"}) || matches({"viewed", "from"})) skip = 2;
        if (skip > 0) {
          i_ += skip;
          auto viewer = nounPhrase(false);
          if (!viewer.ok()) return viewer.error();
          relation.seen_from.push_back(std::move(viewer.value()));
        }
      }
      np.relations.push_back(std::move(relation));
    }
    return np;
  }

  std::vector<Token> t_;
  const Lexicon& lex_;
  std::size_t phrase_size_ = 0;
  std::size_t i_ = 0;
};

}  // namespace

Result<ParsedPhrase, PhraseError> parsePhrase(std::string_view phrase, const Lexicon& lexicon) {
  std::vector<Token> tokens = tokenizePhrase(phrase);
  std::vector<Correction> corrections;
  for (Token& t : tokens) {
    if (lexicon.knows(t.text) || ordinalOf(t.text) > 0) continue;
    const std::vector<std::string> near = t.text.size() >= kMinCorrectableLength
                                              ? lexicon.wordsAtDistance1(t.text)
                                              : std::vector<std::string>{};
    if (near.size() == 1 && corrections.empty()) {
      corrections.push_back(Correction{t.text, near.front(), t.position});
      t.text = near.front();
      continue;
    }
    PhraseError e;
    e.code = ErrorCode::kInvalidArgument;
    e.word = t.text;
    e.position = t.position;
    e.offset = t.offset;
    e.suggestions = near.size() > 1 ? near : lexicon.closestWords(t.text, kSuggestions);
    e.message = "unknown word \"" + t.text + "\" (word " + std::to_string(t.position + 1) +
                ", at character " + std::to_string(t.offset) + ")";
    if (near.size() > 1) {
      e.message += ": it is one letter from several known words";
    } else if (!corrections.empty() && near.size() == 1) {
      e.message += ": only one typo is corrected per phrase, and \"" + corrections.front().written +
                   "\" already was";
    }
    e.message += "; closest known words: ";
    for (std::size_t k = 0; k < e.suggestions.size(); ++k) {
      e.message += (k ? ", " : "") + e.suggestions[k];
    }
    return e;
  }
  Parser parser(std::move(tokens), lexicon, phrase);
  auto parsed = parser.run();
  if (!parsed.ok()) return parsed.error();
  parsed->corrections = std::move(corrections);
  return parsed;
}

}  // namespace semmap
