#include "core/sim/vec_arena.h"

#include <gtest/gtest.h>

#include "core/base/rng.h"

namespace ddq {
namespace {

// Runs `rounds` steps of M arenas with seeded random actions; returns the hash after each step
// and the finished episodes' rewards.
std::pair<std::vector<uint64_t>, std::vector<double>> RunArenas(int arenas, int threads,
                                                                int rounds) {
  VecArena vec(DefaultArenaDef(), arenas, 2024, threads);
  Rng rng(5);
  std::vector<int> act(size_t(arenas) * kNumRobots);
  std::vector<uint64_t> hashes;
  std::vector<double> rewards;
  VecStep out;
  for (int r = 0; r < rounds; ++r) {
    for (int& a : act) a = int(rng.Below(9));
    vec.Step(act.data(), &out);
    hashes.push_back(vec.StateHash());
    for (const auto& e : out.finished) rewards.push_back(e.total_reward);
  }
  return {hashes, rewards};
}

TEST(VecArena, DeterministicAcrossRunsAndThreadCounts) {
  const auto one = RunArenas(6, 1, 80);
  EXPECT_EQ(one, RunArenas(6, 1, 80));
  EXPECT_EQ(one, RunArenas(6, 2, 80));
  EXPECT_EQ(one, RunArenas(6, 4, 80));
  EXPECT_EQ(one.second.size(), 12u);  // 80 steps = 2 whole 35-step episodes per arena
}

TEST(VecArena, StepReturnsPerArenaResultsAndResets) {
  const ArenaDef d = DefaultArenaDef();
  VecArena vec(d, 3, 7, 1);
  std::vector<int> act(3 * kNumRobots, 0);
  VecStep out;
  for (int s = 0; s < d.episode_steps - 1; ++s) {
    vec.Step(act.data(), &out);
    EXPECT_TRUE(out.finished.empty());
    EXPECT_EQ(out.next_obs, vec.observations());
  }
  vec.Step(act.data(), &out);
  ASSERT_EQ(out.finished.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(out.done[i], 1);
    EXPECT_EQ(out.finished[i].seed, vec.EpisodeSeed(i, 0));
    EXPECT_EQ(vec.arena(i).step(), 0);  // reset to the next episode
    EXPECT_EQ(vec.episodes_started(i), 1u);
  }
  EXPECT_NE(out.next_obs, vec.observations());  // post-step vs fresh episode
  EXPECT_EQ(out.reward.size(), 3u * kNumRobots);
}

}  // namespace
}  // namespace ddq
