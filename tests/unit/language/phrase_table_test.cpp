// The phrase table: at least 60 phrases over the synthetic demo room (src/sim's demoScene(), its
// ground-truth objects as the map's objects) with a few objects added so that every relation
// has something to find (two dining tables with cups on one, a book on the cabinet, a box under
// a table, a couch, a clock above the oven, a plant between the tables, a cup on the box), and
// four regions. Each row holds the objects expected, best first, or the error.
#include <cmath>
#include <iostream>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "semmap/language/answer.h"
#include "semmap/sim/scene.h"

using namespace semmap;

namespace {

// A part's world box: its box corners (a cylinder's box is yaw-free), yawed about the object.
void extendWithPart(Aabb& box, const sim::SceneObject& o, const sim::Part& part) {
  const Eigen::AngleAxisd yaw(o.yaw_rad, Eigen::Vector3d::UnitZ());
  const Eigen::Vector3d h = part.half_extents_m;
  if (part.shape == sim::Part::Shape::kCylinder) {
    const Eigen::Vector3d c = o.centre_W + yaw * part.offset_m;
    box.extend((c - h).cast<float>());
    box.extend((c + h).cast<float>());
    return;
  }
  for (int corner = 0; corner < 8; ++corner) {
    const Eigen::Vector3d s((corner & 1) ? 1 : -1, (corner & 2) ? 1 : -1, (corner & 4) ? 1 : -1);
    box.extend((o.centre_W + yaw * (part.offset_m + s.cwiseProduct(h))).cast<float>());
  }
}

// The scene's ground truth as a map's objects: box = the parts' world box, centroid its middle.
std::vector<SemanticObject> groundTruthObjects(const sim::Scene& scene) {
  std::vector<SemanticObject> out;
  for (const sim::SceneObject& o : scene.objects) {
    SemanticObject s;
    s.id = o.id;
    s.class_name = o.class_name;
    for (const sim::Part& p : o.parts) extendWithPart(s.box, o, p);
    s.centroid = 0.5f * (s.box.min + s.box.max);
    s.confidence = 1.0f;
    out.push_back(s);
  }
  return out;
}

sim::Part boxPart(Eigen::Vector3d offset, Eigen::Vector3d half) {
  return sim::Part{sim::Part::Shape::kBox, offset, half};
}
sim::Part cylinderPart(double radius_m, double half_height_m) {
  return sim::Part{sim::Part::Shape::kCylinder, Eigen::Vector3d::Zero(),
                   Eigen::Vector3d(radius_m, radius_m, half_height_m)};
}

// Adds an object whose lowest point is at base_z_m.
void add(sim::Scene& scene, std::uint32_t id, const std::string& cls, double x, double y,
         double base_z_m, std::vector<sim::Part> parts) {
  sim::SceneObject o;
  o.id = id;
  o.class_name = cls;
  o.parts = std::move(parts);
  double z_min = 1e9;
  for (const auto& p : o.parts) z_min = std::min(z_min, p.offset_m.z() - p.half_extents_m.z());
  o.centre_W = Eigen::Vector3d(x, y, base_z_m - z_min);
  sim::updateBounds(o);
  scene.objects.push_back(o);
}

// A 0.8 m square table, 0.75 m high: a top and four legs.
std::vector<sim::Part> table() {
  std::vector<sim::Part> parts = {boxPart({0, 0, 0.735}, {0.4, 0.4, 0.015})};
  for (double sx : {-1.0, 1.0}) {
    for (double sy : {-1.0, 1.0}) {
      parts.push_back(boxPart({sx * 0.37, sy * 0.37, 0.36}, {0.03, 0.03, 0.36}));
    }
  }
  return parts;
}

sim::Scene testRoom() {
  sim::Scene s = sim::demoScene();  // ids 1-10: cabinet ... suitcase
  add(s, 11, "dining table", 1.2, -0.9, 0.0, table());
  add(s, 12, "cup", 1.0, -0.8, 0.75, {cylinderPart(0.05, 0.06)});               // on table 11
  add(s, 13, "cup", 1.4, -1.05, 0.75, {cylinderPart(0.05, 0.06)});              // on table 11
  add(s, 14, "book", 0.9, 1.9, 0.54, {boxPart({0, 0, 0}, {0.1, 0.07, 0.02})});  // on the cabinet
  add(s, 15, "dining table", -1.0, -1.2, 0.0, table());
  add(s, 16, "box", -1.0, -1.2, 0.0, {boxPart({0, 0, 0}, {0.15, 0.1, 0.1})});  // under table 15
  add(s, 17, "couch", 0.0, -2.0, 0.0, {boxPart({0, 0, 0}, {0.9, 0.4, 0.4})});
  add(s, 18, "clock", -0.8, 2.2, 1.2, {boxPart({0, 0, 0}, {0.15, 0.03, 0.15})});  // over the oven
  add(s, 19, "potted plant", 0.1, -1.05, 0.0, {cylinderPart(0.15, 0.3)});  // between the tables
  add(s, 20, "cup", -0.3, 0.9, 0.24, {cylinderPart(0.05, 0.06)});          // on box 7
  return s;
}

Region rect(const std::string& name, double x0, double y0, double x1, double y1) {
  return Region{name, {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}}, {}, {}};
}

