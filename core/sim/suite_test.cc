#include "core/sim/suite.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>

#include "core/config/config.h"
#include "core/config/oracle_def.h"
#include "core/sim/oracle.h"
#include "tests/temp_tree.h"

namespace ddq {
namespace {

ArenaDef Wide() {
  ArenaDef d = DefaultArenaDef();
  d.family_wall = 1, d.family_blocks = 1, d.box_size_jitter = 0.2, d.max_box_distance = 3.0;
  d.actuation_gain_spread = 0.1;
  return d;
}

TEST(Suite, AFamilyIsItsOwnWorldWhateverThePolicyTrainedOn) {
  const Suite s = ParseSuite(Wide(), R"(
episodes: 7
families:
  gate: {}
  wall_door:
    arena: {family_gate: 0, family_wall: 1, door_width_min: 0.7, door_width_max: 1.0}
)",
                             "suite.yaml", ".");
  EXPECT_EQ(s.episodes, 7);
  ASSERT_EQ(s.families.size(), 2u);
  const ArenaDef& gate = s.families[0].arena;
  EXPECT_EQ(s.families[0].name, "gate");
  // The policy's world distribution is not the family's: back to the paper's.
  EXPECT_EQ(gate.family_wall, 0);
  EXPECT_EQ(gate.family_blocks, 0);
  EXPECT_EQ(gate.box_size_jitter, 0);
  EXPECT_EQ(gate.max_box_distance, DefaultArenaDef().max_box_distance);
  EXPECT_EQ(gate.actuation_gain_spread, 0);
  const ArenaDef& wall = s.families[1].arena;
  EXPECT_EQ(wall.family_gate, 0);
  EXPECT_EQ(wall.family_wall, 1);
  EXPECT_DOUBLE_EQ(wall.door_width_min, 0.7);
  EXPECT_TRUE(s.families[1].layouts.empty());
  EXPECT_EQ(&FindFamily(s, "wall_door", "suite.yaml"), &s.families[1]);
  // PerfectRobots turns off only the robots' errors; the world stays the policy's.
  const ArenaDef perfect = PerfectRobots(Wide());
  EXPECT_EQ(perfect.actuation_gain_spread, 0);
  EXPECT_EQ(perfect.family_wall, 1);
  EXPECT_EQ(perfect.max_box_distance, 3.0);
  try {
    FindFamily(s, "attic", "suite.yaml");
    ADD_FAILURE() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_STREQ(e.what(), "family 'attic': suite.yaml has gate, wall_door");
  }
}

TEST(Suite, BadSuitesNameTheFamilyAndTheKey) {
  auto error = [](const std::string& yaml) {
    try {
      ParseSuite(DefaultArenaDef(), yaml, "s.yaml", ".");
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(error("families: {a: {arena: {no_such_key: 1}}}").find("no_such_key"),
            std::string::npos);
  EXPECT_NE(error("families: {a: {arena: {door_width_min: 9}}}").find("door_width_min"),
            std::string::npos);
  EXPECT_NE(error("families: {a: {arena: {door_width_min: 1.2, door_width_max: 0.8}}}")
                .find("door_width_max"),
            std::string::npos);
  EXPECT_NE(error("families: {a: {layout: x.yaml}}").find("families.a.layout"), std::string::npos);
  EXPECT_NE(error("families: {a: {layouts: missing.yaml}}").find("missing.yaml"),
            std::string::npos);
  EXPECT_NE(error("episodes: 0\nfamilies: {a: {}}").find("episodes"), std::string::npos);
  EXPECT_NE(error("episodes: 5").find("families"), std::string::npos);
  EXPECT_NE(error("families: [a, b]").find("families"), std::string::npos);
  EXPECT_NE(error("[").find("not valid YAML"), std::string::npos);
  // A world too tight to hold a layout is refused when the suite is read.
  EXPECT_NE(error("families: {a: {arena: {family_gate: 0, family_blocks: 1, blocks_min: 6, "
                  "blocks_max: 6, block_length_min: 1.5, block_length_max: 1.5, "
                  "block_width_min: 0.8, block_width_max: 0.8}}}")
                .find("families.a"),
            std::string::npos);
}

TEST(Suite, FileFamiliesResolveAgainstTheSuitesFolderAndCycleTheirLayouts) {
  const std::filesystem::path dir = testing::OwnedDir("suite");
  std::filesystem::create_directories(dir / "layouts");
  std::ofstream(dir / "layouts" / "two.yaml") << R"(
open:
  boxes:
    - {size: [0.58, 0.43], center: [1.0, 1.5]}
    - {size: [0.58, 0.43], center: [3.0, 1.5]}
one_wall:
  boxes:
    - {size: [0.58, 0.43], center: [1.0, 1.5]}
    - {size: [0.58, 0.43], center: [3.0, 1.5]}
  obstacles:
    - {size: [0.15, 1.6], center: [2.0, 0.8]}
)";
  std::ofstream(dir / "suite.yaml") << "families: {files: {layouts: layouts/two.yaml}}\n";
  const Suite s = LoadSuite(DefaultArenaDef(), (dir / "suite.yaml").string());
  ASSERT_EQ(s.families.size(), 1u);
  ASSERT_EQ(s.families[0].layouts.size(), 2u);
  EXPECT_EQ(ObstacleCount(s.families[0].layouts[0].layout), 0);
  EXPECT_EQ(ObstacleCount(s.families[0].layouts[1].layout), 1);
  Oracle oracle(s.families[0].arena, OracleDef{});
  const auto eps = SuiteEpisodes(s.families[0], oracle, 4, EvalSplit::kTest);
  ASSERT_EQ(eps.size(), 4u);
  for (const EpisodeStats& e : eps) EXPECT_TRUE(e.achieved) << "seed " << e.seed;
  std::filesystem::remove_all(dir);
}

TEST(Suite, EachFamilyHasItsOwnSeedsAndTheSplitsNeverMeet) {
  std::set<uint64_t> validation, test;
  for (int k = 0; k < 2000; ++k) {
    validation.insert(SuiteSeed("wall_door", EvalSplit::kValidation, k));
    test.insert(SuiteSeed("wall_door", EvalSplit::kTest, k));
  }
  for (uint64_t s : test) EXPECT_EQ(validation.count(s), 0u);
  EXPECT_NE(SuiteSeed("wall_door", EvalSplit::kTest, 0), SuiteSeed("gate", EvalSplit::kTest, 0));
  // Nor are they the plain split's layouts that the trainers evaluate on.
  EXPECT_NE(SuiteSeed("gate", EvalSplit::kValidation, 0), EvalSeed(0));
}

// Every generated family of the shipped suite draws valid layouts of its own world, on both
// splits. Regression: far_corners (boxes 2.8-3.6 m apart) needs thousands of rejections for some
// seeds, and one test seed ran out of the generator's old 5,000 attempts.
TEST(Suite, EveryShippedFamilyDrawsValidLayouts) {
  const Suite s = LoadSuite(DefaultArenaDef(), DDQ_SOURCE_DIR "/configs/suite.yaml");
  ASSERT_EQ(s.families.size(), 7u);
  for (const SuiteFamily& f : s.families) {
    if (!f.layouts.empty()) continue;
    for (EvalSplit split : {EvalSplit::kValidation, EvalSplit::kTest}) {
      for (int k = 0; k < 150; ++k) {
        const Layout l = GenerateLayout(f.arena, SuiteSeed(f.name, split, k));
        ASSERT_EQ(CheckLayout(f.arena, l), "") << f.name << " " << k;
        const float d = Distance(l.boxes[0].center, l.boxes[1].center);
        ASSERT_GE(d, f.arena.min_box_distance - 1e-4) << f.name;
        ASSERT_LE(d, f.arena.max_box_distance + 1e-4) << f.name;
      }
    }
  }
  // The seed that ran out.
  for (const SuiteFamily& f : s.families) {
    if (f.name == "far_corners") {
      EXPECT_NO_THROW(GenerateLayout(f.arena, 10879421939871035606ull));
    }
  }
}

// The oracle solves the wall family's layouts: the door is found and passed.
TEST(Suite, TheOracleFindsTheDoor) {
  const Suite s =
      ParseSuite(DefaultArenaDef(), "families: {wall: {arena: {family_gate: 0, family_wall: 1}}}",
                 "s.yaml", ".");
  Oracle oracle(s.families[0].arena, OracleDef{});
  const auto a = SuiteEpisodes(s.families[0], oracle, 20, EvalSplit::kValidation);
  const auto b = SuiteEpisodes(s.families[0], oracle, 20, EvalSplit::kValidation);
  int achieved = 0;
  for (size_t k = 0; k < a.size(); ++k) {
    achieved += a[k].achieved;
    EXPECT_EQ(a[k].total_reward, b[k].total_reward) << "episode " << k << " is deterministic";
  }
  EXPECT_GE(achieved, 17) << "of 20";
}

// A controller that always picks action 0 for every robot.
class Fixed : public Controller {
 public:
  void Act(const Arena&, const float*, int* actions) override {
    for (int r = 0; r < kNumRobots; ++r) actions[r] = 0;
  }
};

TEST(Suite, ComparingOnASuitePoolsEveryFamilyAlikeAndNamesTheWorst) {
  const Suite s = ParseSuite(DefaultArenaDef(), R"(
episodes: 3
families:
  gate: {}
  wall_door:
    arena: {family_gate: 0, family_wall: 1, door_width_min: 0.7, door_width_max: 1.0}
)",
                             "suite.yaml", ".");
  Fixed still;
  const OracleDef od;
  const SuiteReport r = CompareOnSuite(s, still, &od, 0, EvalSplit::kValidation);
  EXPECT_EQ(r.episodes_per_family, 3);  // the suite's own count
  ASSERT_EQ(r.families.size(), 2u);
  EXPECT_EQ(r.families[1].name, "wall_door");
  std::vector<EpisodeStats> pooled;
  for (const SuiteFamily& f : s.families) {
    const auto eps = SuiteEpisodes(f, still, 3, EvalSplit::kValidation);
    pooled.insert(pooled.end(), eps.begin(), eps.end());
  }
  const EvalMetrics want = Summarise(pooled);
  EXPECT_EQ(r.policy.episodes, 6);
  EXPECT_DOUBLE_EQ(r.policy.mean_reward, want.mean_reward);
  for (const SuiteFamilyReport& f : r.families) {
    EXPECT_EQ(f.policy.episodes, 3) << f.name;
    ASSERT_TRUE(f.oracle.has_value()) << f.name;
    EXPECT_GE(f.oracle->achievement_rate, f.policy.achievement_rate) << f.name;
    EXPECT_GE(f.policy.achievement_rate, r.worst_achievement_rate) << f.name;
  }
  ASSERT_TRUE(r.oracle.has_value());
  EXPECT_GT(r.oracle->achievement_rate, 0.5);
  // Without the oracle, and with a count of its own.
  const SuiteReport alone = CompareOnSuite(s, still, nullptr, 2, EvalSplit::kValidation);
  EXPECT_EQ(alone.policy.episodes, 4);
  EXPECT_FALSE(alone.oracle.has_value());
  EXPECT_FALSE(alone.families[0].oracle.has_value());
}

}  // namespace
}  // namespace ddq
