#include "learner/planning_thread.h"

#include <gtest/gtest.h>

#include <memory>
#include <stdexcept>
#include <vector>

#include "learner/dyna_q.h"
#include "learner/trainer.h"

namespace ddq {
namespace {

TEST(PlanningThread, HandsOverStepsInOrderAndRunsJobAfterJob) {
  PlanningThread t;
  t.Finish();  // nothing started: a no-op
  for (int round = 0; round < 50; ++round) {
    std::vector<int> out(8, -1);
    t.Start([&] {
      for (int k = 0; k < 8; ++k) {
        out[size_t(k)] = round * 10 + k;
        t.Publish(k + 1);
      }
    });
    // Each published step is visible to the waiter once WaitFor says it is ready.
    for (int k = 0; k < 8; ++k) {
      ASSERT_GE(t.WaitFor(k + 1), k + 1);
      EXPECT_EQ(out[size_t(k)], round * 10 + k);
    }
    t.Finish();
  }
  EXPECT_GE(t.cpu_seconds(), 0.0);
}

TEST(PlanningThread, AJobThatPublishesLessEndsTheWait) {
  PlanningThread t;
  t.Start([&] { t.Publish(2); });
  EXPECT_EQ(t.WaitFor(5), 2);  // the job ended after 2: the waiter is not left hanging
  t.Finish();
  t.Start([] {});
  EXPECT_EQ(t.WaitFor(1), 0);
  t.Finish();
}

TEST(PlanningThread, RethrowsTheJobsErrorToTheCaller) {
  PlanningThread t;
  t.Start([] { throw std::runtime_error("model diverged"); });
  EXPECT_THROW(t.WaitFor(1), std::runtime_error);
  try {
    t.Finish();
    ADD_FAILURE() << "Finish did not rethrow";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "model diverged");
  }
  // The thread lives on for the next job.
  int ran = 0;
  t.Start([&] { ran = 1; });
  t.Finish();
  EXPECT_EQ(ran, 1);
}

TEST(PlanningThread, RefusesASecondStartAndFinishesARunningJobWhenDestroyed) {
  int ran = 0;
  {
    PlanningThread t;
    t.Start([&] { ran = 1; });
    EXPECT_THROW(t.Start([] {}), std::logic_error);
  }  // destroyed with the job unfinished: it completes, then the thread is joined
  EXPECT_EQ(ran, 1);
}

DdqConfig ThreadConfig(bool thread, bool batched, double epsilon) {
  DdqConfig cfg = LoadConfig(
      "", {"run.arenas=4", "learner.algorithm=ddq", "learner.planning_steps=4",
           "learner.learning_starts=500", "learner.model_warmup_updates=20", "train.episodes=30",
           "train.eval_interval=0", "train.eval_episodes=5", "learner.epsilon_decay_episodes=30"});
  cfg.learner.planning_thread = thread;
  cfg.learner.batched_planning = batched;
  if (epsilon >= 0) cfg.learner.epsilon_start = cfg.learner.epsilon_end = epsilon;
  return cfg;
}

std::unique_ptr<SyncTrainer> RunTrainer(const DdqConfig& cfg) {
  auto t = std::make_unique<SyncTrainer>(cfg, "");
  t->Run(nullptr, nullptr);
  return t;
}

TEST(DynaQPlanningThread, AtEpsilonOneItIsBitIdenticalToOneThread) {
  // With every action uniform, the policy copy the planning thread acts with makes no
  // difference: the same RNG draws in the same order give the same run, bit for bit. So the
  // hand-over loses, reorders and duplicates nothing.
  for (bool batched : {false, true}) {
    const auto one = RunTrainer(ThreadConfig(false, batched, 1.0));
    const auto two = RunTrainer(ThreadConfig(true, batched, 1.0));
    ASSERT_GT(one->agent().planning_updates(), 100u);
    EXPECT_EQ(two->agent().planning_updates(), one->agent().planning_updates());
    EXPECT_EQ(two->agent().q().updates(), one->agent().q().updates());
    EXPECT_EQ(two->agent().q().q().FlattenParams(), one->agent().q().q().FlattenParams())
        << "batched " << batched;
    EXPECT_EQ(two->agent().model()->transition().FlattenParams(),
              one->agent().model()->transition().FlattenParams());
    EXPECT_EQ(two->agent().model()->reward().FlattenParams(),
              one->agent().model()->reward().FlattenParams());
    EXPECT_EQ(two->agent().stats().plan_loss, one->agent().stats().plan_loss);
  }
}

TEST(DynaQPlanningThread, IsDeterministicWithTheSameUpdatesAsOneThread) {
  // At the schedule's epsilon the imagined actions come from the step's starting Q-network, so
  // the run takes its own path, but the same one every time, with the same number of updates.
  const auto a = RunTrainer(ThreadConfig(true, false, -1));
  const auto b = RunTrainer(ThreadConfig(true, false, -1));
  const auto one = RunTrainer(ThreadConfig(false, false, -1));
  EXPECT_EQ(a->agent().q().q().FlattenParams(), b->agent().q().q().FlattenParams());
  EXPECT_EQ(a->agent().model()->transition().FlattenParams(),
            b->agent().model()->transition().FlattenParams());
  ASSERT_EQ(a->history().size(), b->history().size());
  for (size_t k = 0; k < a->history().size(); ++k)
    EXPECT_EQ(a->history()[k].total_reward, b->history()[k].total_reward);
  ASSERT_GT(one->agent().planning_updates(), 100u);
  EXPECT_EQ(a->agent().planning_updates(), one->agent().planning_updates());
  EXPECT_EQ(a->agent().q().updates(), one->agent().q().updates());
  EXPECT_NE(a->agent().q().q().FlattenParams(), one->agent().q().q().FlattenParams());
  // Both threads' CPU time is counted.
  EXPECT_EQ(a->agent().learn_calls(), a->env_steps());
  EXPECT_GT(a->agent().learn_cpu_seconds(), 0.0);
}

TEST(DynaQPlanningThread, DqnAndNoPlanningNeedNoThread) {
  // DQN has no model: the key changes nothing.
  DdqConfig dqn = ThreadConfig(true, false, -1);
  dqn.learner.algorithm = Algorithm::kDqn;
  const auto with = RunTrainer(dqn);
  dqn.learner.planning_thread = false;
  const auto without = RunTrainer(dqn);
  EXPECT_EQ(with->agent().q().q().FlattenParams(), without->agent().q().q().FlattenParams());
  // K = 0: the model trains on the thread and no planning update is made.
  DdqConfig k0 = ThreadConfig(true, false, -1);
  k0.learner.planning_steps = 0;
  const auto t0 = RunTrainer(k0);
  k0.learner.planning_thread = false;
  const auto s0 = RunTrainer(k0);
  EXPECT_EQ(t0->agent().planning_updates(), 0u);
  EXPECT_EQ(t0->agent().q().q().FlattenParams(), s0->agent().q().q().FlattenParams());
  EXPECT_EQ(t0->agent().model()->transition().FlattenParams(),
            s0->agent().model()->transition().FlattenParams());
}

}  // namespace
}  // namespace ddq