std::vector<Region> testRegions() {
  Region shelf = rect("top shelf", 0.5, 1.6, 1.3, 2.2);
  shelf.floor_z_m = 0.54;
  shelf.ceiling_z_m = 1.0;
  return {
      rect("kitchen", -2.5, 1.2, 0.2, 2.5),
      rect("living room", -2.5, -2.5, 2.5, -0.3),
      // An L around the kitchen: the middle band and the corner behind it on the right.
      Region{"hall",
             {{-2.5, -0.3}, {2.5, -0.3}, {2.5, 2.5}, {0.2, 2.5}, {0.2, 1.2}, {-2.5, 1.2}},
             {},
             {}},
      shelf,
  };
}

// The robot, in the hall between the cups and the tables (map frame, m).
const Eigen::Vector3d kRobot(0.3, 0.0, 0.0);

struct Row {
  std::string phrase;
  std::set<std::string> constructs;
  std::optional<Eigen::Vector3d> from = kRobot;
  std::vector<std::uint32_t> ids;  // expected, best first
  bool ambiguous = false;
  std::optional<std::size_t> count;
  std::optional<std::string> region;
  std::optional<ErrorCode> error;
  std::string error_text;  // in the message; for an unknown word, the word
  bool goal = false;

  Row& at(std::optional<Eigen::Vector3d> p) {
    from = p;
    return *this;
  }
  Row& order() {
    goal = true;
    return *this;
  }
};

std::set<std::string> tags(const std::string& s) {
  std::istringstream in(s);
  std::set<std::string> out;
  for (std::string t; in >> t;) out.insert(t);
  return out;
}

Row ok(std::string phrase, std::vector<std::uint32_t> ids, const std::string& t) {
  Row r;
  r.phrase = std::move(phrase);
  r.ids = std::move(ids);
  r.constructs = tags(t);
  return r;
}
Row amb(std::string phrase, std::vector<std::uint32_t> ids, const std::string& t) {
  Row r = ok(std::move(phrase), std::move(ids), t + " ambiguous");
  r.ambiguous = true;
  return r;
}
Row howMany(std::string phrase, std::vector<std::uint32_t> ids, const std::string& t) {
  Row r = ok(std::move(phrase), ids, t + " howmany");
  r.count = ids.size();
  return r;
}
Row region(std::string phrase, std::string name, const std::string& t) {
  Row r = ok(std::move(phrase), {}, t + " region");
  r.region = std::move(name);
  return r;
}
Row fails(std::string phrase, ErrorCode code, std::string text, const std::string& t) {
  Row r = ok(std::move(phrase), {}, t + (code == ErrorCode::kNotFound ? " nothing" : " unknown"));
  r.error = code;
  r.error_text = std::move(text);
  return r;
}

constexpr ErrorCode kBad = ErrorCode::kInvalidArgument;
constexpr ErrorCode kNone = ErrorCode::kNotFound;

