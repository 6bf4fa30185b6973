#include "core/sim/oracle.h"

#include <gtest/gtest.h>

#include "core/sim/evaluate.h"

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

TEST(Evaluate, ContactLogHasOneRecordPerAgentContact) {
  // Random play bumps robots into each other often enough to check the log against the counts.
  const ArenaDef d = DefaultArenaDef();
  RandomController random(3);
  AgentContactLog log;
  const std::vector<EpisodeStats> eps = EvaluationEpisodes(d, random, 60, log.Observer());
  int total = 0;
  std::vector<int> per_episode(eps.size(), 0);
  for (const EpisodeStats& e : eps) total += e.agent_collisions;
  ASSERT_GT(total, 5);
  ASSERT_EQ(int(log.contacts().size()), total);
  for (const AgentContact& c : log.contacts()) {
    ASSERT_GE(c.episode, 0);
    ASSERT_LT(c.episode, int(eps.size()));
    ++per_episode[c.episode];
    EXPECT_EQ(c.seed, eps[c.episode].seed);
    EXPECT_GE(c.step, 1);
    EXPECT_LE(c.step, d.episode_steps);
    EXPECT_NE(c.robot_a, c.robot_b);
    // Taken at the end of the step the contact began in: the pair is still close.
    EXPECT_LT(c.centre_distance, 2.0f * float(d.robot_diameter)) << "episode " << c.episode;
    EXPECT_GE(c.target_distance_a, 0.0f);
    EXPECT_LE(c.speed_a, float(d.max_speed) + 1e-4f);
  }
  for (size_t k = 0; k < eps.size(); ++k) EXPECT_EQ(per_episode[k], eps[k].agent_collisions) << k;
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
