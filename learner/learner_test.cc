// The learner role on its own (episode counting, the eval cadence, snapshots, the checkpoint
// round trip) and end to end in one process: the acting loop -> InProcessExperience -> Learner ->
// InProcessWeights -> the acting loop, the shape of the service with the transport taken out.
#include "learner/learner.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include "actors/actor.h"
#include "core/io/snapshot_io.h"
#include "core/roles/in_process.h"
#include "tests/temp_tree.h"

namespace ddq {
namespace {

DdqConfig Small(int episodes, std::vector<std::string> extra = {}) {
  std::vector<std::string> sets = {"run.arenas=2",
                                   "run.threads=1",
                                   "learner.q_hidden=16",
                                   "learner.q_layers=1",
                                   "learner.learning_starts=128",
                                   "learner.batch_size=32",
                                   "learner.model_warmup_updates=5",
                                   "learner.planning_steps=1",
                                   "learner.epsilon_decay_episodes=8",
                                   "train.eval_interval=4",
                                   "train.eval_episodes=2",
                                   "train.episodes=" + std::to_string(episodes)};
  sets.insert(sets.end(), extra.begin(), extra.end());
  return LoadConfig("", sets);
}

EpisodeStats Episode(double reward, bool achieved = false) {
  EpisodeStats e;
  e.total_reward = reward;
  e.achieved = achieved;
  return e;
}

TEST(Learner, CountsEpisodesUntilTheBudgetAndNotOneMore) {
  Learner l(Small(5, {"train.eval_interval=0"}), false);
  for (int k = 0; k < 5; ++k) EXPECT_TRUE(l.TakeEpisode(Episode(-k))) << k;
  EXPECT_TRUE(l.budget_reached());
  EXPECT_FALSE(l.TakeEpisode(Episode(1)));
  EXPECT_FALSE(l.TakeEpisode(Episode(2)));
  ASSERT_EQ(l.history().size(), 5u);
  EXPECT_EQ(l.history().back().episode, 5u);
  EXPECT_EQ(l.history().back().total_reward, -4.0);
}

TEST(Learner, EvaluationFallsDueAtEachMultipleAndAtTheBudget) {
  Learner l(Small(10), false);  // every 4 episodes, budget 10
  std::vector<uint64_t> due_at;
  for (int k = 0; k < 12; ++k) {
    l.TakeEpisode(Episode(0));
    if (l.EvalDue()) {
      due_at.push_back(l.episodes());
      l.Evaluate();
      EXPECT_FALSE(l.EvalDue()) << "an evaluation is taken once";
    }
  }
  EXPECT_EQ(due_at, (std::vector<uint64_t>{4, 8, 10}));
  ASSERT_EQ(l.evals().size(), 3u);
  EXPECT_EQ(l.evals()[2].episode, 10u);
}

TEST(Learner, SeveralEpisodesAtOnceCrossingAMultipleMakeOneEvaluation) {
  // The synchronous trainer counts a step's M episodes, then asks.
  Learner l(Small(40), false);
  for (int k = 0; k < 3; ++k) l.TakeEpisode(Episode(0));
  EXPECT_FALSE(l.EvalDue());
  for (int k = 0; k < 6; ++k) l.TakeEpisode(Episode(0));  // 9: crossed 4 and 8
  ASSERT_TRUE(l.EvalDue());
  l.Evaluate();
  EXPECT_EQ(l.evals().back().episode, 9u);
  EXPECT_FALSE(l.EvalDue());
  for (int k = 0; k < 2; ++k) l.TakeEpisode(Episode(0));  // 11
  EXPECT_FALSE(l.EvalDue());
  l.TakeEpisode(Episode(0));  // 12
  EXPECT_TRUE(l.EvalDue());
}

TEST(Learner, EachEvaluationIsWrittenToEveryPointAndBestWhenItIsTheBest) {
  ddq::testing::TempTree tree("learner_snapshots");
  const std::string best = tree.path() + "/best.ddq", points = tree.path() + "/snapshots";
  Learner l(Small(8), false, SnapshotFiles{best, points});
  l.set_run_id("run-a");
  std::vector<std::string> written;
  for (int k = 0; k < 4; ++k) l.TakeEpisode(Episode(0));
  l.Evaluate(&written);
  ASSERT_EQ(written.size(), 2u) << "the first evaluation is the best so far";
  EXPECT_EQ(written[0], points + "/episode-000000004.ddq");
  EXPECT_EQ(written[1], best);
  const pb::Snapshot s = ReadSnapshot(written[0]);
  EXPECT_EQ(s.episodes(), 4u);
  EXPECT_EQ(s.run_id(), "run-a");
  EXPECT_TRUE(s.has_eval());
  EXPECT_EQ(ReadSnapshot(best).SerializeAsString().size(), s.SerializeAsString().size());
  // The same weights again cannot beat the best: every-point only.
  for (int k = 0; k < 4; ++k) l.TakeEpisode(Episode(0));
  written.clear();
  l.Evaluate(&written);
  EXPECT_EQ(written, (std::vector<std::string>{points + "/episode-000000008.ddq"}));
  EXPECT_EQ(ReadSnapshot(best).episodes(), 4u);
}

TEST(Learner, NoSnapshotFilesMeansNothingWritten) {
  ddq::testing::TempTree tree("learner_nofiles");
  Learner l(Small(4), false);
  for (int k = 0; k < 4; ++k) l.TakeEpisode(Episode(0));
  std::vector<std::string> written;
  l.Evaluate(&written);
  EXPECT_TRUE(written.empty());
  EXPECT_EQ(l.evals().size(), 1u);
}

TEST(Learner, VersionsClimbAboveTheWallClockAndNeverRepeat) {
  Learner l(Small(4), false);
  EXPECT_EQ(l.version(), 0u) << "unpublished: its Q updates";
  const uint64_t a = l.NextVersion(), b = l.NextVersion();
  EXPECT_GT(a, uint64_t(1) << 40);  // milliseconds since 1970, << 20
  EXPECT_GT(b, a);
  EXPECT_EQ(l.version(), b);
}

TEST(Learner, CheckpointRoundTripCarriesCountsCurvesAndCadence) {
  const DdqConfig cfg = Small(20);
  Learner a(cfg, true);
  a.set_run_id("run-b");
  for (int k = 0; k < 6; ++k) {
    a.TakeEpisode(Episode(-k, k % 2 == 0));
    if (a.EvalDue()) a.Evaluate();
  }
  a.set_transitions(1234);
  const uint64_t v = a.NextVersion();
  pb::Checkpoint c;
  a.SaveTo(&c);
  EXPECT_EQ(c.format_version(), Learner::kCheckpointFormat);

  Learner b(cfg, true);
  b.RestoreFrom(c);
  EXPECT_EQ(b.episodes(), 6u);
  EXPECT_EQ(b.transitions(), 1234u);
  EXPECT_EQ(b.version(), v);
  EXPECT_EQ(b.run_id(), "run-b");
  ASSERT_EQ(b.history().size(), 6u);
  EXPECT_EQ(b.history()[3].total_reward, -3.0);
  ASSERT_EQ(b.evals().size(), 1u);
  EXPECT_EQ(b.evals()[0].episode, 4u);
  EXPECT_GE(b.wall_seconds(), c.wall_seconds());
  EXPECT_EQ(b.weights().FlattenParams(), a.weights().FlattenParams());
  // The cadence carries on: nothing due at 6 or 7, due at 8.
  EXPECT_FALSE(b.EvalDue());
  b.TakeEpisode(Episode(0));
  EXPECT_FALSE(b.EvalDue());
  b.TakeEpisode(Episode(0));
  EXPECT_TRUE(b.EvalDue());

  pb::Checkpoint other = c;
  other.set_format_version(Learner::kCheckpointFormat + 1);
  Learner d(cfg, true);
  EXPECT_THROW(d.RestoreFrom(other), SnapshotError);
}

// The service's loop with the transport taken out: an actor on in-process weights and an
// in-process queue, and a learner that drains the queue, learns, and publishes.
TEST(LearnerEndToEnd, ActorFeedsTheLearnerInProcessAndActsOnWhatItPublishes) {
  const int kBudget = 8;  // 4 rounds of the actor's 2 arenas
  const DdqConfig cfg = Small(kBudget);
  Learner learner(cfg, false);
  InProcessExperience experience;
  InProcessWeights weights;
  const uint64_t first = learner.NextVersion();
  weights.Publish(learner.weights(), first, 0);
  ActorSetup setup;
  setup.arena_seed = ActorArenaSeed(cfg, 0);
  setup.batch_steps = 5;
  setup.epsilon = [&](uint64_t) { return learner.epsilon(); };
  Rng rng(5);
  Actor actor(cfg, setup, weights, experience, rng);

  std::vector<uint64_t> published = {first}, acted_with;
  uint64_t learn_calls = 0;
  for (int step = 0; step < 10000 && !learner.done(); ++step) {
    actor.Step();
    ExperienceBatch b;
    while (experience.TakeBatch(&b)) {
      acted_with.push_back(b.policy_version);
      learner.Ingest(b);
      if (learner.agent().replay().size() >= cfg.learner.learning_starts) {
        learner.Learn();
        ++learn_calls;
      }
    }
    EpisodeReport e;
    while (experience.TakeEpisode(&e))
      if (learner.TakeEpisode(e.stats) && learner.EvalDue()) learner.Evaluate();
    if (learn_calls > 0 && step % 10 == 9) {
      const uint64_t v = learner.NextVersion();
      weights.Publish(learner.weights(), v, learner.agent().q().updates());
      published.push_back(v);
    }
  }
  actor.Flush(nullptr, 0);
  ExperienceBatch b;
  while (experience.TakeBatch(&b)) learner.Ingest(b);

  EXPECT_TRUE(learner.budget_reached());
  EXPECT_EQ(learner.episodes(), uint64_t(kBudget));
  // Every transition played reached the replay, and the learner learnt from them.
  EXPECT_EQ(learner.transitions(), actor.counters().transitions);
  EXPECT_EQ(learner.transitions(), actor.counters().steps * uint64_t(cfg.run.arenas) * kNumRobots);
  EXPECT_GT(learner.agent().q().updates(), 0u);
  // The actor played every batch with a version the learner had published, and with more than
  // the first one: it took the learner's weights up as they came.
  ASSERT_FALSE(acted_with.empty());
  for (uint64_t v : acted_with)
    EXPECT_NE(std::find(published.begin(), published.end(), v), published.end()) << v;
  EXPECT_GT(acted_with.back(), published.front());
  // Evaluations at the cadence: 4 and 8 (the budget).
  ASSERT_EQ(learner.evals().size(), 2u);
  EXPECT_EQ(learner.evals()[0].episode, 4u);
  EXPECT_EQ(learner.evals()[1].episode, 8u);
}

}  // namespace
}  // namespace ddq