// Every row is worked out by hand from the definitions in README.md ("Goals in words") and the
// boxes of the room; the robot stands at kRobot unless a row says otherwise.
std::vector<Row> phraseTable() {
  const Eigen::Vector3d between_tables(0.1, -1.05, 0.375);  // as far from both tables' centroids
  return {
      // Class names, plurals, synonyms, typos.
      ok("the oven", {2}, "class the"),
      ok("the suitcase", {10}, "class the"),
      ok("the picture frame", {8}, "class the"),
      ok("all cups", {5, 20, 12, 13}, "class plural all"),
      ok("the bottles", {9, 6}, "plural the"),
      ok("every box", {7, 16}, "class all"),
      ok("the dining tables", {11, 15}, "plural the"),
      ok("the sofa", {17}, "synonym the"),
      ok("the television", {3}, "synonym the"),
      ok("a table", {11, 15}, "synonym a"),
      ok("the stove", {2}, "synonym the"),
      amb("the bottel", {9, 6}, "typo the"),
      ok("the suitcsae", {10}, "typo the"),
      ok("the cabniet", {1}, "typo the"),
      ok("the televison", {3}, "typo synonym the"),
      fails("the bottel near the cabniet", kBad, "cabniet", "typo near"),
      fails("the flurb", kBad, "flurb", "class"),
      fails("the cup beneath the glorp", kBad, "glorp", "under"),
      fails("the refrigerator", kNone, "there is no refrigerator in the map", "class the"),
      fails("the fridge", kNone, "there is no refrigerator in the map", "synonym the"),
      // Determiners and quantities.
      amb("the cup", {5, 20, 12, 13}, "class the"),
      ok("a cup", {5, 20, 12, 13}, "class a"),
      ok("any bottle", {9, 6}, "a"),
      ok("an oven", {2}, "a"),
      ok("a bottle near the cup", {6, 9}, "a near"),
      howMany("how many cups", {5, 20, 12, 13}, "plural"),
      howMany("how many cups are on the table", {12, 13}, "on synonym"),
      howMany("how many chairs are in the kitchen", {}, "region"),
      howMany("how many bottles are there", {9, 6}, "plural"),
      // Superlatives and ordinals.
      ok("the nearest cup", {5}, "nearest the"),
      ok("the closest bottle", {9}, "nearest"),
      ok("the farthest cup", {13}, "farthest"),
      ok("the furthest bottle", {6}, "farthest"),
      ok("the farthest dining table", {15}, "farthest"),
      fails("the nearest cup", kBad, "needs a viewpoint", "nearest").at(std::nullopt),
      ok("the largest box", {7}, "largest"),
      ok("the smallest bottle", {9}, "smallest"),
      amb("the smallest cup", {12, 13, 20}, "smallest"),
      ok("the second smallest bottle", {6}, "smallest ordinal"),
      amb("the biggest table", {11, 15}, "largest synonym"),
      amb("the nearest dining table", {11, 15}, "nearest").at(between_tables),
      amb("the dining table nearest to the plant", {11, 15}, "nearest synonym").at(std::nullopt),
      ok("the second nearest cup", {20}, "ordinal nearest"),
      ok("the third closest cup", {12}, "ordinal nearest"),
      ok("the second bottle", {6}, "ordinal"),
      ok("the 2nd nearest bottle", {6}, "ordinal"),
      ok("the second largest box", {16}, "ordinal largest"),
      ok("the cup nearest to the couch", {12}, "nearest"),
      ok("the second nearest cup to the sofa", {13}, "ordinal nearest synonym").at(std::nullopt),
      fails("the fifth nearest cup", kNone, "only 4 cups", "ordinal nearest"),
      ok("the second cup from the couch", {13}, "ordinal").at(std::nullopt),
      // near / next to / beside.
      amb("the bottle near the cup", {6, 9}, "near"),
      ok("the chair next to the box", {4}, "near"),
      amb("the cup beside the bottle", {5, 20}, "near"),
      ok("the tv near the oven", {3}, "near"),
      ok("the couch near the potted plant", {17}, "near"),
      // on / on top of.
      amb("the cup on the table", {12, 13}, "on synonym"),
      ok("the book on the cabinet", {14}, "on"),
      ok("the cup on top of the box", {20}, "on"),
      fails("the cup on the couch", kNone, "there are cups, but none on the couch", "on"),
      fails("the book on the table", kNone, "there is a book, but not on the table", "on"),
      // under.
      ok("the box under the table", {16}, "under"),
      ok("the box beneath the dining table", {16}, "under"),
      ok("the box underneath a table", {16}, "under"),
      fails("the cabinet under the book", kNone, "there is a cabinet, but not under the book",
            "under"),
      // above / below.
      ok("the clock above the oven", {18}, "above"),
      ok("the book above the cabinet", {14}, "above"),
      amb("the cup over the table", {12, 13}, "above"),
      ok("the oven below the clock", {2}, "below"),
      fails("the tv below the clock", kNone, "there is a tv, but not below the clock", "below"),
      ok("the table below the cup", {11}, "below synonym"),
      // between A and B.
      ok("the tv between the oven and the cabinet", {3}, "between"),
      ok("the plant between the table and the box", {19}, "between"),
      ok("the box between the cup and the chair", {7}, "between"),
      ok("the bottle between the cup and the chair", {9}, "between"),
      fails("the tv between the oven", kBad, "between A and B", "between"),
      // in front of / behind / left of / right of, from the robot or from an object.
      ok("the oven left of the tv", {2}, "left"),
      ok("the cabinet to the right of the tv", {1}, "right"),
      ok("the chair left of the box", {4}, "left"),
      amb("the cup in front of the tv", {20, 5}, "front"),
      amb("the bottle in front of the tv", {6, 9}, "front"),
      ok("the potted plant in front of the couch", {19}, "front"),
      ok("the tv behind the cup", {3}, "behind"),
      ok("the cabinet behind the bottle", {1}, "behind"),
      ok("the couch behind the plant", {17}, "behind"),
      ok("the oven left of the tv as seen from the couch", {2}, "left seenfrom").at(std::nullopt),
      ok("the cabinet right of the tv as seen from the oven", {1}, "right seenfrom"),
      ok("the oven in front of the tv as seen from the clock", {2}, "front seenfrom"),
      fails("the cup left of the tv as seen from the sofa", kNone,
            "there are cups, but none left of the tv as seen from the sofa", "left seenfrom"),
      fails("the oven left of the tv", kBad, "needs a viewpoint", "left").at(std::nullopt),
      // in REGION.
      amb("the cup in the hall", {5, 20}, "region"),
      ok("the oven in the kitchen", {2}, "region"),
      ok("the book in the top shelf", {14}, "region"),
      fails("the cabinet in the top shelf", kNone, "there is a cabinet, but not in the top shelf",
            "region"),
      fails("all chairs in the living room", kNone, "there is a chair, but not in the living room",
            "region all"),
      fails("the cup in the garage", kBad, "garage", "region"),
      region("the kitchen", "kitchen", ""),
      // in / inside an object: the centroid in its box.
      ok("the box inside the table", {16}, "inside"),
      ok("the box in a dining table", {16}, "inside"),
      fails("the book in the cabinet", kNone, "there is a book, but not in the cabinet", "inside"),
      // Nesting.
      amb("the cup on the table in the living room", {12, 13}, "nesting on region"),
      ok("the cup on the box in the hall", {20}, "nesting on region"),
      ok("the bottle near the cup on the box", {9}, "nesting near on"),
      ok("the chair near the box next to the cup", {4}, "nesting near"),
      ok("the book on the cabinet right of the tv", {14}, "nesting on right"),
      fails("the cup on the table near the box", kNone,
            "there are cups, but none on the table near the box", "nesting on near"),
      // Orders: the goal form.
      ok("go to the oven", {2}, "order the").order(),
      ok("bring me to the nearest bottle", {9}, "order nearest").order(),
      ok("find a cup on the table", {12, 13}, "order a on").order(),
      ok("take me to the sofa", {17}, "order synonym").order(),
      ok("navigate to the clock", {18}, "order").order(),
      region("go to the kitchen", "kitchen", "order").order(),
      region("bring me to the living room", "living room", "order").order(),
  };
}

