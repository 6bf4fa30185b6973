#include "core/roles/in_process.h"

#include <gtest/gtest.h>

namespace ddq {
namespace {

TEST(InProcess, WeightsArriveOnlyWhenNewer) {
  Rng rng(3);
  const nn::Mlp a({4, 3, 2}, rng), b({4, 3, 2}, rng);
  InProcessWeights w;
  EXPECT_FALSE(w.Update());
  EXPECT_EQ(w.weights(), nullptr);
  w.Publish(a, 5, 10);
  ASSERT_TRUE(w.Update());
  EXPECT_EQ(w.version(), 5u);
  EXPECT_EQ(w.weights()->FlattenParams(), a.FlattenParams());
  w.Publish(b, 4, 11);  // an older version is not taken
  EXPECT_FALSE(w.Update());
  EXPECT_EQ(w.weights()->FlattenParams(), a.FlattenParams());
  w.Publish(b, 6, 12);
  ASSERT_TRUE(w.Update());
  EXPECT_EQ(w.weights()->FlattenParams(), b.FlattenParams());
}

TEST(InProcess, ExperienceQueuesInOrder) {
  InProcessExperience q;
  ExperienceBatch one, two, out;
  one.sequence = 1, two.sequence = 2;
  one.action = {3};
  EXPECT_EQ(q.Send(one), ExperienceSink::Result::kSent);
  q.Send(two);
  EpisodeReport e;
  e.episode = 7;
  q.Episode(e);
  ASSERT_TRUE(q.TakeBatch(&out));
  EXPECT_EQ(out.sequence, 1u);
  EXPECT_EQ(out.count(), 1u);
  ASSERT_TRUE(q.TakeBatch(&out));
  EXPECT_EQ(out.sequence, 2u);
  EXPECT_FALSE(q.TakeBatch(&out));
  EpisodeReport got;
  ASSERT_TRUE(q.TakeEpisode(&got));
  EXPECT_EQ(got.episode, 7u);
  EXPECT_FALSE(q.TakeEpisode(&got));
}

}  // namespace
}  // namespace ddq
