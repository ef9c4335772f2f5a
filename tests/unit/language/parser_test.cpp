#include "semmap/language/parser.h"

#include <gtest/gtest.h>

using namespace semmap;

namespace {

Lexicon demoLexicon() {
  return Lexicon({"cabinet", "box", "picture frame"}, {"kitchen", "living room"});
}

ParsedPhrase parseOk(const std::string& phrase) {
  auto p = parsePhrase(phrase, demoLexicon());
  EXPECT_TRUE(p.ok()) << phrase << ": " << (p.ok() ? "" : p.error().message);
  return p.ok() ? p.value() : ParsedPhrase{};
}

}  // namespace

TEST(Lexicon, TokensCarryTheirPositionAndOffsetInLowerCase) {
  const auto t = tokenizePhrase("  The CUP, on  the table?");
  ASSERT_EQ(t.size(), 5u);
  EXPECT_EQ(t[0].text, "the");
  EXPECT_EQ(t[1].text, "cup");
  EXPECT_EQ(t[1].offset, 6u);
  EXPECT_EQ(t[2].position, 2u);
  EXPECT_EQ(t[2].offset, 11u);
  EXPECT_EQ(t[4].text, "table");
}

TEST(Lexicon, EditDistanceCountsASwapOfNeighboursAsOne) {
  EXPECT_EQ(editDistance("cup", "cup"), 0u);
  EXPECT_EQ(editDistance("cup", "cpu"), 1u);
  EXPECT_EQ(editDistance("bottle", "bottel"), 1u);
  EXPECT_EQ(editDistance("oven", "ovens"), 1u);
  EXPECT_EQ(editDistance("kitten", "sitting"), 3u);
  EXPECT_EQ(editDistance("", "abc"), 3u);
}

TEST(Lexicon, PluralsFollowEnglishSpelling) {
  EXPECT_EQ(pluralOf("cup"), "cups");
  EXPECT_EQ(pluralOf("box"), "boxes");
  EXPECT_EQ(pluralOf("bus"), "buses");
  EXPECT_EQ(pluralOf("couch"), "couches");
  EXPECT_EQ(pluralOf("wine glass"), "wine glasses");
  EXPECT_EQ(pluralOf("knife"), "knives");
  EXPECT_EQ(pluralOf("person"), "people");
  EXPECT_EQ(pluralOf("teddy"), "teddies");
  EXPECT_EQ(pluralOf("dining table"), "dining tables");
}

TEST(Lexicon, ClassesAreMatchedLongestFirstWithPluralsAndSynonyms) {
  const Lexicon lex = demoLexicon();
  auto match = [&](const std::string& s) { return lex.matchClass(tokenizePhrase(s), 0); };
  ASSERT_TRUE(match("dining tables"));
  EXPECT_EQ(match("dining tables")->class_name, "dining table");
  EXPECT_EQ(match("dining tables")->words, 2u);
  EXPECT_TRUE(match("dining tables")->plural);
  EXPECT_EQ(match("sofas")->class_name, "couch");
  EXPECT_EQ(match("fridge")->class_name, "refrigerator");
  EXPECT_EQ(match("table")->class_name, "dining table");
  EXPECT_EQ(match("picture frames")->class_name, "picture frame");
  EXPECT_FALSE(match("kitchen"));
  // A session's own class wins over a synonym spelled the same.
  const Lexicon own({"table"}, {});
  EXPECT_EQ(own.matchClass(tokenizePhrase("table"), 0)->class_name, "table");
  ASSERT_TRUE(lex.matchRegion(tokenizePhrase("living room"), 0));
  EXPECT_EQ(lex.matchRegion(tokenizePhrase("living room"), 0)->second, 2u);
}

TEST(Parser, NestingAttachesEachModifierToTheNounBeforeIt) {
  const ParsedPhrase p = parseOk("the cup on the table near the tv in the kitchen");
  ASSERT_FALSE(p.targets_region);
  EXPECT_EQ(p.object.head_class, "cup");
  EXPECT_EQ(p.object.determiner, Determiner::kThe);
  ASSERT_EQ(p.object.relations.size(), 1u);
  const Relation& on = p.object.relations[0];
  EXPECT_EQ(on.kind, RelationKind::kOn);
  ASSERT_EQ(on.objects.size(), 1u);
  EXPECT_EQ(on.objects[0].head_class, "dining table");
  ASSERT_EQ(on.objects[0].relations.size(), 1u);
  const Relation& near = on.objects[0].relations[0];
  EXPECT_EQ(near.kind, RelationKind::kNear);
  EXPECT_EQ(near.objects[0].head_class, "tv");
  ASSERT_EQ(near.objects[0].relations.size(), 1u);
  EXPECT_EQ(near.objects[0].relations[0].kind, RelationKind::kInRegion);
  EXPECT_EQ(near.objects[0].relations[0].region, "kitchen");
  EXPECT_EQ(describeParse(p), "the cup [on: the dining table [near: the tv [in region: kitchen]]]");
}

