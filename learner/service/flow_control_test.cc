#include "learner/service/flow_control.h"

#include <gtest/gtest.h>

namespace ddq {
namespace {

DdqConfig Cfg() {
  // 8 arenas x 3 robots = 24 transitions per step; batch 128, one update per step: the
  // synchronous trainer's 128 / 24 = 5.33 samples per insert.
  return LoadConfig("", {"run.arenas=8", "learner.batch_size=128", "learner.updates_per_step=1",
                         "learner.learning_starts=2000", "service.insert_slack=240"});
}

TEST(FlowControl, LearnsOncePerInsertsThatCoverABatchAtTheTargetRatio) {
  FlowControl f(Cfg());
  EXPECT_NEAR(f.target_samples_per_insert(), 128.0 / 24.0, 1e-12);
  EXPECT_FALSE(f.LearnAllowed(1999));  // warm-up: no learning before learning_starts
  EXPECT_TRUE(f.InsertAllowed(1999));  // and inserts are never held back then
  f.Inserted(2000);
  EXPECT_FALSE(f.LearnAllowed(2000));  // nothing counted yet past learning_starts
  f.Inserted(1);
  EXPECT_TRUE(f.LearnAllowed(2001));  // the first call is owed at once
  f.Learned();
  EXPECT_FALSE(f.LearnAllowed(2001));
  f.Inserted(10);  // 11 counted cover 58.7 samples, under the 128 already drawn
  EXPECT_FALSE(f.LearnAllowed(2011));
  f.Inserted(14);  // 25 counted: 133.3 samples owed, more than the 128 drawn
  EXPECT_TRUE(f.LearnAllowed(2025));
}

TEST(FlowControl, InsertsStopOnceTheyRunSlackAheadOfTheRatio) {
  FlowControl f(Cfg());
  f.Inserted(2000);
  EXPECT_TRUE(f.InsertAllowed(2000));
  f.Inserted(240);  // 240 counted, no Learn call: exactly the slack
  EXPECT_TRUE(f.InsertAllowed(2240));
  f.Inserted(1);
  EXPECT_FALSE(f.InsertAllowed(2241));      // backpressure until the learner catches up
  for (int k = 0; k < 3; ++k) f.Learned();  // 3 calls cover 72 transitions
  EXPECT_TRUE(f.InsertAllowed(2241));
  EXPECT_NEAR(f.achieved_samples_per_insert(), 3.0 * 128 / 241, 1e-12);
}

TEST(FlowControl, RestoreCarriesTheCountsOfACheckpoint) {
  FlowControl f(Cfg());
  f.Restore(5000, 100);
  EXPECT_EQ(f.inserted(), 5000u);
  EXPECT_EQ(f.learn_calls(), 100u);
  EXPECT_NEAR(f.achieved_samples_per_insert(), 100.0 * 128 / 3000, 1e-12);
}

}  // namespace
}  // namespace ddq
