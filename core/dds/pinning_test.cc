// Whom a receiver follows: the run, the learner within it, plausible versions, and the roster
// of actors that feed a learner.
#include "core/dds/pinning.h"

#include <gtest/gtest.h>

#include <limits>

namespace ddq {
namespace {

using V = LearnerPin::Verdict;

TEST(LearnerPin, AConfiguredRunIgnoresEveryOtherRun) {
  LearnerPin pin("run-a", 0, 30);
  EXPECT_EQ(pin.Check("run-b", 5, 0.0), V::kOtherRun);
  EXPECT_EQ(pin.Check("", 5, 0.0), V::kOtherRun);
  EXPECT_FALSE(pin.pinned());
  EXPECT_EQ(pin.Check("run-a", 7, 1.0), V::kFollow);
  EXPECT_EQ(pin.learner_id(), 7u);
  EXPECT_EQ(pin.Check("run-b", 7, 2.0), V::kOtherRun);
}

TEST(LearnerPin, WithNoRunConfiguredTheFirstLearnerHeardNamesIt) {
  LearnerPin pin("", 0, 30);
  EXPECT_EQ(pin.Check("run-x", 9, 0.0), V::kFollow);
  EXPECT_EQ(pin.run_id(), "run-x");
  EXPECT_EQ(pin.Check("run-y", 9, 0.1), V::kOtherRun);
}

TEST(LearnerPin, AnotherLearnerOfTheRunIsFollowedOnlyAfterTheFirstFallsSilent) {
  LearnerPin pin("run-a", 0, 30);
  ASSERT_EQ(pin.Check("run-a", 1, 0.0), V::kFollow);
  EXPECT_EQ(pin.Check("run-a", 1, 20.0), V::kFollow);        // keeps it alive
  EXPECT_EQ(pin.Check("run-a", 2, 45.0), V::kOtherLearner);  // 25 s of silence: not yet
  EXPECT_FALSE(pin.TakeSwitched());
  EXPECT_EQ(pin.Check("run-a", 2, 50.5), V::kFollow);  // 30.5 s: the restarted learner
  EXPECT_EQ(pin.learner_id(), 2u);
  EXPECT_TRUE(pin.TakeSwitched());
  EXPECT_FALSE(pin.TakeSwitched());
  EXPECT_EQ(pin.Check("run-a", 1, 51.0), V::kOtherLearner);  // the old one is now the other
}

TEST(LearnerPin, AConfiguredLearnerIsTheOnlyOneEverFollowed) {
  LearnerPin pin("run-a", 42, 1);
  EXPECT_EQ(pin.Check("run-a", 43, 0.0), V::kOtherLearner);  // heard first, still not followed
  EXPECT_EQ(pin.Check("run-a", 42, 0.5), V::kFollow);
  EXPECT_EQ(pin.Check("run-a", 43, 100.0), V::kOtherLearner);  // no failover
  EXPECT_FALSE(pin.TakeSwitched());
}

TEST(PlausibleVersion, RefusesVersionsStampedFarInTheFuture) {
  const uint64_t now = 1797000000000;  // ms, in 2026
  EXPECT_TRUE(PlausibleVersion(now << 20, now, 600));
  EXPECT_TRUE(PlausibleVersion(((now + 599000) << 20) + 12345, now, 600));
  EXPECT_FALSE(PlausibleVersion((now + 601000) << 20, now, 600));
  EXPECT_FALSE(PlausibleVersion(std::numeric_limits<uint64_t>::max(), now, 600));
  EXPECT_TRUE(PlausibleVersion(1, now, 0));  // small versions (tests, old runs) are the past
}

TEST(ActorRoster, RefusesIdsOverTheConfiguredCount) {
  EXPECT_EQ(ActorRoster(4, 10).CheckId(3), "");
  EXPECT_NE(ActorRoster(4, 10).CheckId(4).find("not below service.actors (4)"), std::string::npos);
  EXPECT_EQ(ActorRoster(0, 10).CheckId(900), "");  // no count configured
}

TEST(ActorRoster, TwoLiveInstancesOfOneIdAreADuplicateOnce) {
  ActorRoster roster(0, 10);
  EXPECT_FALSE(roster.Saw(3, 111, 0.0));
  EXPECT_FALSE(roster.Saw(3, 111, 1.0));
  EXPECT_FALSE(roster.Saw(4, 222, 1.0));
  EXPECT_FALSE(roster.Saw(3, 333, 2.0));  // a second process says it is actor 3 ...
  EXPECT_TRUE(roster.Saw(3, 111, 2.5));   // ... while the first goes on
  EXPECT_FALSE(roster.Saw(3, 333, 3.0));  // reported once
  EXPECT_EQ(roster.duplicates(), 1u);
  EXPECT_EQ(roster.LiveInstances(3, 3.0).size(), 2u);
}

TEST(ActorRoster, ARestartedActorIsNotADuplicate) {
  ActorRoster roster(0, 10);
  EXPECT_FALSE(roster.Saw(0, 1, 0.0));
  EXPECT_FALSE(roster.Saw(0, 2, 10.5));  // the first instance has been quiet for 10.5 s
  EXPECT_EQ(roster.duplicates(), 0u);
  EXPECT_EQ(roster.LiveInstances(0, 10.5), std::vector<uint64_t>{2});
  // ddq train restarts a killed actor within a second: its old self is still "live", but is
  // never heard after the new one's first batch.
  EXPECT_FALSE(roster.Saw(1, 10, 20.0));
  EXPECT_FALSE(roster.Saw(1, 10, 21.0));
  EXPECT_FALSE(roster.Saw(1, 11, 21.5));
  EXPECT_FALSE(roster.Saw(1, 11, 22.0));
  EXPECT_EQ(roster.duplicates(), 0u);
}

TEST(RandomId64, IsNeverZeroAndDiffers) {
  const uint64_t a = RandomId64(), b = RandomId64();
  EXPECT_NE(a, 0u);
  EXPECT_NE(a, b);
}

}  // namespace
}  // namespace ddq