TEST(Parser, DeterminersSuperlativesOrdinalsAndReferences) {
  EXPECT_EQ(parseOk("how many cups are on the table").object.determiner, Determiner::kHowMany);
  EXPECT_EQ(parseOk("every chair").object.determiner, Determiner::kAll);
  EXPECT_EQ(parseOk("all of the chairs").object.determiner, Determiner::kAll);
  EXPECT_EQ(parseOk("any bottle").object.determiner, Determiner::kA);
  EXPECT_EQ(parseOk("cups").object.determiner, Determiner::kNone);
  const ParsedPhrase second = parseOk("the second nearest chair");
  EXPECT_EQ(second.object.ordinal, 2);
  EXPECT_EQ(second.object.superlative, Superlative::kNearest);
  EXPECT_EQ(parseOk("the 3rd largest box").object.ordinal, 3);
  const ParsedPhrase ref = parseOk("the chair closest to the tv");
  EXPECT_EQ(ref.object.superlative, Superlative::kNearest);
  ASSERT_EQ(ref.object.reference.size(), 1u);
  EXPECT_EQ(ref.object.reference[0].head_class, "tv");
  const ParsedPhrase from = parseOk("the second chair from the oven");
  EXPECT_EQ(from.object.ordinal, 2);
  ASSERT_EQ(from.object.reference.size(), 1u);
  EXPECT_EQ(from.object.reference[0].head_class, "oven");
}

TEST(Parser, RelationsBetweenDirectionsAndViewers) {
  const ParsedPhrase b = parseOk("the cup between the oven and the cabinet");
  ASSERT_EQ(b.object.relations.size(), 1u);
  EXPECT_EQ(b.object.relations[0].kind, RelationKind::kBetween);
  ASSERT_EQ(b.object.relations[0].objects.size(), 2u);
  EXPECT_EQ(b.object.relations[0].objects[1].head_class, "cabinet");
  const ParsedPhrase seen = parseOk("the cup to the left of the tv as seen from the sofa");
  ASSERT_EQ(seen.object.relations.size(), 1u);
  EXPECT_EQ(seen.object.relations[0].kind, RelationKind::kLeftOf);
  EXPECT_EQ(seen.object.relations[0].words, "to the left of");
  ASSERT_EQ(seen.object.relations[0].seen_from.size(), 1u);
  EXPECT_EQ(seen.object.relations[0].seen_from[0].head_class, "couch");
  EXPECT_EQ(parseOk("the box in front of the tv").object.relations[0].kind,
            RelationKind::kInFrontOf);
  EXPECT_EQ(parseOk("the cup on top of the box").object.relations[0].kind, RelationKind::kOn);
  EXPECT_EQ(parseOk("the cup in the box").object.relations[0].kind, RelationKind::kInside);
  EXPECT_EQ(parseOk("the cup that is under the table").object.relations[0].kind,
            RelationKind::kUnder);
}

TEST(Parser, OrdersAndRegions) {
  const ParsedPhrase go = parseOk("go to the kitchen");
  EXPECT_TRUE(go.goal);
  EXPECT_EQ(go.order, "go to");
  EXPECT_TRUE(go.targets_region);
  EXPECT_EQ(go.region, "kitchen");
  const ParsedPhrase bring = parseOk("please bring me to the oven");
  EXPECT_EQ(bring.order, "bring me to");
  EXPECT_FALSE(bring.targets_region);
  EXPECT_EQ(bring.object.head_class, "oven");
  EXPECT_EQ(parseOk("find a cup").order, "find");
  EXPECT_FALSE(parseOk("the living room").goal);
}

TEST(Parser, OneTypoIsCorrectedAndReported) {
  const ParsedPhrase p = parseOk("the bottel near the oven");
  ASSERT_EQ(p.corrections.size(), 1u);
  EXPECT_EQ(p.corrections[0].written, "bottel");
  EXPECT_EQ(p.corrections[0].read_as, "bottle");
  EXPECT_EQ(p.corrections[0].position, 1u);
  EXPECT_EQ(p.object.head_class, "bottle");
  // A second typo is not corrected.
  auto two = parsePhrase("the bottel near the cabniet", demoLexicon());
  ASSERT_FALSE(two.ok());
  EXPECT_EQ(two.error().word, "cabniet");
  EXPECT_EQ(two.error().position, 4u);
  EXPECT_EQ(two.error().suggestions.front(), "cabinet");
  // One letter from two known words: not guessed, both offered.
  auto both = parsePhrase("the bowk", demoLexicon());
  ASSERT_FALSE(both.ok());
  EXPECT_EQ(both.error().suggestions, (std::vector<std::string>{"book", "bowl"}));
}

TEST(Parser, UnknownWordsAndMisplacedWordsSayWhereAndWhatIsKnown) {
  auto unknown = parsePhrase("the cup on the flurb", demoLexicon());
  ASSERT_FALSE(unknown.ok());
  EXPECT_EQ(unknown.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(unknown.error().word, "flurb");
  EXPECT_EQ(unknown.error().position, 4u);
  EXPECT_EQ(unknown.error().offset, 15u);
  EXPECT_EQ(unknown.error().suggestions.size(), 3u);
  EXPECT_NE(unknown.error().message.find("flurb"), std::string::npos);

  auto misplaced = parsePhrase("the on cup", demoLexicon());
  ASSERT_FALSE(misplaced.ok());
  EXPECT_EQ(misplaced.error().word, "on");
  EXPECT_EQ(misplaced.error().position, 1u);

  auto trailing = parsePhrase("the cup the table", demoLexicon());
  ASSERT_FALSE(trailing.ok());
  EXPECT_EQ(trailing.error().position, 2u);
  EXPECT_FALSE(trailing.error().suggestions.empty());

  auto between = parsePhrase("the cup between the oven", demoLexicon());
  ASSERT_FALSE(between.ok());
  EXPECT_NE(between.error().message.find("between A and B"), std::string::npos);

  auto region = parsePhrase("the cup on the kitchen", demoLexicon());
  ASSERT_FALSE(region.ok());
  EXPECT_NE(region.error().message.find("is a region"), std::string::npos);

  EXPECT_FALSE(parsePhrase("", demoLexicon()).ok());
  EXPECT_FALSE(parsePhrase("the cup on the", demoLexicon()).ok());
}
