// ddq twin-study's parts: which episodes it plays, how it sums them up, and one comparison's
// shape (the simulated and the twin trajectories side by side, errors measured from the first).
#include "twin/twin_study.h"

#include <gtest/gtest.h>

#include "core/policy/q_policy.h"
#include "core/sim/evaluate.h"

namespace ddq {
namespace {

TEST(TwinStudy, EvaluationLayoutsByDefaultAndAFilesLayoutsWithJitteredRepeats) {
  const ArenaDef def = DefaultArenaDef();
  const auto eval = TwinStudyEpisodes(def, nullptr, 0);
  ASSERT_EQ(eval.size(), 100u);
  EXPECT_EQ(eval[7].name, "eval-7");
  EXPECT_EQ(eval[7].seed, EvalSeed(7));
  std::vector<NamedLayout> file = {{"a", GenerateLayout(def, 1)}, {"b", GenerateLayout(def, 2)}};
  const auto once = TwinStudyEpisodes(def, &file, 0);
  ASSERT_EQ(once.size(), 2u);
  EXPECT_EQ(once[1].name, "b");
  EXPECT_EQ(once[0].layout.starts[0].x, file[0].layout.starts[0].x) << "the file's own starts";
  const auto thrice = TwinStudyEpisodes(def, &file, 3);
  ASSERT_EQ(thrice.size(), 6u);
  EXPECT_EQ(thrice[0].name, "a-0");
  EXPECT_EQ(thrice[4].name, "b-1");
  EXPECT_EQ(thrice[3].layout.starts[0].x, file[1].layout.starts[0].x);
  bool jittered = false;
  for (int r = 0; r < kNumRobots; ++r)
    jittered |= thrice[4].layout.starts[r].x != file[1].layout.starts[r].x;
  EXPECT_TRUE(jittered) << "a repeat starts elsewhere";
}

TwinComparison Comparison(bool sim, bool mec, bool pid, double rms, double max) {
  TwinComparison c;
  c.sim.achieved = sim, c.mec.achieved = mec, c.pid.achieved = pid;
  c.rms_mec = {rms, rms, rms};
  c.rms_pid = {2 * rms, 2 * rms, 2 * rms};
  c.max_mec = {0, max, 0};
  c.max_pid = {0, 0, 2 * max};
  return c;
}

TEST(TwinStudy, SummaryAveragesErrorsKeepsTheLargestAndCountsOfTheSimulationsSuccesses) {
  const TwinStudySummary s = SummariseTwinStudy(
      {Comparison(true, true, false, 0.1, 0.3), Comparison(true, false, false, 0.3, 0.5),
       Comparison(false, true, true, 0.2, 0.1), Comparison(true, true, true, 0.2, 0.2)});
  EXPECT_EQ(s.episodes, 4);
  EXPECT_DOUBLE_EQ(s.rms_mec, 0.2);
  EXPECT_DOUBLE_EQ(s.rms_pid, 0.4);
  EXPECT_DOUBLE_EQ(s.max_mec, 0.5);
  EXPECT_DOUBLE_EQ(s.max_pid, 1.0);
  EXPECT_DOUBLE_EQ(s.achievement_sim, 0.75);
  EXPECT_DOUBLE_EQ(s.achievement_mec, 0.75);
  EXPECT_DOUBLE_EQ(s.achievement_pid, 0.5);
  EXPECT_DOUBLE_EQ(s.mec_reached_of_sim, 2.0 / 3.0);  // the third reached without the sim
  EXPECT_DOUBLE_EQ(s.pid_reached_of_sim, 1.0 / 3.0);
  const TwinStudySummary none = SummariseTwinStudy({});
  EXPECT_EQ(none.episodes, 0);
  EXPECT_DOUBLE_EQ(none.mec_reached_of_sim, 0.0);
}

TEST(TwinStudy, AComparisonHasTheSimulatedAndBothTwinPathsFromOneStart) {
  DdqConfig cfg;
  Rng rng(4);
  const nn::Mlp q(QLayerSizes(cfg.learner, cfg.arena.NumActions()), rng);
  const Layout layout = GenerateLayout(cfg.arena, EvalSeed(0));
  const TwinComparison c = CompareOnTwin(cfg, q, layout, EvalSeed(0), 1);
  ASSERT_EQ(c.sim.path.size(), size_t(cfg.arena.episode_steps) + 1);
  ASSERT_EQ(c.mec.path.size(), c.sim.path.size());
  ASSERT_EQ(c.pid.path.size(), c.sim.path.size());
  for (int r = 0; r < kNumRobots; ++r) {
    EXPECT_EQ(c.mec.path[0][r].x, c.sim.path[0][r].x) << r;
    EXPECT_GE(c.rms_mec[r], 0.0);
    EXPECT_GE(c.max_mec[r], c.rms_mec[r]) << "the largest error is at least the RMS";
    EXPECT_GE(c.max_pid[r], c.rms_pid[r]);
  }
}

}  // namespace
}  // namespace ddq
