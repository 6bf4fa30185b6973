#include "learner/dyna_q.h"

#include <gtest/gtest.h>

#include <memory>

#include "core/base/parallel.h"
#include "core/base/rng.h"
#include "core/sim/arena.h"
#include "learner/trainer.h"

namespace ddq {
namespace {

DdqConfig SmallConfig(const std::string& algorithm, int planning_steps) {
  DdqConfig cfg = LoadConfig(
      "", {"run.arenas=4", "learner.algorithm=" + algorithm,
           "learner.planning_steps=" + std::to_string(planning_steps),
           "learner.learning_starts=500", "learner.model_warmup_updates=20", "train.episodes=40",
           "train.eval_interval=0", "train.eval_episodes=5", "learner.epsilon_decay_episodes=40"});
  return cfg;
}

TEST(DynaQ, PlanningStepsZeroIsExactlyDqn) {
  SyncTrainer dqn(SmallConfig("dqn", 0), "");
  SyncTrainer ddq0(SmallConfig("ddq", 0), "");
  dqn.Run(nullptr, nullptr);
  ddq0.Run(nullptr, nullptr);
  ASSERT_GT(dqn.agent().q().updates(), 100u);
  EXPECT_EQ(ddq0.agent().q().updates(), dqn.agent().q().updates());
  EXPECT_GT(ddq0.agent().model()->updates(), 0u);  // the model trained meanwhile
  EXPECT_EQ(ddq0.agent().q().q().FlattenParams(), dqn.agent().q().q().FlattenParams());
  ASSERT_EQ(ddq0.history().size(), dqn.history().size());
  for (size_t k = 0; k < dqn.history().size(); ++k)
    EXPECT_EQ(ddq0.history()[k].total_reward, dqn.history()[k].total_reward);
  // With planning, the Q-network takes a different path.
  SyncTrainer ddq4(SmallConfig("ddq", 4), "");
  ddq4.Run(nullptr, nullptr);
  EXPECT_GT(ddq4.agent().planning_updates(), 0u);
  EXPECT_NE(ddq4.agent().q().q().FlattenParams(), dqn.agent().q().q().FlattenParams());
}

TEST(DynaQ, BatchedPlanningIsDeterministicAndMakesTheSameUpdates) {
  auto run = [](bool batched, const std::string& fraction) {
    DdqConfig cfg = SmallConfig("ddq", 4);
    cfg.learner.batched_planning = batched;
    cfg.learner.imagined_fraction = std::stod(fraction);
    auto t = std::make_unique<SyncTrainer>(cfg, "");
    t->Run(nullptr, nullptr);
    return t;
  };
  for (const std::string fraction : {"0.5", "1"}) {
    const auto a = run(true, fraction), b = run(true, fraction), seq = run(false, fraction);
    // The same run twice: the same networks, bit for bit.
    EXPECT_EQ(a->agent().q().q().FlattenParams(), b->agent().q().q().FlattenParams()) << fraction;
    // As many planning updates as the step-by-step loop, on different imagined actions (the
    // policy before the step's first planning update), so a different path.
    ASSERT_GT(seq->agent().planning_updates(), 0u);
    EXPECT_EQ(a->agent().planning_updates(), seq->agent().planning_updates()) << fraction;
    EXPECT_EQ(a->agent().q().updates(), seq->agent().q().updates()) << fraction;
    EXPECT_NE(a->agent().q().q().FlattenParams(), seq->agent().q().q().FlattenParams());
  }
  // With one planning step there is nothing to batch: both are the same loop.
  DdqConfig one = SmallConfig("ddq", 1);
  SyncTrainer x(one, "");
  one.learner.batched_planning = false;
  SyncTrainer y(one, "");
  x.Run(nullptr, nullptr);
  y.Run(nullptr, nullptr);
  EXPECT_EQ(x.agent().q().q().FlattenParams(), y.agent().q().q().FlattenParams());
}

TEST(DynaQ, CountsLearnCallsAndTheirCpuTime) {
  SyncTrainer t(SmallConfig("ddq", 4), "");
  t.Run(nullptr, nullptr);
  // One Learn call per environment step, whether or not replay is past learning_starts.
  EXPECT_EQ(t.agent().learn_calls(), t.env_steps());
  EXPECT_GT(t.agent().learn_cpu_seconds(), 0.0);
  // It is this thread's CPU time inside the calls, so it cannot exceed the thread's total.
  EXPECT_LT(t.agent().learn_cpu_seconds(), ThisThreadCpuSeconds());
}

TEST(DynaQ, StateRewardFromObsMatchesTheArena) {
  ArenaDef d = DefaultArenaDef();
  // A tolerance wide enough that random play often earns the hold bonus, and a proximity margin
  // wide enough that robots starting round one box are inside it, so both terms are compared.
  d.hold_bonus = 0.5;
  d.reach_tolerance = 0.3;
  d.proximity_penalty = 0.25;
  d.proximity_margin = 0.8;
  // Not a state term: the observation does not give a robot's gap to a box exactly, so the
  // structured model learns the box ramp with the collision part (world_model.cc).
  d.box_proximity_penalty = 0;
  ArenaDef apart = d;
  apart.proximity_penalty = 0;
  Arena arena(d);
  Rng rng(8);
  int checked = 0, held = 0, near = 0;
  for (int e = 0; e < 20; ++e) {
    arena.Reset(MixSeed(9, uint64_t(e)));
    for (int s = 0; s < 35; ++s) {
      int act[kNumRobots];
      for (int& a : act) a = int(rng.Below(9));
      float r[kNumRobots], obs[kNumRobots * kObsDim];
      const auto before = arena.stats();
      arena.Step(act, r);
      arena.Observe(obs);
      const auto after = arena.stats();
      const bool contact =
          after.agent_collisions + after.object_collisions + after.obstacle_collisions >
          before.agent_collisions + before.object_collisions + before.obstacle_collisions;
      if (contact) continue;
      for (int i = 0; i < kNumRobots; ++i) {
        EXPECT_NEAR(StateRewardFromObs(d, obs + i * kObsDim), r[i], 2e-4f);
        ++checked;
        held += r[i] > 0.5f - 0.3f ? 1 : 0;
        const float* o = obs + i * kObsDim;
        near += StateRewardFromObs(d, o) < StateRewardFromObs(apart, o) - 1e-3f ? 1 : 0;
      }
    }
  }
  EXPECT_GT(checked, 1000);
  EXPECT_GT(held, 20);
  EXPECT_GT(near, 200);
}

TEST(DynaQ, StructuredModelLearnsOwnMotion) {
  ArenaDef d = DefaultArenaDef();
  d.penalty_scale = 1.0;  // the paper's -1 per contact, the scale the bounds below were set at
  // Also set without the proximity term, which adds the error of the imagined R offsets to the
  // reward (StateRewardFromObsMatchesTheArena checks that term from true observations).
  d.proximity_penalty = 0;
  LearnerDef def;
  def.model_hidden = 64;
  DynaQAgent agent(d, def, 3);
  // Random play into the replay buffer.
  VecArena vec(d, 8, 5, 1);
  Rng rng(2);
  std::vector<int> act(8 * kNumRobots);
  VecStep out;
  for (int s = 0; s < 400; ++s) {
    const std::vector<float> obs = vec.observations();
    std::vector<StaticRectSet> rects(8);
    for (int i = 0; i < 8; ++i) rects[i] = StaticRects(vec.arena(i).layout());
    for (int& a : act) a = int(rng.Below(9));
    vec.Step(act.data(), &out);
    for (int k = 0; k < 8 * kNumRobots; ++k)
      agent.Remember(&obs[size_t(k) * kObsDim], act[k], out.reward[k],
                     &out.next_obs[size_t(k) * kObsDim], false, rects[k / kNumRobots]);
  }
  WorldModel& m = *agent.model();
  Batch b;
  agent.replay().Sample(256, rng, &b);
  std::vector<float> pred(size_t(256) * kObsDim), rew(256);
  std::vector<StaticRectSet> batch_rects(256);
  for (int j = 0; j < 256; ++j) batch_rects[j] = agent.replay().rects(int(b.index[j]));
  auto error = [&] {
    m.Predict(b.obs.data(), b.action.data(), batch_rects.data(), 256, rng, pred.data(), rew.data());
    double e_pos = 0, e_rew = 0;
    for (int j = 0; j < 256; ++j) {
      for (int k = 0; k < 4; ++k)
        e_pos += std::fabs(pred[size_t(j) * kObsDim + k] - b.next_obs[size_t(j) * kObsDim + k]);
      e_rew += std::fabs(rew[j] - b.reward[j]);
    }
    return std::pair{e_pos / 256, e_rew / 256};
  };
  const auto [pos0, rew0] = error();
  Batch train;
  for (int u = 0; u < 3000; ++u) {
    agent.replay().Sample(64, rng, &train);
    m.Update(train);
  }
  const auto [pos1, rew1] = error();
  EXPECT_LT(pos1, 0.25 * pos0) << pos0 << " -> " << pos1;
  EXPECT_LT(pos1, 0.05);
  // The distance part is exact; only contacts (about one random transition in ten) are guessed.
  EXPECT_LT(rew1, 0.5 * rew0) << rew0 << " -> " << rew1;
  EXPECT_LT(rew1, 0.15);
}

}  // namespace
}  // namespace ddq
