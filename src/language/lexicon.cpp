#include "semmap/language/lexicon.h"

#include <algorithm>
#include <cctype>
#include <sstream>

#include "semmap/core/class_registry.h"

namespace semmap {

namespace {

std::vector<std::string> splitWords(const std::string& name) {
  std::vector<std::string> out;
  std::istringstream in(name);
  for (std::string w; in >> w;) out.push_back(w);
  return out;
}

bool isVowel(char c) { return c == 'a' || c == 'e' || c == 'i' || c == 'o' || c == 'u'; }

std::string pluralOfWord(const std::string& w) {
  static const std::map<std::string, std::string> kIrregular = {
      {"person", "people"}, {"knife", "knives"},      {"mouse", "mice"},     {"sheep", "sheep"},
      {"skis", "skis"},     {"scissors", "scissors"}, {"shelf", "shelves"},  {"man", "men"},
      {"woman", "women"},   {"child", "children"},    {"luggage", "luggage"}};
  if (auto it = kIrregular.find(w); it != kIrregular.end()) return it->second;
  const auto ends = [&](const char* s) {
    const std::string_view e(s);
    return w.size() >= e.size() && w.compare(w.size() - e.size(), e.size(), e) == 0;
  };
  if (ends("s") || ends("x") || ends("z") || ends("ch") || ends("sh")) return w + "es";
  if (w.size() >= 2 && w.back() == 'y' && !isVowel(w[w.size() - 2])) {
    return w.substr(0, w.size() - 1) + "ies";
  }
  return w + "s";
}

}  // namespace

std::vector<Token> tokenizePhrase(std::string_view phrase) {
  std::vector<Token> out;
  std::size_t i = 0;
  while (i < phrase.size()) {
    const auto c = static_cast<unsigned char>(phrase[i]);
    if (std::isalnum(c) == 0 && c != '\'') {
      ++i;
      continue;
    }
    Token t;
    t.offset = i;
    t.position = out.size();
    while (i < phrase.size() &&
           (std::isalnum(static_cast<unsigned char>(phrase[i])) != 0 || phrase[i] == '\'')) {
      t.text.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(phrase[i]))));
      ++i;
    }
    out.push_back(std::move(t));
  }
  return out;
}

std::size_t editDistance(std::string_view a, std::string_view b) {
  const std::size_t n = a.size(), m = b.size();
  // Three rows: the previous two and the current one (the swap looks two rows back).
  std::vector<std::size_t> prev2(m + 1), prev(m + 1), cur(m + 1);
  for (std::size_t j = 0; j <= m; ++j) prev[j] = j;
  for (std::size_t i = 1; i <= n; ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= m; ++j) {
      const std::size_t cost = a[i - 1] == b[j - 1] ? 0 : 1;
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + cost});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) {
        cur[j] = std::min(cur[j], prev2[j - 2] + 1);
      }
    }
    prev2.swap(prev);
    prev.swap(cur);
  }
  return prev[m];
}

std::string pluralOf(std::string_view noun) {
  std::vector<std::string> words = splitWords(std::string(noun));
  if (words.empty()) return std::string(noun);
  words.back() = pluralOfWord(words.back());
  std::string out;
  for (const auto& w : words) out += (out.empty() ? "" : " ") + w;
  return out;
}

const std::vector<std::pair<std::string, std::string>>& classSynonyms() {
  static const std::vector<std::pair<std::string, std::string>> kSynonyms = {
      {"sofa", "couch"},
      {"settee", "couch"},
      {"television", "tv"},
      {"monitor", "tv"},
      {"tv monitor", "tv"},
      {"screen", "tv"},
      {"fridge", "refrigerator"},
      {"table", "dining table"},
      {"mug", "cup"},
      {"phone", "cell phone"},
      {"cellphone", "cell phone"},
      {"mobile phone", "cell phone"},
      {"smartphone", "cell phone"},
      {"plant", "potted plant"},
      {"houseplant", "potted plant"},
      {"bike", "bicycle"},
      {"motorbike", "motorcycle"},
      {"aeroplane", "airplane"},
      {"plane", "airplane"},
      {"ball", "sports ball"},
      {"doughnut", "donut"},
      {"hairdryer", "hair drier"},
      {"hair dryer", "hair drier"},
      {"stove", "oven"},
      {"cooker", "oven"},
      {"teddy", "teddy bear"},
      {"luggage", "suitcase"},
      {"picture", "picture frame"},
      {"painting", "picture frame"},
      {"cupboard", "cabinet"},
      {"remote control", "remote"},
      {"sofa bed", "couch"},
      {"man", "person"},
      {"woman", "person"},
      {"bag", "handbag"},
      {"glass", "wine glass"},
  };
  return kSynonyms;
}

