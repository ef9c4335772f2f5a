#include "semmap/core/names.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "semmap/core/result.h"

using namespace semmap;

namespace {

std::string repeat(const std::string& s, int n) {
  std::string out;
  for (int i = 0; i < n; ++i) out += s;
  return out;
}

struct Case {
  const char* what;
  std::string name;
  NameKind kind;
  bool ok;
  std::string stored;   // the accepted name as stored (ok cases)
  std::string message;  // a part of the error message (refused cases)
};

const std::string kEmoji = "\xF0\x9F\x98\x80";  // U+1F600, 4 bytes
const std::string kEAcute = "\xC3\xA9";         // U+00E9, 2 bytes
const std::string kCjk = "\xE5\x9C\xB0";        // U+5730, 3 bytes

std::vector<Case> cases() {
  return {
      {"plain session name", "robot-1 run/3", NameKind::kSession, true, "robot-1 run/3", ""},
      {"session kept as given", "Robot  A", NameKind::kSession, true, "Robot  A", ""},
      {"one code point", "x", NameKind::kSession, true, "x", ""},
      {"empty session", "", NameKind::kSession, false, "", "it is empty"},
      {"128 ASCII", repeat("a", 128), NameKind::kSession, true, repeat("a", 128), ""},
      {"129 ASCII", repeat("a", 129), NameKind::kSession, false, "", "129 characters"},
      {"33 emoji (132 bytes)", repeat(kEmoji, 33), NameKind::kSession, true, repeat(kEmoji, 33),
       ""},
      {"128 emoji (512 bytes)", repeat(kEmoji, 128), NameKind::kSession, true, repeat(kEmoji, 128),
       ""},
      {"129 emoji", repeat(kEmoji, 129), NameKind::kSession, false, "", "129 characters"},
      {"128 mixed widths", repeat("a" + kEAcute + kCjk + kEmoji, 32), NameKind::kSession, true,
       repeat("a" + kEAcute + kCjk + kEmoji, 32), ""},
      {"NUL", std::string("a\0b", 3), NameKind::kSession, false, "", "U+0000"},
      {"SOH", "a\x01", NameKind::kSession, false, "", "U+0001"},
      {"tab in a session name", "a\tb", NameKind::kSession, false, "", "U+0009"},
      {"ESC[2J", "\x1B[2J", NameKind::kSession, false, "", "U+001B"},
      {"DEL", "a\x7F", NameKind::kSession, false, "", "U+007F"},
      {"C1 U+0080", "a\xC2\x80", NameKind::kSession, false, "", "U+0080"},
      {"C1 U+0085 (NEL)", "a\xC2\x85", NameKind::kSession, false, "", "U+0085"},
      {"C1 U+009F", "a\xC2\x9F", NameKind::kSession, false, "", "U+009F"},
      {"U+00A0 is no control", "a\xC2\xA0", NameKind::kSession, true, "a\xC2\xA0", ""},
      {"lone continuation byte", "a\x80", NameKind::kSession, false, "", "byte 1"},
      {"truncated 3-byte form", "ab\xE5\x9C", NameKind::kSession, false, "", "byte 2"},
      {"overlong '/'", "\xC0\xAF", NameKind::kSession, false, "", "not valid UTF-8"},
      {"overlong 3-byte NUL", "\xE0\x80\x80", NameKind::kSession, false, "", "not valid UTF-8"},
      {"surrogate U+D800", "\xED\xA0\x80", NameKind::kSession, false, "", "not valid UTF-8"},
      {"beyond U+10FFFF", "\xF4\x90\x80\x80", NameKind::kSession, false, "", "not valid UTF-8"},
      {"lead byte 0xFF", "\xFF\xFE", NameKind::kSession, false, "", "not valid UTF-8"},
      {"U+10FFFF itself", "\xF4\x8F\xBF\xBF", NameKind::kSession, true, "\xF4\x8F\xBF\xBF", ""},
      {"class normalized", "  Dining_Table ", NameKind::kClass, true, "dining table", ""},
      {"class tab becomes a space", "tv\tmonitor", NameKind::kClass, true, "tv monitor", ""},
      {"class only spaces", " _ ", NameKind::kClass, false, "", "it is empty"},
      {"class 64 ASCII", repeat("b", 64), NameKind::kClass, true, repeat("b", 64), ""},
      {"class 65 ASCII", repeat("b", 65), NameKind::kClass, false, "", "65 characters"},
      {"class 64 e-acute (128 bytes)", repeat(kEAcute, 64), NameKind::kClass, true,
       repeat(kEAcute, 64), ""},
      {"class 65 e-acute", repeat(kEAcute, 65), NameKind::kClass, false, "", "65 characters"},
      {"class 64 after trimming", "  " + repeat("c", 64) + "  ", NameKind::kClass, true,
       repeat("c", 64), ""},
      {"class 5000 characters", repeat("d", 5000), NameKind::kClass, false, "", "5000 characters"},
      {"class SOH", "cup\x01", NameKind::kClass, false, "", "U+0001"},
      {"class ESC[2J", "\x1B[2Jcup", NameKind::kClass, false, "", "U+001B"},
      {"class NEL", "cup\xC2\x85", NameKind::kClass, false, "", "U+0085"},
      {"class invalid UTF-8", "cup\xFF", NameKind::kClass, false, "", "not valid UTF-8"},
  };
}

}  // namespace

TEST(Names, TableOfNames) {
  for (const Case& c : cases()) {
    SCOPED_TRACE(c.what);
    auto r = checkName(c.name, c.kind, "session.name");
    ASSERT_EQ(r.ok(), c.ok);
    if (c.ok) {
      EXPECT_EQ(*r, c.stored);
    } else {
      EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
      EXPECT_EQ(r.error().message.rfind("session.name must be a ", 0), 0u) << r.error().message;
      EXPECT_NE(r.error().message.find(c.message), std::string::npos) << r.error().message;
    }
  }
}

TEST(Names, MessageStatesTheRuleOfTheKind) {
  auto session = checkName("", NameKind::kSession, "name");
  ASSERT_FALSE(session.ok());
  EXPECT_NE(session.error().message.find("session name of 1 to 128 characters"), std::string::npos);
  auto cls = checkName("", NameKind::kClass, "instances[2].class");
  ASSERT_FALSE(cls.ok());
  EXPECT_NE(cls.error().message.find("instances[2].class must be a class name of 1 to 64"),
            std::string::npos);
}

TEST(Names, CodePointCount) {
  EXPECT_EQ(utf8CodePoints(""), 0);
  EXPECT_EQ(utf8CodePoints("abc"), 3);
  EXPECT_EQ(utf8CodePoints(kEAcute + kCjk + kEmoji), 3);
  EXPECT_EQ(utf8CodePoints(repeat(kEmoji, 33)), 33);
  EXPECT_EQ(utf8CodePoints("\xC2"), -1);
  EXPECT_EQ(utf8CodePoints("\xED\xBF\xBF"), -1);      // surrogate U+DFFF
  EXPECT_EQ(utf8CodePoints("\xF0\x8F\xBF\xBF"), -1);  // overlong U+FFFF
}
