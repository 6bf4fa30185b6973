// Validation of the training topics' samples: every malformed field is refused with a reason.
#include "core/dds/wire_check.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/base/rng.h"
#include "core/config/arena_def.h"
#include "core/nn/nn.h"
#include "training.h"

namespace ddq {
namespace {

constexpr int kActions = 17;

wire::TransitionBatch GoodBatch(uint32_t n = 6) {
  wire::TransitionBatch b;
  b.actor_id(3);
  b.batch_seq(7);
  b.policy_version(11);
  b.count(n);
  b.obs().assign(size_t(n) * kObsDim, 0.25f);
  b.next_obs().assign(size_t(n) * kObsDim, -0.5f);
  for (uint32_t k = 0; k < n; ++k) {
    b.action().push_back(int32_t(k % kActions));
    b.reward().push_back(-0.1f * float(k));
    b.terminal().push_back(0);
    b.layout().push_back(uint16_t(k / 3));
  }
  Obb r;
  r.center = {1.0f, 0.5f};
  r.half = {0.2f, 0.1f};
  r.angle = 0.3f;
  std::vector<Obb> rects(size_t(kNumBoxes + kMaxObstacles) * ((n + 2) / 3), r);
  AppendRects(rects.data(), int(rects.size()), &b.rects());
  return b;
}

TEST(WireCheck, AcceptsAWellFormedBatch) {
  EXPECT_EQ(CheckTransitionBatch(GoodBatch(), kActions), "");
}

// An obstacle slot may be absent (all zero: a layout with fewer than kMaxObstacles); a box may
// not, and a slot that is zero in part is a malformed rectangle, not an absent one.
TEST(WireCheck, AbsentObstacleSlotsAreAllZeroAndOnlyObstaclesMayBeAbsent) {
  constexpr size_t kPerLayout = size_t(kNumBoxes + kMaxObstacles) * kRectFloats;
  wire::TransitionBatch b = GoodBatch();
  const size_t last_obstacle = kPerLayout - kRectFloats;
  std::fill_n(b.rects().begin() + long(last_obstacle), kRectFloats, 0.0f);
  EXPECT_EQ(CheckTransitionBatch(b, kActions), "");
  b.rects()[last_obstacle + 4] = 0.5f;  // an angle on an absent slot
  EXPECT_NE(CheckTransitionBatch(b, kActions).find("half extent"), std::string::npos);
  wire::TransitionBatch no_box = GoodBatch();
  std::fill_n(no_box.rects().begin() + long(kRectFloats), kRectFloats, 0.0f);  // box 1
  EXPECT_NE(CheckTransitionBatch(no_box, kActions).find("half extent"), std::string::npos);
}

TEST(WireCheck, RefusesEachMalformedBatchField) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  struct Case {
    const char* name;
    void (*mutate)(wire::TransitionBatch&);
    const char* reason;  // a substring of the refusal
  };
  static float s_nan, s_inf;
  s_nan = nan, s_inf = inf;
  const Case cases[] = {
      {"zero count", [](wire::TransitionBatch& b) { b.count(0); }, "count 0"},
      {"count past obs", [](wire::TransitionBatch& b) { b.count(b.count() + 1); }, "obs has"},
      {"short next_obs", [](wire::TransitionBatch& b) { b.next_obs().pop_back(); }, "next_obs has"},
      {"short action", [](wire::TransitionBatch& b) { b.action().pop_back(); }, "action has"},
      {"short reward", [](wire::TransitionBatch& b) { b.reward().pop_back(); }, "reward has"},
      {"short terminal", [](wire::TransitionBatch& b) { b.terminal().pop_back(); }, "terminal has"},
      {"short layout", [](wire::TransitionBatch& b) { b.layout().pop_back(); }, "layout has"},
      {"ragged rects", [](wire::TransitionBatch& b) { b.rects().pop_back(); }, "rects has"},
      {"NaN obs", [](wire::TransitionBatch& b) { b.obs()[5] = s_nan; }, "obs holds"},
      {"Inf next_obs", [](wire::TransitionBatch& b) { b.next_obs()[0] = s_inf; }, "next_obs holds"},
      {"huge obs", [](wire::TransitionBatch& b) { b.obs()[1] = 1e9f; }, "obs holds"},
      {"NaN reward", [](wire::TransitionBatch& b) { b.reward()[2] = s_nan; }, "reward holds"},
      {"NaN rect", [](wire::TransitionBatch& b) { b.rects()[3] = s_nan; }, "rects holds"},
      {"flat rect", [](wire::TransitionBatch& b) { b.rects()[2] = 0; }, "half extent"},
      {"negative action", [](wire::TransitionBatch& b) { b.action()[1] = -1; }, "action -1"},
      {"action past |A|", [](wire::TransitionBatch& b) { b.action()[1] = kActions; }, "action 17"},
      {"terminal 2", [](wire::TransitionBatch& b) { b.terminal()[0] = 2; }, "terminal flag 2"},
      {"layout past rects", [](wire::TransitionBatch& b) { b.layout()[0] = 99; },
       "layout index 99"},
  };
  for (const Case& c : cases) {
    wire::TransitionBatch b = GoodBatch();
    c.mutate(b);
    const std::string why = CheckTransitionBatch(b, kActions);
    EXPECT_NE(why.find(c.reason), std::string::npos) << c.name << ": got '" << why << "'";
  }
}

TEST(WireCheck, RefusesAnOversizedCountBeforeLookingAtData) {
  wire::TransitionBatch b = GoodBatch();
  b.count(kMaxBatchTransitions + 1);
  EXPECT_NE(CheckTransitionBatch(b, kActions).find("is not in [1,"), std::string::npos);
}

TEST(WireCheck, WeightsRoundTripAndChecksum) {
  Rng rng(5);
  nn::Mlp a({kObsDim, 16, kActions}, rng), b({kObsDim, 16, kActions}, rng);
  wire::Weights w;
  WeightsFromMlp(a, 42, 1000, &w);
  EXPECT_EQ(CheckWeights(w, a.sizes()), "");
  MlpFromWeights(w, &b);
  EXPECT_EQ(a.FlattenParams(), b.FlattenParams());

  wire::Weights bad = w;
  bad.params()[10] += 1.0f;  // corrupted in flight
  EXPECT_NE(CheckWeights(bad, a.sizes()).find("checksum"), std::string::npos);
  bad = w;
  bad.version(43);  // the version is covered by the checksum too
  EXPECT_NE(CheckWeights(bad, a.sizes()).find("checksum"), std::string::npos);
  bad = w;
  bad.params()[0] = std::numeric_limits<float>::quiet_NaN();
  bad.checksum(WeightsChecksum(bad));  // a NaN with a matching checksum is still refused
  EXPECT_NE(CheckWeights(bad, a.sizes()).find("non-finite"), std::string::npos);
  bad = w;
  bad.params().pop_back();
  EXPECT_NE(CheckWeights(bad, a.sizes()).find("params has"), std::string::npos);
  EXPECT_NE(CheckWeights(w, {kObsDim, 64, kActions}).find("layer sizes 30-16-17 are not 30-64-17"),
            std::string::npos);
}

TEST(WireCheck, EpisodeAndStatusChecks) {
  wire::EpisodeStats e;
  e.total_reward(-50);
  e.epsilon(0.3f);
  EXPECT_EQ(CheckEpisodeStats(e), "");
  e.total_reward(std::numeric_limits<float>::quiet_NaN());
  EXPECT_NE(CheckEpisodeStats(e), "");
  e.total_reward(-50);
  e.epsilon(1.5f);
  EXPECT_NE(CheckEpisodeStats(e), "");
  wire::LearnerStatus s;
  EXPECT_EQ(CheckLearnerStatus(s), "");
  s.state(wire::LearnerState(9));
  EXPECT_NE(CheckLearnerStatus(s).find("state 9"), std::string::npos);
  s.state(wire::LEARNER_TRAINING);
  s.mean_reward(std::numeric_limits<double>::infinity());
  EXPECT_NE(CheckLearnerStatus(s), "");
  s.mean_reward(0);
  s.learn_cpu_seconds(std::numeric_limits<double>::quiet_NaN());
  EXPECT_NE(CheckLearnerStatus(s), "");
  s.learn_cpu_seconds(-1);
  EXPECT_NE(CheckLearnerStatus(s).find("CPU time is negative"), std::string::npos);
  s.learn_cpu_seconds(2);
  s.thread_cpu_seconds(3);
  EXPECT_EQ(CheckLearnerStatus(s), "");
}

TEST(WireCheck, RectsRoundTrip) {
  Obb r;
  r.center = {1.5f, -0.25f};
  r.half = {0.3f, 0.2f};
  r.angle = 1.1f;
  std::vector<float> f;
  AppendRects(&r, 1, &f);
  AppendRects(&r, 1, &f);
  const Obb back = RectAt(f, 1);
  EXPECT_EQ(back.center.x, r.center.x);
  EXPECT_EQ(back.center.y, r.center.y);
  EXPECT_EQ(back.half.x, r.half.x);
  EXPECT_EQ(back.half.y, r.half.y);
  EXPECT_EQ(back.angle, r.angle);
}

}  // namespace
}  // namespace ddq