const std::set<std::string>& grammarWords() {
  static const std::set<std::string> kWords = {
      "the",   "a",       "an",         "any",      "all",      "every",   "how",     "many",
      "of",    "nearest", "closest",    "farthest", "furthest", "largest", "biggest", "smallest",
      "first", "second",  "third",      "fourth",   "fifth",    "sixth",   "seventh", "eighth",
      "ninth", "tenth",   "near",       "next",     "to",       "beside",  "close",   "on",
      "top",   "under",   "underneath", "beneath",  "above",    "over",    "below",   "between",
      "and",   "in",      "front",      "behind",   "left",     "right",   "inside",  "as",
      "seen",  "viewed",  "from",       "go",       "bring",    "me",      "take",    "navigate",
      "find",  "that",    "which",      "is",       "are",      "there",   "please"};
  return kWords;
}

void Lexicon::addClass(Tables& t, const std::string& phrase, const std::string& class_name,
                       const Tables* below) {
  const std::vector<std::string> singular = splitWords(phrase);
  const std::vector<std::string> plural = splitWords(pluralOf(phrase));
  if (singular.empty()) return;
  // A plural spelled like another class's singular ("skis") stays that class's.
  const auto singularIn = [&](const Tables& in) {
    auto it = in.classes.find(plural);
    return it != in.classes.end() && !it->second.plural;
  };
  if (plural != singular && !singularIn(t) && (below == nullptr || !singularIn(*below))) {
    t.classes[plural] = Entry{class_name, true};
  }
  t.classes[singular] = Entry{class_name, false};
  for (const auto& w : singular) t.words.insert(w);
  for (const auto& w : plural) t.words.insert(w);
  t.longest_class = std::max(t.longest_class, singular.size());
}

std::shared_ptr<const Lexicon::Tables> Lexicon::sharedBase() {
  static const std::shared_ptr<const Tables> kBase = [] {
    auto t = std::make_shared<Tables>();
    for (const auto& [word, cls] : classSynonyms()) addClass(*t, word, cls, nullptr);
    for (const auto& name : cocoClassNames()) addClass(*t, name, name, nullptr);
    t->words.insert(grammarWords().begin(), grammarWords().end());
    return std::shared_ptr<const Tables>(std::move(t));
  }();
  return kBase;
}

Lexicon::Lexicon(const std::vector<std::string>& session_classes,
                 const std::vector<std::string>& region_names)
    : base_(sharedBase()) {
  for (const auto& name : session_classes) {
    const std::string canonical = normalizeClassName(name);
    if (!canonical.empty()) addClass(own_, canonical, canonical, base_.get());
  }
  for (const auto& name : region_names) {
    const std::string canonical = normalizeClassName(name);
    const std::vector<std::string> words = splitWords(canonical);
    if (words.empty()) continue;
    own_.regions[words] = canonical;
    for (const auto& w : words) own_.words.insert(w);
    own_.longest_region = std::max(own_.longest_region, words.size());
  }
}

std::optional<Lexicon::ClassMatch> Lexicon::matchClass(const std::vector<Token>& words,
                                                       std::size_t at) const {
  const std::size_t longest = std::max(own_.longest_class, base_->longest_class);
  const std::size_t most = std::min(longest, words.size() - std::min(at, words.size()));
  for (std::size_t n = most; n >= 1; --n) {
    std::vector<std::string> key;
    for (std::size_t i = 0; i < n; ++i) key.push_back(words[at + i].text);
    for (const Tables* t : {&own_, base_.get()}) {
      if (auto it = t->classes.find(key); it != t->classes.end()) {
        return ClassMatch{it->second.class_name, n, it->second.plural};
      }
    }
  }
  return std::nullopt;
}

std::optional<std::pair<std::string, std::size_t>> Lexicon::matchRegion(
    const std::vector<Token>& words, std::size_t at) const {
  const std::size_t most = std::min(own_.longest_region, words.size() - std::min(at, words.size()));
  for (std::size_t n = most; n >= 1; --n) {
    std::vector<std::string> key;
    for (std::size_t i = 0; i < n; ++i) key.push_back(words[at + i].text);
    if (auto it = own_.regions.find(key); it != own_.regions.end()) {
      return std::make_pair(it->second, n);
    }
  }
  return std::nullopt;
}

std::vector<std::string> Lexicon::wordsAtDistance1(const std::string& word) const {
  std::set<std::string> out;
  for (const Tables* t : {&own_, base_.get()}) {
    for (const auto& w : t->words) {
      const std::size_t diff =
          w.size() > word.size() ? w.size() - word.size() : word.size() - w.size();
      if (diff <= 1 && editDistance(w, word) == 1) out.insert(w);
    }
  }
  return std::vector<std::string>(out.begin(), out.end());
}

std::vector<std::string> Lexicon::closestWords(const std::string& word, std::size_t n) const {
  std::set<std::pair<std::size_t, std::string>> scored;
  for (const Tables* t : {&own_, base_.get()}) {
    for (const auto& w : t->words) scored.emplace(editDistance(w, word), w);
  }
  std::vector<std::string> out;
  for (auto it = scored.begin(); it != scored.end() && out.size() < n; ++it) {
    out.push_back(it->second);
  }
  return out;
}

}  // namespace semmap
