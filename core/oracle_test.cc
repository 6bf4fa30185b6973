#include "core/oracle.h"

#include <gtest/gtest.h>

#include "core/evaluate.h"

namespace ddq {
namespace {

TEST(Oracle, SolvesRandomLayouts) {
  const ArenaDef d = DefaultArenaDef();
  Oracle oracle(d, OracleDef{});
  const EvalMetrics m = Evaluate(d, oracle, 100);
  EXPECT_EQ(m.episodes, 100);
  EXPECT_GE(m.achievement_rate, 0.95);
  RandomController random(1);
  const EvalMetrics r = Evaluate(d, random, 100);
  EXPECT_LT(r.achievement_rate, 0.05);
  EXPECT_GT(m.mean_reward, r.mean_reward + 20);  // far better than random on the same seeds
}

TEST(Oracle, AssignmentIsAPermutation) {
  const ArenaDef d = DefaultArenaDef();
  Oracle oracle(d, OracleDef{});
  Arena arena(d);
  for (uint64_t seed = 0; seed < 20; ++seed) {
    arena.Reset(seed);
    oracle.Reset(arena);
    const auto& a = oracle.assignment();
    EXPECT_NE(a[0], a[1]);
    EXPECT_NE(a[1], a[2]);
    EXPECT_NE(a[0], a[2]);
  }
}

}  // namespace
}  // namespace ddq
