#include "semmap/language/region.h"

#include <limits>

#include <gtest/gtest.h>

using namespace semmap;

namespace {

Region square(const std::string& name, double x0, double y0, double side) {
  return Region{name, {{x0, y0}, {x0 + side, y0}, {x0 + side, y0 + side}, {x0, y0 + side}}, {}, {}};
}

}  // namespace

TEST(Region, ValidRegionsPassAndEachFlawIsNamed) {
  EXPECT_TRUE(validateRegion(square("kitchen", 0, 0, 2)).ok());
  Region r = square("living room", 0, 0, 2);
  r.floor_z_m = 0.0;
  r.ceiling_z_m = 2.5;
  EXPECT_TRUE(validateRegion(r).ok());

  auto message = [](const Region& g) {
    const Status s = validateRegion(g);
    EXPECT_FALSE(s.ok());
    if (s.ok()) return std::string();
    EXPECT_EQ(s.error().code, ErrorCode::kInvalidArgument);
    return s.error().message;
  };
  EXPECT_NE(message(square("", 0, 0, 1)).find("name"), std::string::npos);
  EXPECT_NE(message(square("a/b", 0, 0, 1)).find("letters"), std::string::npos);
  EXPECT_NE(message(Region{"hall", {{0, 0}, {1, 0}}, {}, {}}).find("3 vertices"),
            std::string::npos);
  EXPECT_NE(message(Region{"hall", {{0, 0}, {1, 0}, {2, 0}}, {}, {}}).find("no area"),
            std::string::npos);
  // A bow tie (with a net area): edges 0 and 2 cross.
  EXPECT_NE(message(Region{"hall", {{0, 0}, {2, 2}, {2, 0}, {0, 1}}, {}, {}}).find("cross"),
            std::string::npos);
  Region nan = square("hall", 0, 0, 1);
  nan.polygon[1].x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(message(nan).find("finite"), std::string::npos);
  Region upside = square("hall", 0, 0, 1);
  upside.floor_z_m = 2.0;
  upside.ceiling_z_m = 1.0;
  EXPECT_NE(message(upside).find("floor"), std::string::npos);

  const Status dup = validateRegions({square("Kitchen", 0, 0, 1), square("kitchen", 5, 5, 1)});
  ASSERT_FALSE(dup.ok());
  EXPECT_NE(dup.error().message.find("two regions"), std::string::npos);
}

TEST(Region, ContainsInsideAndBorderButNotOutsideOrAboveTheCeiling) {
  // An L: the square [0,2]^2 without its top-right quarter.
  Region l{"hall", {{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}}, {}, {}};
  ASSERT_TRUE(validateRegion(l).ok());
  EXPECT_TRUE(regionContains(l, {0.5, 0.5, 0}));
  EXPECT_TRUE(regionContains(l, {0.5, 1.5, 7}));   // no ceiling: any height
  EXPECT_FALSE(regionContains(l, {1.5, 1.5, 0}));  // the missing quarter
  EXPECT_TRUE(regionContains(l, {2, 0.5, 0}));     // on an edge
  EXPECT_TRUE(regionContains(l, {1, 1, 0}));       // the inner corner
  EXPECT_FALSE(regionContains(l, {-0.01, 0.5, 0}));
  EXPECT_DOUBLE_EQ(regionArea(l), 3.0);
  l.floor_z_m = 0.5;
  l.ceiling_z_m = 1.0;
  EXPECT_FALSE(regionContains(l, {0.5, 0.5, 0.4}));
  EXPECT_TRUE(regionContains(l, {0.5, 0.5, 0.5}));
  EXPECT_TRUE(regionContains(l, {0.5, 0.5, 1.0}));
  EXPECT_FALSE(regionContains(l, {0.5, 0.5, 1.01}));
  const Eigen::Vector2d c = regionCentroid(square("q", 1, 1, 2));
  EXPECT_NEAR(c.x(), 2.0, 1e-12);
  EXPECT_NEAR(c.y(), 2.0, 1e-12);
}
