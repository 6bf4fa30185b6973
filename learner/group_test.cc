// The learner group's equivalence with one learner (docs/SCALING.md, "The learner group"). This
// binary is one rank of an MPI job: ctest starts it as `mpirun -np 2 group_tests`. Every rank runs
// every test; a test makes all its collectives before any assertion, so that a failing check on one
// rank cannot leave the other waiting in a collective. Only rank 0 prints gtest's report; the exit
// code is the worst of the ranks'.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

#include "core/config/config.h"
#include "core/group/mpi_group.h"
#include "learner/trainer.h"

namespace ddq {
namespace {

MpiGroup* g_group = nullptr;

DdqConfig Config(const std::string& algorithm, int episodes, uint64_t seed = 1) {
  return LoadConfig(
      "", {"run.arenas=2", "run.seed=" + std::to_string(seed), "learner.algorithm=" + algorithm,
           "learner.planning_steps=2", "learner.batch_size=32", "learner.model_batch_size=16",
           "learner.learning_starts=300", "learner.model_warmup_updates=20",
           // Random acting: the experience does not depend on the networks, so
           // one learner and the group see the same transitions although their
           // networks differ by rounding.
           "learner.epsilon_start=1", "learner.epsilon_end=1",
           "train.episodes=" + std::to_string(episodes), "train.eval_interval=0",
           "train.eval_episodes=5"});
}

// Every member's `mine` against member 0's: true on every member when all are the same.
bool SameBytesOnEveryMember(const std::string& mine) {
  std::string leader = mine;
  g_group->Broadcast(&leader);
  std::vector<int64_t> differs = {leader != mine ? 1 : 0};
  g_group->Max(differs);
  return differs[0] == 0;
}

bool SameOnEveryMember(const std::vector<float>& v) {
  return SameBytesOnEveryMember(
      std::string(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(float)));
}

// The states of an agent's sampling streams (q, model, plan), as bytes.
std::string SamplingStreams(DynaQAgent& a) {
  std::string bytes;
  for (size_t k = 1; k < a.rngs().size(); ++k)
    bytes.append(reinterpret_cast<const char*>(a.rngs()[k]->state()), 4 * sizeof(uint64_t));
  return bytes;
}

float RelL2(const std::vector<float>& a, const std::vector<float>& b) {
  double d = 0, n = 0;
  for (size_t k = 0; k < a.size(); ++k) {
    d += double(a[k] - b[k]) * (a[k] - b[k]);
    n += double(a[k]) * a[k];
  }
  return float(std::sqrt(d / n));
}
struct Outcome {
  std::vector<float> solo_q, group_q, solo_model, group_model;
  uint64_t solo_updates = 0, group_updates = 0, planning_updates = 0, model_updates = 0;
};

// One learner on the whole batch, and this member of the group on its rows of the same batch
// (replicated: every member holds the same replay and draws the same samples).
Outcome RunBoth(const std::string& algorithm, int episodes) {
  Outcome o;
  const DdqConfig cfg = Config(algorithm, episodes);
  SyncTrainer solo(cfg, "");
  solo.Run(nullptr, nullptr);
  SyncTrainer member(cfg, "");
  member.agent().set_group(g_group, /*replicated=*/true);
  member.Run(nullptr, nullptr);
  o.solo_q = solo.agent().q().q().FlattenParams();
  o.group_q = member.agent().q().q().FlattenParams();
  o.solo_updates = solo.agent().q().updates();
  o.group_updates = member.agent().q().updates();
  o.planning_updates = member.agent().planning_updates();
  if (const WorldModel* m = solo.agent().model()) {
    o.solo_model = m->transition().FlattenParams();
    o.group_model = member.agent().model()->transition().FlattenParams();
    o.model_updates = member.agent().model()->updates();
  }
  return o;
}

// `tolerance`: the largest relative L2 distance from one learner's weights allowed.
void ExpectEquivalent(const Outcome& o, bool same_q, bool same_model, float tolerance) {
  EXPECT_TRUE(same_q) << "the members' Q-networks differ";
  EXPECT_TRUE(same_model) << "the members' world models differ";
  EXPECT_EQ(o.group_updates, o.solo_updates);
  // Rounding only: the mean of two half-batch means is not the whole batch's mean to the bit.
  // Members that step on their halves alone are 0.16-0.20 off (measured, this test).
  EXPECT_LT(RelL2(o.solo_q, o.group_q), tolerance)
      << "Q-network: the group against one learner, over " << o.group_updates << " updates";
  if (!o.solo_model.empty()) {
    EXPECT_LT(RelL2(o.solo_model, o.group_model), tolerance)
        << "transition network, over " << o.model_updates << " updates";
  }
}

TEST(LearnerGroup, TwoMembersMakeOneLearnersDqnUpdatesOnTheWholeBatch) {
  const Outcome o = RunBoth("dqn", 60);
  const bool same_q = SameOnEveryMember(o.group_q);
  EXPECT_GT(o.group_updates, 900u);
  ExpectEquivalent(o, same_q, true, 1e-5f);  // measured: 3e-7
}

TEST(LearnerGroup, TwoMembersMakeOneLearnersDdqUpdatesModelAndPlanningIncluded) {
  // 16 episodes: the world model's Gaussian likelihood (log-deviations down to -6) amplifies any
  // rounding difference about 500-fold per 15 episodes (measured: 3e-7 at 16 episodes, 1e-4 at
  // 30, 2e-2 at 60, with one learner's weights against the group's). That is the model's own
  // sensitivity, not the group's: the update is the same, and the first hundreds agree to float
  // precision.
  const Outcome o = RunBoth("ddq", 16);
  const bool same_q = SameOnEveryMember(o.group_q);
  const bool same_model = SameOnEveryMember(o.group_model);
  EXPECT_GT(o.group_updates, 300u);
  EXPECT_GT(o.planning_updates, 100u);
  EXPECT_GT(o.model_updates, 100u);
#ifdef DDQ_ASAN
  // The sanitizer build rounds differently (no -O3 vectorisation, no FMA), and the model's
  // amplification grows that to 2.9e-3 over the same 16 episodes (measured): still 60 times
  // below the 0.16-0.20 of members without the all-reduce.
  constexpr float kTolerance = 1e-2f;
#else
  constexpr float kTolerance = 1e-5f;
#endif
  ExpectEquivalent(o, same_q, same_model, kTolerance);
}

TEST(LearnerGroup, MembersOnTheirOwnShardsKeepIdenticalNetworks) {
  // Each member plays its own seed's episodes into its own replay and samples half of every batch
  // from it (on its own sampling streams): the networks still take the same steps on every
  // member, bit for bit.
  SyncTrainer member(Config("ddq", 30, 1 + uint64_t(g_group->rank())), "");
  member.agent().set_group(g_group);
  member.Run(nullptr, nullptr);
  const bool same_q = SameOnEveryMember(member.agent().q().q().FlattenParams());
  const bool same_model = SameOnEveryMember(member.agent().model()->transition().FlattenParams());
  EXPECT_TRUE(same_q);
  EXPECT_TRUE(same_model);
  EXPECT_GT(member.agent().q().updates(), 400u);
}

TEST(LearnerGroup, ShardedMembersFromOneSeedOrOneCheckpointSampleApart) {
  // Every member from the same seed (as every member of a service group is): sharded members
  // draw apart, replicated ones (the equivalence tests) draw the same.
  SyncTrainer sharded(Config("ddq", 4), ""), replicated(Config("ddq", 4), "");
  sharded.agent().set_group(g_group);
  replicated.agent().set_group(g_group, /*replicated=*/true);
  const bool sharded_same = SameBytesOnEveryMember(SamplingStreams(sharded.agent()));
  const bool replicated_same = SameBytesOnEveryMember(SamplingStreams(replicated.agent()));
  // A resume restores one checkpoint's streams on every member; they draw apart again.
  for (size_t k = 0; k < sharded.agent().rngs().size(); ++k)
    sharded.agent().rngs()[k]->set_state(replicated.agent().rngs()[k]->state());
  sharded.agent().SeparateSamplingStreams();
  const bool resumed_same = SameBytesOnEveryMember(SamplingStreams(sharded.agent()));
  EXPECT_FALSE(sharded_same);
  EXPECT_TRUE(replicated_same);
  EXPECT_FALSE(resumed_same);
}

TEST(LearnerGroup, RefusesBatchesThatDoNotSplitAndThePlanningThread) {
  DdqConfig odd = Config("ddq", 4);
  odd.learner.batch_size = 33;
  SyncTrainer a(odd, "");
  try {
    a.agent().set_group(g_group);
    ADD_FAILURE() << "a batch of 33 was accepted for a group of 2";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("learner.batch_size (33)"), std::string::npos) << e.what();
  }
  DdqConfig threaded = Config("ddq", 4);
  threaded.learner.planning_thread = true;
  SyncTrainer b(threaded, "");
  EXPECT_THROW(b.agent().set_group(g_group), ConfigError);
}

}  // namespace
}  // namespace ddq

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  // A member that never answers fails the test instead of hanging it.
  ddq::MpiGroup group(nullptr, 300.0);
  ddq::g_group = &group;
  if (group.size() < 2) {
    std::fprintf(stderr, "group_tests: run me with mpirun -np 2 (this is a group of %d)\n",
                 group.size());
    return 2;
  }
  if (group.rank() != 0) {
    auto& listeners = ::testing::UnitTest::GetInstance()->listeners();
    delete listeners.Release(listeners.default_result_printer());
  }
  std::vector<int64_t> rc = {RUN_ALL_TESTS()};
  group.Max(rc);
  return int(rc[0]);
}
