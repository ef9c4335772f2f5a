#include "semmap/core/class_registry.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <set>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "semmap/core/result.h"

using namespace semmap;

namespace {

std::tuple<int, int, int> key(Rgb c) { return {c.r, c.g, c.b}; }

bool isPaperColour(Rgb c) {
  for (const auto& p : kPaperClassColours) {
    if (p.colour == c) return true;
  }
  return false;
}

bool isPaperName(const std::string& name) {
  for (const auto& p : kPaperClassColours) {
    if (name == p.name) return true;
  }
  return false;
}

std::vector<std::string> madeUpNames() {
  std::vector<std::string> names;
  const char* stems[] = {"coffee grinder", "stapler",          "whiteboard marker", "rubber duck",
                         "extension cord", "plant pot",        "desk lamp",         "monitor arm",
                         "cable tray",     "fire extinguisher"};
  for (const char* stem : stems) {
    for (int i = 0; i < 5; ++i) names.push_back(std::string(stem) + " " + std::to_string(i));
  }
  return names;  // 50 names
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Paper colours and COCO names

TEST(ClassRegistry, HasThePaperColours) {
  const ClassRegistry reg;
  EXPECT_EQ(reg.colourOf("cup"), (Rgb{0xFF, 0x00, 0x00}));
  EXPECT_EQ(reg.colourOf("bottle"), (Rgb{0x00, 0xFF, 0x00}));
  EXPECT_EQ(reg.colourOf("chair"), (Rgb{0x00, 0x00, 0xFF}));
  EXPECT_EQ(reg.colourOf("oven"), (Rgb{0xFF, 0x00, 0xFF}));
  EXPECT_EQ(reg.colourOf("tv"), (Rgb{0x00, 0xFF, 0xFF}));
  // Written differently, the same classes.
  EXPECT_EQ(reg.colourOf(" CUP "), (Rgb{0xFF, 0x00, 0x00}));
  EXPECT_EQ(reg.colourOf("TV"), (Rgb{0x00, 0xFF, 0xFF}));
  EXPECT_EQ(toHexColour(reg.colourOf("Oven")), "#ff00ff");
}

TEST(ClassRegistry, DefaultColourOfPaperClassesIsThePaperColour) {
  for (const auto& p : kPaperClassColours) {
    EXPECT_EQ(defaultClassColour(p.name), p.colour) << p.name;
  }
  EXPECT_EQ(defaultClassColour("Bottle"), (Rgb{0x00, 0xFF, 0x00}));
}

TEST(ClassRegistry, KnowsAll80CocoNames) {
  const auto& names = cocoClassNames();
  ASSERT_EQ(names.size(), 80u);
  EXPECT_EQ(names.front(), "person");
  EXPECT_EQ(names.back(), "toothbrush");
  EXPECT_EQ(std::set<std::string>(names.begin(), names.end()).size(), 80u) << "names repeat";
  const ClassRegistry reg;
  for (const auto& name : names) {
    EXPECT_TRUE(reg.known(name)) << name;
    EXPECT_EQ(normalizeClassName(name), name) << "COCO names are stored normalized";
  }
  for (const auto& p : kPaperClassColours) {
    EXPECT_NE(std::find(names.begin(), names.end(), p.name), names.end()) << p.name;
  }
}

TEST(ClassRegistry, KnownAcceptsAnyWritingOfTheName) {
  const ClassRegistry reg;
  EXPECT_TRUE(reg.known("Dining_Table"));
  EXPECT_TRUE(reg.known("  TEDDY   bear "));
  EXPECT_TRUE(reg.known("cell_phone"));
  EXPECT_FALSE(reg.known("coffee grinder"));
  EXPECT_FALSE(reg.known(""));
}

TEST(ClassRegistry, EntriesAreSortedAndCoverCoco) {
  const ClassRegistry reg;
  const auto entries = reg.entries();
  EXPECT_EQ(entries.size(), 80u) << "the five paper classes are COCO classes";
  EXPECT_TRUE(std::is_sorted(entries.begin(), entries.end(),
                             [](const auto& a, const auto& b) { return a.first < b.first; }));
  for (const auto& [name, colour] : entries) EXPECT_EQ(reg.colourOf(name), colour) << name;
}

// ---------------------------------------------------------------------------------------------
// normalizeClassName

TEST(NormalizeClassName, TrimsLowercasesAndJoinsSeparators) {
  EXPECT_EQ(normalizeClassName(" Dining_Table "), "dining table");
  EXPECT_EQ(normalizeClassName("Fire  Hydrant"), "fire hydrant");
  EXPECT_EQ(normalizeClassName("fire_hydrant"), "fire hydrant");
  EXPECT_EQ(normalizeClassName("\tTeddy _ \n Bear\r\n"), "teddy bear");
  EXPECT_EQ(normalizeClassName("__tv__"), "tv");
  EXPECT_EQ(normalizeClassName("cup"), "cup");
  EXPECT_EQ(normalizeClassName("a-b.c"), "a-b.c") << "other punctuation is kept";
}

TEST(NormalizeClassName, BlankNamesBecomeEmpty) {
  EXPECT_EQ(normalizeClassName(""), "");
  EXPECT_EQ(normalizeClassName("   "), "");
  EXPECT_EQ(normalizeClassName(" _\t_ "), "");
}

TEST(NormalizeClassName, IsIdempotent) {
  for (const char* name : {" Dining_Table ", "Fire  Hydrant", "X_Y_Z", "  a  "}) {
    const std::string once = normalizeClassName(name);
    EXPECT_EQ(normalizeClassName(once), once) << name;
  }
}

// ---------------------------------------------------------------------------------------------
// Generated colours

TEST(DefaultClassColour, IsStableAndIgnoresHowTheNameIsWritten) {
  const Rgb a = defaultClassColour("coffee grinder");
  EXPECT_EQ(defaultClassColour("coffee grinder"), a);
  EXPECT_EQ(defaultClassColour("Coffee  Grinder"), a);
  EXPECT_EQ(defaultClassColour("coffee_grinder"), a);
  EXPECT_EQ(defaultClassColour("  COFFEE_ grinder\t"), a);
  EXPECT_EQ(defaultClassColour("Fire  Hydrant"), defaultClassColour("fire_hydrant"));

  const ClassRegistry reg;
  EXPECT_EQ(reg.colourOf("Coffee  Grinder"), a);
  EXPECT_EQ(reg.colourOf("coffee_grinder"), a);
  EXPECT_EQ(reg.colourOf("Fire  Hydrant"), reg.colourOf("fire_hydrant"));
  EXPECT_EQ(reg.colourOf("fire hydrant"), defaultClassColour("fire hydrant"));
  EXPECT_FALSE(reg.known("coffee grinder")) << "colourOf does not register names";

  // A second registry (as in another session) agrees.
  const ClassRegistry other;
  EXPECT_EQ(other.colourOf("coffee grinder"), a);
}

TEST(DefaultClassColour, DistinctNamesGetDistinctColours) {
  // The 80 COCO names and 50 made-up ones: with this hash, all 130 colours are different.
  std::vector<std::string> names = cocoClassNames();
  const auto extra = madeUpNames();
  names.insert(names.end(), extra.begin(), extra.end());
  ASSERT_EQ(names.size(), 130u);
  ASSERT_EQ(std::set<std::string>(names.begin(), names.end()).size(), 130u);
  std::set<std::tuple<int, int, int>> colours;
  for (const auto& name : names) colours.insert(key(defaultClassColour(name)));
  EXPECT_EQ(colours.size(), names.size());
}

TEST(DefaultClassColour, GeneratedColoursAreNotPaperColoursNorGrey) {
  std::vector<std::string> names;
  for (const auto& name : cocoClassNames()) {
    if (!isPaperName(name)) names.push_back(name);
  }
  const auto extra = madeUpNames();
  names.insert(names.end(), extra.begin(), extra.end());
  ASSERT_EQ(names.size(), 125u);
  for (const auto& name : names) {
    const Rgb c = defaultClassColour(name);
    EXPECT_FALSE(isPaperColour(c)) << name << " got " << toHexColour(c);
    const int hi = std::max({c.r, c.g, c.b});
    const int lo = std::min({c.r, c.g, c.b});
    EXPECT_GT(hi - lo, 40) << name << " got the near-grey " << toHexColour(c);
  }
}

// ---------------------------------------------------------------------------------------------
// setColour

TEST(ClassRegistry, SetColourOverridesAndRegisters) {
  ClassRegistry reg;
  ASSERT_TRUE(reg.setColour(" Cup", Rgb{1, 2, 3}).ok());
  EXPECT_EQ(reg.colourOf("cup"), (Rgb{1, 2, 3}));
  EXPECT_EQ(reg.colourOf("CUP"), (Rgb{1, 2, 3}));

  ASSERT_TRUE(reg.setColour("Coffee_Grinder", Rgb{9, 8, 7}).ok());
  EXPECT_TRUE(reg.known("coffee grinder"));
  EXPECT_EQ(reg.colourOf("coffee  grinder"), (Rgb{9, 8, 7}));
  EXPECT_EQ(reg.entries().size(), 81u);

  // Setting again replaces the colour.
  ASSERT_TRUE(reg.setColour("coffee grinder", Rgb{0, 0, 0}).ok());
  EXPECT_EQ(reg.colourOf("coffee grinder"), (Rgb{0, 0, 0}));
  EXPECT_EQ(reg.entries().size(), 81u);

  // defaultClassColour is a pure function of the name, untouched by any registry.
  EXPECT_EQ(defaultClassColour("cup"), (Rgb{0xFF, 0x00, 0x00}));
}

TEST(ClassRegistry, CopiesAreIndependent) {
  ClassRegistry a;
  ClassRegistry b = a;
  ASSERT_TRUE(b.setColour("bottle", Rgb{5, 5, 5}).ok());
  EXPECT_EQ(a.colourOf("bottle"), (Rgb{0x00, 0xFF, 0x00}));
  EXPECT_EQ(b.colourOf("bottle"), (Rgb{5, 5, 5}));
}

TEST(ClassRegistry, SetColourRejectsEmptyName) {
  ClassRegistry reg;
  for (const char* name : {"", "   ", "_", " _\t"}) {
    const Status s = reg.setColour(name, Rgb{1, 1, 1});
    ASSERT_FALSE(s.ok()) << "'" << name << "'";
    EXPECT_EQ(s.error().code, ErrorCode::kInvalidArgument);
    EXPECT_FALSE(s.error().message.empty());
  }
  EXPECT_EQ(reg.entries().size(), 80u) << "a failed setColour adds nothing";
}

// ---------------------------------------------------------------------------------------------
// Hex colours

TEST(HexColour, ParsesWithAndWithoutHash) {
  const auto a = parseHexColour("#FF8000");
  ASSERT_TRUE(a.ok()) << a.error().message;
  EXPECT_EQ(*a, (Rgb{0xFF, 0x80, 0x00}));
  const auto b = parseHexColour("0a1B2c");
  ASSERT_TRUE(b.ok()) << b.error().message;
  EXPECT_EQ(*b, (Rgb{0x0A, 0x1B, 0x2C}));
  const auto c = parseHexColour("#000000");
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(*c, (Rgb{0, 0, 0}));
  const auto d = parseHexColour("ffffff");
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(*d, (Rgb{255, 255, 255}));
}

TEST(HexColour, FormatsLowerCaseWithHash) {
  EXPECT_EQ(toHexColour(Rgb{0xFF, 0x80, 0x00}), "#ff8000");
  EXPECT_EQ(toHexColour(Rgb{0, 0, 0}), "#000000");
  EXPECT_EQ(toHexColour(Rgb{1, 2, 3}), "#010203");
}

TEST(HexColour, RoundTrips) {
  for (int i = 0; i < 256; i += 5) {
    const Rgb c{static_cast<std::uint8_t>(i), static_cast<std::uint8_t>(255 - i),
                static_cast<std::uint8_t>((i * 7) % 256)};
    const auto parsed = parseHexColour(toHexColour(c));
    ASSERT_TRUE(parsed.ok()) << toHexColour(c);
    EXPECT_EQ(*parsed, c) << toHexColour(c);
  }
  for (const char* text : {"#ff00ff", "#00ffff", "#123abc"}) {
    const auto parsed = parseHexColour(text);
    ASSERT_TRUE(parsed.ok()) << text;
    EXPECT_EQ(toHexColour(*parsed), text);
  }
}

TEST(HexColour, RejectsMalformedText) {
  for (const char* text : {"#12345", "GGGGGG", "", "#", "#1234567", "12345", "##123456", "#12 456",
                           " 123456", "0x1234", "#ff00fg", "-12345"}) {
    const auto c = parseHexColour(text);
    ASSERT_FALSE(c.ok()) << "'" << text << "'";
    EXPECT_EQ(c.error().code, ErrorCode::kInvalidArgument) << "'" << text << "'";
  }
}

// ---------------------------------------------------------------------------------------------
// Result, Status and error codes (semmap/core/result.h)

TEST(CoreResult, HoldsAValue) {
  Result<int> r = 42;
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(static_cast<bool>(r));
  EXPECT_EQ(r.value(), 42);
  EXPECT_EQ(*r, 42);
  *r = 7;
  EXPECT_EQ(r.value(), 7);
}

TEST(CoreResult, HoldsAnError) {
  Result<int> r = makeError(ErrorCode::kNotFound, "no such map");
  ASSERT_FALSE(r.ok());
  EXPECT_FALSE(static_cast<bool>(r));
  EXPECT_EQ(r.error().code, ErrorCode::kNotFound);
  EXPECT_EQ(r.error().message, "no such map");
}

TEST(CoreResult, GivesMemberAccessAndMovesOut) {
  Result<std::string> r = std::string("hello");
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->size(), 5u);
  r->append(" world");
  EXPECT_EQ(*r, "hello world");
  const Result<std::string>& cr = r;
  EXPECT_EQ(cr->front(), 'h');
  EXPECT_EQ(cr.value(), "hello world");
  const std::string moved = std::move(r).value();
  EXPECT_EQ(moved, "hello world");
}

TEST(CoreResult, ValueTypeMayBeAContainer) {
  Result<std::vector<int>> r = std::vector<int>{1, 2, 3};
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->size(), 3u);
  Result<std::vector<int>> e = Error{ErrorCode::kIo, "disk"};
  ASSERT_FALSE(e.ok());
  EXPECT_EQ(e.error().code, ErrorCode::kIo);
}