std::string ids(const std::vector<RankedObject>& objects) {
  std::string out;
  for (const auto& o : objects) out += (out.empty() ? "" : ",") + std::to_string(o.object.id);
  return "[" + out + "]";
}
std::string ids(const std::vector<std::uint32_t>& v) {
  std::string out;
  for (auto id : v) out += (out.empty() ? "" : ",") + std::to_string(id);
  return "[" + out + "]";
}

// Whether the answer is the row's; says what differs.
::testing::AssertionResult matches(const Row& row,
                                   const Result<PhraseAnswer, PhraseError>& answer) {
  if (row.error) {
    if (answer.ok()) {
      return ::testing::AssertionFailure()
             << "answered " << ids(answer->objects) << " instead of failing";
    }
    if (answer.error().code != *row.error) {
      return ::testing::AssertionFailure()
             << "error " << errorCodeName(answer.error().code) << ": " << answer.error().message;
    }
    const bool word = *row.error == ErrorCode::kInvalidArgument && !answer.error().word.empty();
    if (word ? answer.error().word != row.error_text
             : answer.error().message.find(row.error_text) == std::string::npos) {
      return ::testing::AssertionFailure()
             << "message \"" << answer.error().message << "\" lacks \"" << row.error_text << "\"";
    }
    return ::testing::AssertionSuccess();
  }
  if (!answer.ok()) return ::testing::AssertionFailure() << "failed: " << answer.error().message;
  const PhraseAnswer& a = answer.value();
  std::vector<std::uint32_t> got;
  for (const auto& o : a.objects) got.push_back(o.object.id);
  if (got != row.ids) {
    return ::testing::AssertionFailure() << "answered " << ids(a.objects) << ", expected "
                                         << ids(row.ids) << " (read as " << a.reading << ")";
  }
  if (a.ambiguous != row.ambiguous) {
    return ::testing::AssertionFailure() << "ambiguous is " << a.ambiguous;
  }
  if (row.count && a.count != *row.count) {
    return ::testing::AssertionFailure() << "count " << a.count << ", expected " << *row.count;
  }
  if (row.region && (!a.region || a.region->name != *row.region)) {
    return ::testing::AssertionFailure() << "no region " << *row.region << " in the answer";
  }
  if (!row.region && a.region) return ::testing::AssertionFailure() << "answered a region";
  if (a.goal != row.goal) return ::testing::AssertionFailure() << "goal is " << a.goal;
  return ::testing::AssertionSuccess();
}

}  // namespace

