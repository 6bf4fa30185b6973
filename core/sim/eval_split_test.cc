// The three seed sets (training, validation, test) never share a layout seed, and the two
// held-out sets give different layouts.
#include <gtest/gtest.h>

#include <unordered_set>

#include "core/config/config.h"
#include "core/sim/evaluate.h"
#include "core/sim/layout.h"
#include "core/sim/vec_arena.h"

namespace ddq {
namespace {

constexpr int kHeldOut = 10000;

TEST(EvalSplit, ValidationAndTestSeedsAreDisjoint) {
  std::unordered_set<uint64_t> validation;
  for (int k = 0; k < kHeldOut; ++k) validation.insert(EvalSeed(k));
  ASSERT_EQ(validation.size(), size_t(kHeldOut));
  for (int k = 0; k < kHeldOut; ++k) EXPECT_EQ(validation.count(TestSeed(k)), 0u) << k;
  EXPECT_EQ(SplitSeed(EvalSplit::kValidation, 7), EvalSeed(7));
  EXPECT_EQ(SplitSeed(EvalSplit::kTest, 7), TestSeed(7));
}

TEST(EvalSplit, TrainingNeverDrawsAHeldOutSeed) {
  std::unordered_set<uint64_t> held_out;
  for (int k = 0; k < kHeldOut; ++k) held_out.insert(EvalSeed(k)), held_out.insert(TestSeed(k));
  // Several run seeds, every arena of a default run, the default study's whole budget.
  for (uint64_t run_seed : {1ull, 2ull, 3ull, 42ull}) {
    VecArena vec(DefaultArenaDef(), 8, run_seed, 1);
    int hits = 0;
    for (int a = 0; a < 8; ++a)
      for (uint64_t e = 0; e < 60000 / 8 + 1; ++e)
        hits += int(held_out.count(vec.EpisodeSeed(a, e)));
    EXPECT_EQ(hits, 0) << "run seed " << run_seed;
  }
}

TEST(EvalSplit, HeldOutSetsGiveDifferentLayouts) {
  const ArenaDef def = DefaultArenaDef();
  for (int k = 0; k < 20; ++k) {
    const Layout v = GenerateLayout(def, EvalSeed(k)), t = GenerateLayout(def, TestSeed(k));
    EXPECT_NE(v.starts[0].x, t.starts[0].x) << k;
  }
}

TEST(EvalSplit, ParsesItsNamesAndRefusesOthers) {
  EXPECT_EQ(ParseEvalSplit("test"), EvalSplit::kTest);
  EXPECT_EQ(ParseEvalSplit("validation"), EvalSplit::kValidation);
  EXPECT_STREQ(EvalSplitName(EvalSplit::kTest), "test");
  try {
    ParseEvalSplit("train");
    FAIL() << "accepted 'train'";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("validation, test"), std::string::npos) << e.what();
  }
}

std::vector<EvalPoint> Points(std::vector<std::pair<double, double>> achievement_reward) {
  std::vector<EvalPoint> out;
  uint64_t episode = 0;
  for (auto [a, r] : achievement_reward) {
    EvalPoint p;
    p.episode = episode += 1000;
    p.metrics.achievement_rate = a;
    p.metrics.mean_reward = r;
    out.push_back(p);
  }
  return out;
}

TEST(EvalSplit, BestPointAndEarlyStopping) {
  EXPECT_EQ(BestEvalIndex({}), -1);
  EXPECT_FALSE(EarlyStopReached({}, 3));
  // Achievement first, then reward; the earliest of equals.
  const auto e = Points({{0.5, -60}, {0.9, -55}, {0.9, -54}, {0.8, -50}, {0.9, -54}});
  EXPECT_EQ(BestEvalIndex(e), 2);
  EXPECT_FALSE(EarlyStopReached(e, 0));  // off
  EXPECT_TRUE(EarlyStopReached(e, 1));
  EXPECT_TRUE(EarlyStopReached(e, 2));  // two points after the best
  EXPECT_FALSE(EarlyStopReached(e, 3));
}

}  // namespace
}  // namespace ddq