TEST(CoreResult, ErrorDefaultsToInternal) {
  const Error e;
  EXPECT_EQ(e.code, ErrorCode::kInternal);
  EXPECT_TRUE(e.message.empty());
  const Error m = makeError(ErrorCode::kOutOfRange, "too big");
  EXPECT_EQ(m.code, ErrorCode::kOutOfRange);
  EXPECT_EQ(m.message, "too big");
}

TEST(CoreStatus, DefaultIsOk) {
  const Status s;
  EXPECT_TRUE(s.ok());
  EXPECT_TRUE(static_cast<bool>(s));
  const Status braces = {};
  EXPECT_TRUE(braces.ok());
}

TEST(CoreStatus, HoldsAnError) {
  const Status s = makeError(ErrorCode::kUnsupported, "not yet");
  EXPECT_FALSE(s.ok());
  EXPECT_FALSE(static_cast<bool>(s));
  EXPECT_EQ(s.error().code, ErrorCode::kUnsupported);
  EXPECT_EQ(s.error().message, "not yet");
  const Status copy = s;
  EXPECT_FALSE(copy.ok());
  EXPECT_EQ(copy.error().message, "not yet");
}

TEST(CoreErrorCodeName, NamesEveryCode) {
  EXPECT_STREQ(errorCodeName(ErrorCode::kInvalidArgument), "invalid_argument");
  EXPECT_STREQ(errorCodeName(ErrorCode::kNotFound), "not_found");
  EXPECT_STREQ(errorCodeName(ErrorCode::kOutOfRange), "out_of_range");
  EXPECT_STREQ(errorCodeName(ErrorCode::kIo), "io_error");
  EXPECT_STREQ(errorCodeName(ErrorCode::kUnsupported), "unsupported");
  EXPECT_STREQ(errorCodeName(ErrorCode::kInternal), "internal");
}

TEST(CoreErrorCodeName, NamesAreDistinctAndUnknownCodesAreInternal) {
  std::set<std::string> names;
  for (ErrorCode c : {ErrorCode::kInvalidArgument, ErrorCode::kNotFound, ErrorCode::kOutOfRange,
                      ErrorCode::kIo, ErrorCode::kUnsupported, ErrorCode::kInternal}) {
    names.insert(errorCodeName(c));
  }
  EXPECT_EQ(names.size(), 6u);
  EXPECT_STREQ(errorCodeName(static_cast<ErrorCode>(99)), "internal");
}