TEST(PhraseTable, TheTestRoomHasTheObjectsTheTableAssumes) {
  const auto objects = groundTruthObjects(testRoom());
  ASSERT_EQ(objects.size(), 20u);
  // The support the table relies on: cups 12 and 13 stand on table 11, the book on the cabinet,
  // cup 20 on box 7 (all to float rounding).
  EXPECT_NEAR(objects[11].box.min.z(), objects[10].box.max.z(), 1e-6);
  EXPECT_NEAR(objects[13].box.min.z(), objects[0].box.max.z(), 1e-6);
  EXPECT_NEAR(objects[19].box.min.z(), objects[6].box.max.z(), 1e-6);
  EXPECT_TRUE(validateRegions(testRegions()).ok());
}

TEST(PhraseTable, EveryPhraseIsAnsweredAsWorkedOut) {
  const auto objects = groundTruthObjects(testRoom());
  const auto regions = testRegions();
  const auto rows = phraseTable();
  ASSERT_GE(rows.size(), 60u);
  std::map<std::string, int> per_construct;
  std::size_t correct = 0;
  for (const Row& row : rows) {
    SCOPED_TRACE(row.phrase);
    for (const auto& c : row.constructs) ++per_construct[c];
    const Viewpoint view = row.from ? Viewpoint::at(*row.from) : Viewpoint::none();
    const auto answer = answerPhrase(row.phrase, objects, regions, view);
    const auto verdict = matches(row, answer);
    EXPECT_TRUE(verdict) << row.phrase;
    if (verdict) ++correct;
  }
  for (const char* c :
       {"class",   "plural",   "synonym", "typo",     "the",     "a",       "all",      "howmany",
        "nearest", "farthest", "largest", "smallest", "ordinal", "near",    "on",       "under",
        "above",   "below",    "between", "front",    "behind",  "left",    "right",    "seenfrom",
        "region",  "inside",   "nesting", "order",    "unknown", "nothing", "ambiguous"}) {
    EXPECT_GE(per_construct[c], 3) << "construct " << c << " has too few rows";
  }
  std::cout << "phrase table: " << correct << " of " << rows.size() << " rows answered correctly"
            << std::endl;
  RecordProperty("rows", static_cast<int>(rows.size()));
  RecordProperty("correct", static_cast<int>(correct));
  EXPECT_EQ(correct, rows.size());
}

TEST(PhraseTable, AnswersCarryTheParseTheCorrectionAndTheDistances) {
  const auto objects = groundTruthObjects(testRoom());
  const auto regions = testRegions();
  const auto a =
      answerPhrase("the second nearest cup on the tabel", objects, regions, Viewpoint::at(kRobot));
  ASSERT_TRUE(a.ok()) << a.error().message;
  ASSERT_EQ(a->parse.corrections.size(), 1u);
  EXPECT_EQ(a->parse.corrections[0].written, "tabel");
  EXPECT_EQ(a->parse.corrections[0].read_as, "table");
  EXPECT_EQ(a->parse.corrections[0].position, 6u);
  EXPECT_EQ(a->reading, "the #2 nearest cup [on: the dining table]");
  ASSERT_EQ(a->objects.size(), 1u);
  EXPECT_EQ(a->objects[0].object.id, 13u);
  EXPECT_EQ(a->rank_by, "distance_m");
  ASSERT_TRUE(a->objects[0].distance_m);
  EXPECT_NEAR(*a->objects[0].distance_m, std::sqrt(1.1 * 1.1 + 1.05 * 1.05 + 0.81 * 0.81), 1e-5);
  EXPECT_NEAR(a->objects[0].rank_value, *a->objects[0].distance_m, 1e-9);

  const auto none =
      answerPhrase("how many chairs are in the kitchen", objects, regions, Viewpoint::none());
  ASSERT_TRUE(none.ok());
  EXPECT_EQ(none->count, 0u);
  EXPECT_EQ(none->note, "there is a chair, but not in the kitchen");

  auto bad =
      answerPhrase("the oven", objects, {Region{"x", {{0, 0}, {1, 1}}, {}, {}}}, Viewpoint::none());
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().code, ErrorCode::kInvalidArgument);
}
