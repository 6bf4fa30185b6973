// Layout files: the shipped paper layouts load and are valid; defaults come from the grasp
// points; each invalid-layout reason and each malformed field is refused with its name.
#include "core/sim/layout_file.h"

#include <gtest/gtest.h>

#include "core/config/config.h"

namespace ddq {
namespace {

const char* kOne = R"(
boxes:
  - {size: [0.85, 0.43], center: [0.90, 1.50], angle_deg: 0}
  - {size: [0.58, 0.43], center: [3.10, 1.50], angle_deg: 90}
obstacles:
  - {size: [0.30, 0.15], center: [2.00, 0.90], angle_deg: 90}
  - {size: [0.30, 0.15], center: [2.00, 2.10], angle_deg: 90}
)";

// The error of parsing `yaml`, or "" when it parses.
std::string ErrorOf(const std::string& yaml) {
  try {
    ParseLayouts(ArenaDef{}, yaml, "f.yaml", "one");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(LayoutFile, ShipsThePapersLayouts) {
  const auto layouts =
      LoadLayouts(ArenaDef{}, std::string(DDQ_SOURCE_DIR) + "/configs/layouts/paper.yaml");
  ASSERT_EQ(layouts.size(), 3u);
  EXPECT_EQ(layouts[0].name, "paper");
  EXPECT_EQ(layouts[1].name, "layout1");
  EXPECT_EQ(layouts[2].name, "layout2");
  // The paper's gate: 0.90 m of clear space between the obstacles.
  const Layout& p = layouts[0].layout;
  const float gap =
      Distance(p.obstacles[0].center, p.obstacles[1].center) - 2 * p.obstacles[0].half.x;
  EXPECT_NEAR(gap, 0.90, 1e-5);
  // The medium box where the robots start, the small one where they re-form.
  EXPECT_NEAR(2 * p.boxes[0].half.x, 0.85, 1e-6);
  EXPECT_NEAR(2 * p.boxes[1].half.x, 0.58, 1e-6);
  for (const auto& l : layouts) EXPECT_EQ(CheckLayout(ArenaDef{}, l.layout), "") << l.name;
}

TEST(LayoutFile, OneLayoutTakesTheGraspPointsAndDegrees) {
  const auto l = ParseLayouts(ArenaDef{}, kOne, "f.yaml", "one");
  ASSERT_EQ(l.size(), 1u);
  EXPECT_EQ(l[0].name, "one");
  const Layout& a = l[0].layout;
  EXPECT_NEAR(a.boxes[1].angle, 3.14159265f / 2, 1e-6);
  const auto starts = GraspPoints(ArenaDef{}, a.boxes[0]);
  const auto targets = GraspPoints(ArenaDef{}, a.boxes[1]);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(a.starts[size_t(i)].x, starts[size_t(i)].x);
    EXPECT_EQ(a.targets[size_t(i)].y, targets[size_t(i)].y);
  }
  // Given starts and targets replace them.
  const auto given = ParseLayouts(ArenaDef{},
                                  std::string(kOne) +
                                      "starts: [[0.5, 0.5], [0.7, 0.5], [0.9, 0.5]]\n"
                                      "targets: [[3.5, 0.5], [3.5, 0.7], [3.5, 0.9]]\n",
                                  "f.yaml", "one");
  EXPECT_FLOAT_EQ(given[0].layout.starts[1].x, 0.7f);
  EXPECT_FLOAT_EQ(given[0].layout.targets[2].y, 0.9f);
}

TEST(LayoutFile, RefusesEachInvalidLayoutWithItsReason) {
  const std::string base = kOne;
  auto with = [&](const std::string& from, const std::string& to) {
    std::string s = base;
    s.replace(s.find(from), from.size(), to);
    return s;
  };
  // Outside the field.
  EXPECT_NE(ErrorOf(with("center: [3.10, 1.50]", "center: [3.90, 1.50]")).find("outside the field"),
            std::string::npos);
  // Overlapping bodies.
  EXPECT_NE(ErrorOf(with("center: [2.00, 0.90]", "center: [3.10, 1.40]")).find("overlaps"),
            std::string::npos);
  // A start or target inside a body.
  EXPECT_NE(ErrorOf(base + "starts: [[2.0, 0.9], [0.7, 0.5], [0.9, 0.5]]\n").find("start"),
            std::string::npos);
  EXPECT_NE(ErrorOf(base + "targets: [[3.1, 1.5], [3.5, 0.7], [3.5, 0.9]]\n").find("target"),
            std::string::npos);
  // A target unreachable from the starts: a wall of obstacles across the field.
  const std::string walled = R"(
boxes:
  - {size: [0.85, 0.43], center: [0.90, 1.50], angle_deg: 0}
  - {size: [0.58, 0.43], center: [3.10, 1.50], angle_deg: 0}
obstacles:
  - {size: [1.47, 0.15], center: [2.00, 0.745], angle_deg: 90}
  - {size: [1.47, 0.15], center: [2.00, 2.255], angle_deg: 90}
)";
  EXPECT_NE(ErrorOf(walled).find("unreachable"), std::string::npos) << ErrorOf(walled);
  // Every refusal names the file.
  EXPECT_EQ(ErrorOf(walled).rfind("f.yaml", 0), 0u);
}

TEST(LayoutFile, RefusesMalformedFieldsByName) {
  const std::string base = kOne;
  EXPECT_NE(ErrorOf("boxes: [1, 2]\nobstacles: [1, 2]\n").find("f.yaml: boxes[0]: must be"),
            std::string::npos)
      << ErrorOf("boxes: [1, 2]\nobstacles: [1, 2]\n");
  // No obstacles is an empty field, and more than a layout holds is refused by count.
  const auto open = ParseLayouts(ArenaDef{}, base.substr(0, base.find("obstacles")), "f.yaml", "f");
  ASSERT_EQ(open.size(), 1u);
  EXPECT_EQ(ObstacleCount(open[0].layout), 0);
  EXPECT_EQ(open[0].layout.family, ObstacleFamily::kFile);
  std::string seven = base.substr(0, base.find("obstacles")) + "obstacles:\n";
  for (int k = 0; k < 7; ++k)
    seven += "  - {size: [0.1, 0.1], center: [" + std::to_string(0.3 + 0.4 * k) + ", 0.2]}\n";
  EXPECT_NE(ErrorOf(seven).find("f.yaml: obstacles: lists 7 obstacles; a layout holds at most 6"),
            std::string::npos)
      << ErrorOf(seven);
  EXPECT_NE(ErrorOf(base.substr(0, base.find("obstacles")) + "obstacles: {a: 1}\n")
                .find("obstacles: must be a list"),
            std::string::npos);
  std::string three_boxes = base;
  three_boxes.insert(three_boxes.find("obstacles"),
                     "  - {size: [0.5, 0.4], center: [2.0, 2.7], angle_deg: 0}\n");
  EXPECT_NE(ErrorOf(three_boxes).find("exactly 2 boxes"), std::string::npos);
  std::string bad_size = base;
  bad_size.replace(bad_size.find("[0.85, 0.43]"), 12, "[0.85, -1]");
  EXPECT_NE(ErrorOf(bad_size).find("boxes[0].size"), std::string::npos);
  std::string word = base;
  word.replace(word.find("angle_deg: 0"), 12, "angle_deg: ten");
  EXPECT_NE(ErrorOf(word).find("boxes[0].angle_deg: must be a number"), std::string::npos);
  EXPECT_NE(ErrorOf(base + "colour: red\n").find("colour: unknown key"), std::string::npos);
  EXPECT_NE(ErrorOf("[1, 2, 3]").find("must hold a layout"), std::string::npos);
  EXPECT_NE(ErrorOf("boxes: [").find("not valid YAML"), std::string::npos);
  EXPECT_THROW(LoadLayouts(ArenaDef{}, "/nonexistent/layouts.yaml"), ConfigError);
  // Regression (fuzz_yaml): a key that is a list or a map threw YAML::TypedBadConversion.
  EXPECT_NE(ErrorOf("? [a, b]\n: 1\n").find("a key must be a plain name"), std::string::npos);
  EXPECT_NE(ErrorOf(base + "? {x: 1}\n: 2\n").find("a key must be a plain name"),
            std::string::npos);
  // A named layout's errors name it.
  EXPECT_NE(ErrorOf("lab:\n  boxes: []\n").find("f.yaml: lab.boxes"), std::string::npos);
}

TEST(LayoutFile, FindLayoutTakesTheFirstOrTheNamedOneAndListsTheNamesOtherwise) {
  const auto layouts =
      LoadLayouts(ArenaDef{}, std::string(DDQ_SOURCE_DIR) + "/configs/layouts/paper.yaml");
  ASSERT_GE(layouts.size(), 2u);
  EXPECT_EQ(&FindLayout(layouts, "", "paper.yaml"), &layouts[0]);
  EXPECT_EQ(&FindLayout(layouts, layouts[1].name, "paper.yaml"), &layouts[1]);
  try {
    FindLayout(layouts, "nowhere", "paper.yaml");
    ADD_FAILURE() << "an unknown name was found";
  } catch (const ConfigError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("'nowhere'"), std::string::npos) << what;
    EXPECT_NE(what.find(layouts[0].name + ", " + layouts[1].name), std::string::npos) << what;
  }
  EXPECT_THROW(FindLayout({}, "", "empty.yaml"), ConfigError);
}

}  // namespace
}  // namespace ddq
