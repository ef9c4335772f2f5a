// Class names of a frame's instances follow the one name rule (core/names.h).
#include <gtest/gtest.h>

#include <string>

#include "semmap/segmentation/decode.h"

using namespace semmap;

namespace {

Result<std::vector<InstanceInfo>> oneInstance(const std::string& class_json) {
  return parseInstanceList(R"([{"id": 1, "class": )" + class_json + "}]");
}

}  // namespace

TEST(InstanceClassNames, FollowTheNameRule) {
  std::string long_ok = "\"";
  for (int i = 0; i < 64; ++i) long_ok += "\\u00e9";  // 64 code points, 128 bytes
  long_ok += "\"";
  auto ok = oneInstance(long_ok);
  ASSERT_TRUE(ok.ok()) << ok.error().message;
  EXPECT_EQ((*ok)[0].class_name.size(), 128u);
  EXPECT_EQ(oneInstance("\" Dining_Table \"")->at(0).class_name, "dining table");

  const std::string refused[] = {
      "\"" + std::string(65, 'a') + "\"",    // 65 code points
      "\"" + std::string(5000, 'a') + "\"",  // the issue's 5000
      R"("cup\u0001")",                      // C0
      R"("\u001b[2Jcup")",                   // ESC[2J
      R"("cup\u0085")",                      // C1
      R"("cup\u007f")",                      // DEL
      R"("   ")",                            // empty once normalized
      "3",                                   // not a string
  };
  for (const std::string& c : refused) {
    SCOPED_TRACE(c.substr(0, 40));
    auto r = oneInstance(c);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
    EXPECT_EQ(r.error().message.rfind("instances[0].class must be", 0), 0u) << r.error().message;
  }
}
