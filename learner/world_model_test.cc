// The world model's deterministic parts against values derived by hand and against the arena.
// The networks are set to constant outputs (every weight 0, the output biases chosen), so a
// "learned" change is whatever the test says it is and everything else is the model's own
// computation: the structured model's target shift, clamps, lidar, target order and reward,
// and the full model's layout.
#include "learner/world_model.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <utility>
#include <vector>

#include "core/sim/arena.h"
#include "core/sim/test_layouts.h"
#include "learner/dyna_q.h"

namespace ddq {
namespace {

using namespace obs;  // kP, kV, kG, kR, kL
using Obs = std::array<float, kObsDim>;

constexpr float kSqrt2 = std::numbers::sqrt2_v<float>;
// 0.5 ln(2 pi): the Gaussian NLL per element of an exact mean with log_std 0.
constexpr float kHalfLog2Pi = 0.9189385f;

LearnerDef ModelDef(WorldModelKind kind) {
  LearnerDef d;
  d.model = kind;
  d.model_layers = 1;
  d.model_hidden = 4;
  d.model_sample = false;  // the mean: Predict is deterministic
  return d;
}

// Makes `net` output `out` whatever its input: every weight zero, the output layer's bias = out
// (shorter than the output: the rest zero).
void SetConstantOutput(nn::Mlp& net, const std::vector<float>& out) {
  for (nn::Linear& l : net.layers()) l.w.setZero(), l.b.setZero();
  nn::Linear& last = net.layers().back();
  ASSERT_LE(int(out.size()), last.out());
  for (size_t k = 0; k < out.size(); ++k) last.b(Eigen::Index(k)) = out[k];
}

// The structured transition net's 8 mean outputs, in its order: dP(2), dV(2), dR(4); log_std 0.
void SetStructuredDelta(WorldModel& wm, std::array<float, 8> delta) {
  SetConstantOutput(wm.transition(), std::vector<float>(delta.begin(), delta.end()));
}

// No static rectangle: the lidar sees the field's walls only.
StaticRectSet NoRects() { return StaticRectSet{}; }

struct Prediction {
  Obs next{};
  float reward = 0;
};
Prediction PredictOne(WorldModel& wm, const Obs& s, int action,
                      const StaticRectSet& rects = NoRects()) {
  Rng rng(1);
  Prediction p;
  wm.Predict(s.data(), &action, &rects, 1, rng, p.next.data(), &p.reward);
  return p;
}

TEST(WorldModel, StructuredShiftsTargetsByTheOwnMotionAndRecomputesTheLidar) {
  ArenaDef arena = DefaultArenaDef();        // 4 x 3 m, position_scale 2, lidar_range 1
  arena.target_order = TargetOrder::kIndex;  // the shift alone; the order has its own test
  Rng init(1);
  WorldModel wm(arena, ModelDef(WorldModelKind::kStructured), init);
  Obs s{};
  s[kP] = 0.7f, s[kP + 1] = -0.45f;  // at (2 + 0.7 * 2, 1.5 - 0.45 * 2) = (3.4, 0.6) m
  s[kV] = 0.5f, s[kV + 1] = 0;
  const float g[6] = {0.2f, 0.1f, 0.3f, 0.1f, 0.4f, 0.1f};
  std::copy(g, g + 6, s.begin() + kG);
  const float r[4] = {-0.5f, 0.2f, -0.3f, -0.2f};
  std::copy(r, r + 4, s.begin() + kR);
  std::fill(s.begin() + kL, s.end(), 0.5f);  // stale: the model must recompute it
  SetStructuredDelta(wm, {0.1f, -0.05f, 0.2f, 0.1f, 0.01f, 0.02f, 0.03f, 0.04f});
  const Prediction p = PredictOne(wm, s, 3);
  // P' = P + dP = (0.8, -0.5), i.e. (2 + 1.6, 1.5 - 1.0) = (3.6, 0.5) m.
  EXPECT_NEAR(p.next[kP], 0.8f, 1e-6);
  EXPECT_NEAR(p.next[kP + 1], -0.5f, 1e-6);
  // V' = V + dV = (0.7, 0.1): speed 0.707 < 1, not rescaled.
  EXPECT_NEAR(p.next[kV], 0.7f, 1e-6);
  EXPECT_NEAR(p.next[kV + 1], 0.1f, 1e-6);
  // Each target moves by minus the robot's motion (0.1, -0.05): G' = G - (0.1, -0.05).
  for (int t = 0; t < kNumTargets; ++t) {
    EXPECT_NEAR(p.next[kG + 2 * t], g[2 * t] - 0.1f, 1e-6) << t;
    EXPECT_NEAR(p.next[kG + 2 * t + 1], g[2 * t + 1] + 0.05f, 1e-6) << t;
  }
  // The other robots' offsets take the learned dR.
  for (int k = 0; k < 4; ++k) EXPECT_NEAR(p.next[kR + k], r[k] + 0.01f * float(k + 1), 1e-6) << k;
  // Lidar from (3.6, 0.5) m, walls at x = 0, 4 and y = 0, 3, range 1 m, ray k at k * 22.5 deg:
  //   ray 0 (+x): 4 - 3.6 = 0.4          ray 4 (+y): 2.5 > 1 -> 1
  //   ray 8 (-x): 3.6 > 1 -> 1           ray 12 (-y): 0.5
  //   ray 2 (45 deg): right wall first, 0.4 sqrt 2 = 0.566 (the top after 2.5 sqrt 2)
  //   ray 14 (-45 deg): right wall 0.4 sqrt 2 before the bottom 0.5 sqrt 2
  //   ray 10 (225 deg): bottom wall after 0.5 sqrt 2 = 0.707 (the left after 3.6 sqrt 2)
  EXPECT_NEAR(p.next[kL + 0], 0.4f, 1e-5);
  EXPECT_NEAR(p.next[kL + 4], 1.0f, 1e-6);
  EXPECT_NEAR(p.next[kL + 8], 1.0f, 1e-6);
  EXPECT_NEAR(p.next[kL + 12], 0.5f, 1e-5);
  EXPECT_NEAR(p.next[kL + 2], 0.4f * kSqrt2, 1e-5);
  EXPECT_NEAR(p.next[kL + 14], 0.4f * kSqrt2, 1e-5);
  EXPECT_NEAR(p.next[kL + 10], 0.5f * kSqrt2, 1e-5);
}

TEST(WorldModel, StructuredClampsPositionToTheFieldAndSpeedToOne) {
  ArenaDef arena = DefaultArenaDef();
  arena.target_order = TargetOrder::kIndex;
  Rng init(1);
  WorldModel wm(arena, ModelDef(WorldModelKind::kStructured), init);
  // The robot's centre stays a radius inside the walls: x in [(0.04 - 2) / 2, (2 - 0.04) / 2]
  // = [-0.98, 0.98], y in [(0.04 - 1.5) / 2, (1.5 - 0.04) / 2] = [-0.73, 0.73].
  Obs s{};
  s[kP] = 0.9f, s[kP + 1] = 0.7f;
  s[kV] = 0.6f, s[kV + 1] = 0.8f;
  s[kG] = 0.5f, s[kG + 1] = 0.5f;
  SetStructuredDelta(wm, {0.3f, 0.2f, 0.3f, 0.4f, 0, 0, 0, 0});
  Prediction p = PredictOne(wm, s, 0);
  // P + dP = (1.2, 0.9), clamped to (0.98, 0.73): the robot moved by (0.08, 0.03) only, and
  // the targets move by that, not by dP: G1' = (0.5 - 0.08, 0.5 - 0.03) = (0.42, 0.47).
  EXPECT_NEAR(p.next[kP], 0.98f, 1e-6);
  EXPECT_NEAR(p.next[kP + 1], 0.73f, 1e-6);
  EXPECT_NEAR(p.next[kG], 0.42f, 1e-6);
  EXPECT_NEAR(p.next[kG + 1], 0.47f, 1e-6);
  EXPECT_NEAR(p.next[kG + 2], -0.08f, 1e-6);  // G2 was (0, 0)
  // V + dV = (0.9, 1.2), speed 1.5 > 1: rescaled to (0.6, 0.8).
  EXPECT_NEAR(p.next[kV], 0.6f, 1e-6);
  EXPECT_NEAR(p.next[kV + 1], 0.8f, 1e-6);
  // The lidar from the clamped position (3.96, 2.96) m: 0.04 m to the right and top walls.
  EXPECT_NEAR(p.next[kL + 0], 0.04f, 1e-5);
  EXPECT_NEAR(p.next[kL + 4], 0.04f, 1e-5);
  EXPECT_NEAR(p.next[kL + 2], 0.04f * kSqrt2, 1e-5);
  // The other side: (-0.9, -0.7) + (-0.3, -0.2) is clamped to (-0.98, -0.73).
  s[kP] = -0.9f, s[kP + 1] = -0.7f;
  SetStructuredDelta(wm, {-0.3f, -0.2f, 0, 0, 0, 0, 0, 0});
  p = PredictOne(wm, s, 0);
  EXPECT_NEAR(p.next[kP], -0.98f, 1e-6);
  EXPECT_NEAR(p.next[kP + 1], -0.73f, 1e-6);
  EXPECT_NEAR(p.next[kG], 0.5f + 0.08f, 1e-6);
  EXPECT_NEAR(p.next[kL + 8], 0.04f, 1e-5);   // left wall
  EXPECT_NEAR(p.next[kL + 12], 0.04f, 1e-5);  // bottom wall
}

// Everything on the line y = 0, in observation units (metres / 2), robot 0 at the origin:
// targets A = 0.2, B = 0.5, C = -0.5, robot 1 at -0.6, robot 2 at 0.3. Robot 0 moves to 0.45.
// Least-cost assignments (robot 0, 1, 2), summed distances:
//   before: (A, C, B) 0.2 + 0.1 + 0.2 = 0.5 beats (B, C, A) 0.5 + 0.1 + 0.1 = 0.7: own = A
//   after:  (B, C, A) 0.05 + 0.1 + 0.1 = 0.25 beats (A, C, B) 0.25 + 0.1 + 0.2 = 0.55: own = B
// (the other four assignments cost 1.5 and more both times).
Obs OnALine() {
  Obs s{};
  s[kG] = 0.2f, s[kG + 2] = 0.5f, s[kG + 4] = -0.5f;  // A, B, C: A (own) first
  s[kR] = -0.6f, s[kR + 2] = 0.3f;
  return s;
}
constexpr std::array<float, 8> kMoveOnALine = {0.45f, 0, 0, 0, -0.45f, 0, -0.45f, 0};

TEST(WorldModel, StructuredPutsTheNewlyAssignedTargetFirst) {
  for (TargetOrder order : {TargetOrder::kAssigned, TargetOrder::kIndex}) {
    SCOPED_TRACE(Name(order));
    ArenaDef arena = DefaultArenaDef();
    arena.target_order = order;
    Rng init(1);
    WorldModel wm(arena, ModelDef(WorldModelKind::kStructured), init);
    SetStructuredDelta(wm, kMoveOnALine);
    const Prediction p = PredictOne(wm, OnALine(), 0);
    // From 0.45: A' = -0.25, B' = 0.05, C' = -0.95. Assigned order: B, A, C; index order A, B, C.
    const std::array<float, 3> want = order == TargetOrder::kAssigned
                                          ? std::array<float, 3>{0.05f, -0.25f, -0.95f}
                                          : std::array<float, 3>{-0.25f, 0.05f, -0.95f};
    for (int t = 0; t < kNumTargets; ++t) {
      EXPECT_NEAR(p.next[kG + 2 * t], want[t], 1e-6) << t;
      EXPECT_EQ(p.next[kG + 2 * t + 1], 0.0f) << t;
    }
  }
}

TEST(WorldModel, StructuredRewardIsTheStatePartPlusANonPositiveLearnedPart) {
  ArenaDef arena = DefaultArenaDef();
  Rng init(1);
  WorldModel wm(arena, ModelDef(WorldModelKind::kStructured), init);
  SetStructuredDelta(wm, kMoveOnALine);
  // After the move (see OnALine) robot 0 is 0.05 * 2 = 0.1 m from its target B: past
  // reach_tolerance 0.08 (no hold bonus), distance part -1 * 0.1. The others are 2 * 1.05 =
  // 2.1 m and 2 * 0.15 = 0.3 m away, gaps 2.02 and 0.22 m, both past proximity_margin 0.2:
  // no proximity part. State part: -0.1.
  // The learned part is min(reward net, 0): a collision penalty, never a bonus.
  for (const auto& [learned, want] :
       std::vector<std::pair<float, float>>{{0.7f, -0.1f}, {0.0f, -0.1f}, {-0.4f, -0.1f - 0.4f}}) {
    SetConstantOutput(wm.reward(), {learned});
    EXPECT_NEAR(PredictOne(wm, OnALine(), 0).reward, want, 1e-6) << learned;
  }
}

// One arena step from a known layout; for each robot, the structured model given the true
// changes of P, V and R must rebuild the arena's next observation (G, lidar) and its reward.
void ExpectStructuredModelMatchesArena(const std::array<Vec2, kNumRobots>& starts,
                                       const std::array<int, kNumRobots>& actions) {
  const ArenaDef arena_def = DefaultArenaDef();
  Arena arena(arena_def);
  arena.Reset(testing::OpenLayout(starts), 1);
  float s[kNumRobots * kObsDim], s2[kNumRobots * kObsDim], reward[kNumRobots];
  arena.Observe(s);
  arena.Step(actions.data(), reward);
  arena.Observe(s2);
  ASSERT_EQ(arena.stats().agent_collisions + arena.stats().object_collisions +
                arena.stats().obstacle_collisions + arena.stats().wall_collisions,
            0);
  const StaticRectSet rects = StaticRects(arena.layout());
  for (int i = 0; i < kNumRobots; ++i) {
    SCOPED_TRACE(i);
    const float* si = s + i * kObsDim;
    const float* s2i = s2 + i * kObsDim;
    std::array<float, 8> delta;
    for (int k = 0; k < 4; ++k) delta[k] = s2i[kP + k] - si[kP + k];
    for (int k = 0; k < 4; ++k) delta[4 + k] = s2i[kR + k] - si[kR + k];
    Rng init(1);
    WorldModel wm(arena_def, ModelDef(WorldModelKind::kStructured), init);
    SetStructuredDelta(wm, delta);
    // No collision happened: a learned "bonus" of 0.5 must not show (min(0.5, 0) = 0).
    SetConstantOutput(wm.reward(), {0.5f});
    Obs obs;
    std::copy(si, si + kObsDim, obs.begin());
    const Prediction p = PredictOne(wm, obs, actions[i], rects);
    for (int k = 0; k < kObsDim; ++k) EXPECT_NEAR(p.next[k], s2i[k], 1e-5) << k;
    EXPECT_NEAR(p.reward, reward[i], 1e-5);
    // Update's targets from the same transition: the change of P, V, R, which the mean now
    // predicts exactly (NLL 0.5 ln 2 pi per element with log_std 0), and the reward's part the
    // next observation does not fix, 0 here: MSE (0.5 - 0)^2 = 0.25.
    Batch b;
    b.Resize(1);
    std::copy(si, si + kObsDim, b.obs.begin());
    std::copy(s2i, s2i + kObsDim, b.next_obs.begin());
    b.action[0] = actions[i], b.reward[0] = reward[i];
    const ModelLoss loss = wm.Update(b);
    EXPECT_NEAR(loss.transition_nll, kHalfLog2Pi, 1e-5);
    EXPECT_NEAR(loss.reward_mse, 0.25f, 1e-5);
  }
}

// Action index whose acceleration points at `angle_deg` (8 directions, 45 degrees apart).
int Toward(int angle_deg) { return 1 + angle_deg / 45; }

TEST(WorldModel, StructuredRebuildsTheArenasObservationAndRewardFromTheTrueMotion) {
  // Apart: distance parts only.
  ExpectStructuredModelMatchesArena({Vec2{0.8f, 1.5f}, Vec2{2.0f, 0.5f}, Vec2{3.0f, 1.0f}},
                                    {Toward(0), Toward(90), 0});
  // Robots 0 and 1 0.25 m apart (gap 0.17 m < proximity_margin 0.2): the proximity part too;
  // robot 2 near the targets, so its assigned target is not target 0.
  ExpectStructuredModelMatchesArena({Vec2{1.0f, 1.0f}, Vec2{1.25f, 1.0f}, Vec2{3.62f, 2.3f}},
                                    {Toward(180), 0, Toward(45)});
}

TEST(WorldModel, NetworkShapesFollowTheKind) {
  const ArenaDef arena = DefaultArenaDef();
  const int a = arena.NumActions();  // 1 + 8 * 2 = 17
  ASSERT_EQ(a, 17);
  const LearnerDef structured = ModelDef(WorldModelKind::kStructured);
  const LearnerDef full = ModelDef(WorldModelKind::kFull);
  // Input [obs(30); one-hot action(17)] = 47. Output: mean and log_std of 8 (structured) or 30.
  EXPECT_EQ(TransitionNetworkSizes(structured, a), (std::vector<int>{47, 4, 16}));
  EXPECT_EQ(TransitionNetworkSizes(full, a), (std::vector<int>{47, 4, 60}));
  EXPECT_EQ(RewardNetworkSizes(full, a), (std::vector<int>{47, 4, 1}));
  Rng init(1);
  const WorldModel s(arena, structured, init), f(arena, full, init);
  EXPECT_TRUE(s.structured());
  EXPECT_EQ(s.predicted_dims(), 8);
  EXPECT_FALSE(f.structured());
  EXPECT_EQ(f.predicted_dims(), kObsDim);
  EXPECT_EQ(f.transition().sizes(), TransitionNetworkSizes(full, a));
  // Deep Dyna-Q builds the kind its config selects; DQN builds none.
  LearnerDef ddq = full;
  ddq.algorithm = Algorithm::kDdq;
  ddq.replay_capacity = 16;
  const DynaQAgent agent(arena, ddq, 1);
  ASSERT_TRUE(agent.uses_model());
  EXPECT_FALSE(agent.model()->structured());
  EXPECT_EQ(agent.model()->transition().sizes().back(), 2 * kObsDim);
  LearnerDef dqn = ddq;
  dqn.algorithm = Algorithm::kDqn;
  EXPECT_FALSE(DynaQAgent(arena, dqn, 1).uses_model());
}

TEST(WorldModel, FullAddsThePredictedChangeClampsOnlyTheLidarAndKeepsTheReward) {
  const ArenaDef arena = DefaultArenaDef();
  Rng init(1);
  LearnerDef def = ModelDef(WorldModelKind::kFull);
  def.model_hidden = 2;
  WorldModel wm(arena, def, init);
  // Hidden unit 0 = relu(x[30 + 3]), the one-hot of action 3; unit 1 = relu(x[kV]), the
  // observation's V.x. Transition means (rows 0..29; rows 30..59 are log_std, left 0):
  //   dP.x = 1 * unit0, dP.y = 2 * unit1, dL0 = 0.8 * unit0, dL1 = -0.8 * unit0, dG1.x = 0.05.
  // Reward = 0.7 * unit0 + 0.1.
  nn::Mlp& t = wm.transition();
  SetConstantOutput(t, {});
  t.layers()[0].w(0, kObsDim + 3) = 1;
  t.layers()[0].w(1, kV) = 1;
  t.layers()[1].w(kP, 0) = 1;
  t.layers()[1].w(kP + 1, 1) = 2;
  t.layers()[1].w(kL, 0) = 0.8f;
  t.layers()[1].w(kL + 1, 0) = -0.8f;
  t.layers()[1].b(kG) = 0.05f;
  nn::Mlp& r = wm.reward();
  SetConstantOutput(r, {0.1f});
  r.layers()[0].w(0, kObsDim + 3) = 1;
  r.layers()[1].w(0, 0) = 0.7f;
  // Two samples in one call: (action 3, V.x 0.25) and (action 0, V.x -0.25).
  std::array<float, 2 * kObsDim> s{};
  for (int j = 0; j < 2; ++j) {
    float* o = s.data() + j * kObsDim;
    o[kP] = 0.9f, o[kP + 1] = 0.7f;
    o[kV] = j == 0 ? 0.25f : -0.25f;
    std::fill(o + kL, o + kObsDim, 0.5f);
  }
  const int actions[2] = {3, 0};
  const StaticRectSet rects[2] = {};
  std::array<float, 2 * kObsDim> next;
  float reward[2];
  Rng rng(1);
  wm.Predict(s.data(), actions, rects, 2, rng, next.data(), reward);
  // Sample 0: unit0 = 1, unit1 = 0.25. P' = (0.9 + 1, 0.7 + 0.5) = (1.9, 1.2): past the field
  // (0.98, 0.73) but not clamped, the full model has no positions to clamp to. L0' = 0.5 + 0.8
  // = 1.3 -> 1, L1' = 0.5 - 0.8 -> 0, the other rays 0.5. G1.x' = 0.05. Reward 0.7 + 0.1 = 0.8
  // (a positive reward stays: no min in the full model).
  EXPECT_NEAR(next[kP], 1.9f, 1e-6);
  EXPECT_NEAR(next[kP + 1], 1.2f, 1e-6);
  EXPECT_FLOAT_EQ(next[kV], 0.25f);
  EXPECT_EQ(next[kL], 1.0f);
  EXPECT_EQ(next[kL + 1], 0.0f);
  for (int k = kL + 2; k < kObsDim; ++k) EXPECT_FLOAT_EQ(next[k], 0.5f) << k;
  EXPECT_NEAR(next[kG], 0.05f, 1e-7);
  EXPECT_NEAR(reward[0], 0.8f, 1e-6);
  // Sample 1: unit0 = 0 (action 0), unit1 = relu(-0.25) = 0: only the bias moves G1.x.
  const float* n1 = next.data() + kObsDim;
  for (int k = 0; k < kObsDim; ++k)
    EXPECT_FLOAT_EQ(n1[k], s[kObsDim + k] + (k == kG ? 0.05f : 0.0f)) << k;
  EXPECT_NEAR(reward[1], 0.1f, 1e-7);
}

TEST(WorldModel, FullUpdateTargetsAreTheWholeChangeAndTheWholeReward) {
  const ArenaDef arena = DefaultArenaDef();
  Rng init(1);
  WorldModel wm(arena, ModelDef(WorldModelKind::kFull), init);
  Batch b;
  b.Resize(1);
  for (int k = 0; k < kObsDim; ++k)
    b.obs[k] = 0.01f * float(k), b.next_obs[k] = 0.5f - 0.02f * float(k);
  b.action[0] = 5, b.reward[0] = 0.3f;
  // Means = the exact change of all 30 values, log_std 0: NLL 0.5 ln 2 pi per element.
  std::vector<float> mean(kObsDim);
  for (int k = 0; k < kObsDim; ++k) mean[k] = b.next_obs[k] - b.obs[k];
  SetConstantOutput(wm.transition(), mean);
  // Reward net 0.5 against the whole reward 0.3: MSE 0.2^2 = 0.04 (the structured model would
  // subtract the next observation's state reward first).
  SetConstantOutput(wm.reward(), {0.5f});
  const ModelLoss loss = wm.Update(b);
  EXPECT_NEAR(loss.transition_nll, kHalfLog2Pi, 1e-5);
  EXPECT_NEAR(loss.reward_mse, 0.04f, 1e-6);
  EXPECT_EQ(wm.updates(), 1u);
}

}  // namespace
}  // namespace ddq
