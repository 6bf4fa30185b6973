// QLearner::Update against values derived by hand, on a Q-network small enough to follow:
// 30 -> 1 -> 2 with set weights and a two-sample batch, one sample terminal.
#include "learner/dqn_update.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace ddq {
namespace {

constexpr int kActions = 2;
constexpr float kLr = 0.01f;

// One hidden unit, quadratic Huber for every TD error below (|r| <= 5), no gradient clipping,
// no target sync during a test unless a test sets the interval.
LearnerDef TinyDef() {
  LearnerDef d;
  d.q_hidden = 1;
  d.q_layers = 1;
  d.learning_rate = kLr;
  d.discount = 0.9;
  d.huber_delta = 100;
  d.grad_clip = 0;
  d.target_update_interval = 1000;
  d.double_dqn = true;
  return d;
}

// Q(s, a) = W1(a) relu(W0 s + b0) + b1(a) with W0 = (1, 0.25, ..., 0.25), b0 = 0, b1 = 0. Every
// observation below is zero but for feature 0, so the hidden unit is h = relu(s[0]) and
// Q(s, a) = W1(a) s[0]. The 0.25s meet zero inputs: their gradient is 0 and Adam leaves them.
void SetNet(nn::Mlp& net, float w1_a0, float w1_a1) {
  ASSERT_EQ(net.sizes(), (std::vector<int>{kObsDim, 1, kActions}));
  nn::Linear& hidden = net.layers()[0];
  hidden.w.setConstant(0.25f);
  hidden.w(0, 0) = 1;
  hidden.b.setZero();
  nn::Linear& out = net.layers()[1];
  out.w(0, 0) = w1_a0;
  out.w(1, 0) = w1_a1;
  out.b.setZero();
}

// Online net: Q(s, .) = (1, 2) s[0]. Target net: Q'(s, .) = (3, 0.5) s[0]. At s'[0] = 1 the
// online net picks a* = 1 and the target net would pick 0: they disagree on the argmax.
void SetNets(QLearner& q) {
  SetNet(q.q(), 1, 2);
  SetNet(q.target(), 3, 0.5f);
}

// Sample 0: s[0] = 1, a = 0, r = 0.5, s'[0] = 1, not terminal.
// Sample 1: s[0] = 2, a = 1, r = -1, s'[0] = 1, terminal (its bootstrap must be masked).
Batch TwoSamples() {
  Batch b;
  b.Resize(2);  // all zero
  b.obs[0] = 1, b.next_obs[0] = 1, b.action[0] = 0, b.reward[0] = 0.5f, b.terminal[0] = 0;
  b.obs[kObsDim] = 2, b.next_obs[kObsDim] = 1, b.action[1] = 1, b.reward[1] = -1, b.terminal[1] = 1;
  return b;
}

// The first Adam step from zero moments: m_hat = g, v_hat = g^2, so p moves by
// lr g / (|g| + eps) = lr sign(g) (to 1e-8 relative for the |g| >= 0.025 here), and not at all
// where g = 0.
void ExpectFirstAdamStep(const QLearner& q, float w0_sign, float b0_sign, float w1_a0_sign,
                         float w1_a1_sign, float b1_a0_sign, float b1_a1_sign) {
  const nn::Linear& hidden = q.q().layers()[0];
  const nn::Linear& out = q.q().layers()[1];
  EXPECT_NEAR(hidden.w(0, 0), 1 - kLr * w0_sign, 1e-6);
  for (int k = 1; k < kObsDim; ++k) EXPECT_EQ(hidden.w(0, k), 0.25f) << k;
  EXPECT_NEAR(hidden.b(0), -kLr * b0_sign, 1e-6);
  EXPECT_NEAR(out.w(0, 0), 1 - kLr * w1_a0_sign, 1e-6);
  EXPECT_NEAR(out.w(1, 0), 2 - kLr * w1_a1_sign, 1e-6);
  EXPECT_NEAR(out.b(0), -kLr * b1_a0_sign, 1e-6);
  EXPECT_NEAR(out.b(1), -kLr * b1_a1_sign, 1e-6);
  EXPECT_EQ(q.optimizer().steps(), 1u);
}

TEST(QLearnerUpdate, DoubleDqnTargetTerminalMaskGradientAndFirstAdamStep) {
  Rng rng(1);
  QLearner q(TinyDef(), kActions, rng);
  SetNets(q);
  const std::vector<float> target_before = q.target().FlattenParams();
  // Targets (double DQN: a* from the online net, valued by the target net):
  //   sample 0: a* = argmax (1, 2) = 1, Q'(s', 1) = 0.5, y0 = 0.5 + 0.9 * 0.5 = 0.95
  //   sample 1: terminal, y1 = r = -1 (unmasked it would be -1 + 0.9 * 0.5 = -0.55)
  // Q(s, a): sample 0: 1 * 1 = 1, sample 1: 2 * 2 = 4. TD errors: 1 - 0.95 = 0.05, 4 + 1 = 5.
  // Loss (quadratic Huber, mean of 2): (0.5 * 0.05^2 + 0.5 * 5^2) / 2 = (0.00125 + 12.5) / 2.
  const float loss = q.Update(TwoSamples());
  EXPECT_NEAR(loss, 6.250625f, 1e-5);
  // dL/dQ(s_j, a_j) = r_j / 2: g0 = 0.025, g1 = 2.5; only the taken action gets a gradient.
  //   db1 = (g0, g1) = (0.025, 2.5)             (reveals y0 = 1 - 2 g0, y1 = 4 - 2 g1)
  //   dW1 = (g0 h0, g1 h1) = (0.025, 2.5 * 2) = (0.025, 5)
  //   dh  = g_j W1(a_j) = (0.025 * 1, 2.5 * 2) = (0.025, 5), ReLU open (h > 0)
  //   dW0(0, 0) = 0.025 * 1 + 5 * 2 = 10.025, db0 = 0.025 + 5 = 5.025, dW0(0, k > 0) = 0
  // (The gradients stay in the network after the step: Adam reads them, it does not zero them.)
  const nn::Linear& hidden = q.q().layers()[0];
  const nn::Linear& out = q.q().layers()[1];
  EXPECT_NEAR(out.db(0), 0.025f, 1e-6);
  EXPECT_NEAR(out.db(1), 2.5f, 1e-6);
  EXPECT_NEAR(out.dw(0, 0), 0.025f, 1e-6);
  EXPECT_NEAR(out.dw(1, 0), 5.0f, 1e-6);
  EXPECT_NEAR(hidden.dw(0, 0), 10.025f, 1e-5);
  EXPECT_NEAR(hidden.db(0), 5.025f, 1e-5);
  for (int k = 1; k < kObsDim; ++k) EXPECT_EQ(hidden.dw(0, k), 0.0f) << k;
  // Every gradient is positive: each parameter moves down by lr.
  ExpectFirstAdamStep(q, +1, +1, +1, +1, +1, +1);
  // First moment m = (1 - 0.9) g after one step.
  EXPECT_NEAR(q.optimizer().moments()[1].m_b(0), 0.1f * 0.025f, 1e-7);
  EXPECT_NEAR(q.optimizer().moments()[0].m_w(0, 0), 0.1f * 10.025f, 1e-6);
  // No sync yet (interval 1000): the target network is the one set above.
  EXPECT_EQ(q.target().FlattenParams(), target_before);
  EXPECT_EQ(q.updates(), 1u);
}

TEST(QLearnerUpdate, PlainDqnTakesTheTargetNetsArgmax) {
  LearnerDef def = TinyDef();
  def.double_dqn = false;
  Rng rng(1);
  QLearner q(def, kActions, rng);
  SetNets(q);
  // Sample 0: y0 = 0.5 + 0.9 max(3, 0.5) = 3.2 (double DQN: 0.95); TD error 1 - 3.2 = -2.2.
  // Sample 1 as before (terminal): 4 - (-1) = 5.
  // Loss: (0.5 * 2.2^2 + 0.5 * 5^2) / 2 = (2.42 + 12.5) / 2 = 7.46.
  EXPECT_NEAR(q.Update(TwoSamples()), 7.46f, 1e-5);
  // g0 = -2.2 / 2 = -1.1, g1 = 2.5. dW0(0, 0) = -1.1 * 1 * 1 + 2.5 * 2 * 2 = 8.9,
  // db0 = -1.1 + 5 = 3.9.
  const nn::Linear& hidden = q.q().layers()[0];
  const nn::Linear& out = q.q().layers()[1];
  EXPECT_NEAR(out.db(0), -1.1f, 1e-6);
  EXPECT_NEAR(out.db(1), 2.5f, 1e-6);
  EXPECT_NEAR(out.dw(0, 0), -1.1f, 1e-6);
  EXPECT_NEAR(hidden.dw(0, 0), 8.9f, 1e-5);
  EXPECT_NEAR(hidden.db(0), 3.9f, 1e-5);
  // Q(s, 0) is now too low: W1(0) and b1(0) move up by lr, the rest down.
  ExpectFirstAdamStep(q, +1, +1, -1, +1, -1, +1);
}

TEST(QLearnerUpdate, HuberClampsTheLargeTdErrorAndTheGradientNormIsClipped) {
  // Huber delta 1: sample 1's TD error 5 is past it. Loss per sample:
  //   0.5 * 0.05^2 = 0.00125 and 1 * (5 - 0.5 * 1) = 4.5; mean (0.00125 + 4.5) / 2 = 2.250625.
  // Gradients: g0 = 0.05 / 2 = 0.025, g1 = clamp(5, -1, 1) / 2 = 0.5 (2.5 without the clamp):
  //   db1 = (0.025, 0.5), dW1 = (0.025, 0.5 * 2) = (0.025, 1), dh = (0.025, 0.5 * 2) = (0.025, 1),
  //   dW0(0, 0) = 0.025 + 1 * 2 = 2.025, db0 = 0.025 + 1 = 1.025.
  // Global norm^2 = 0.025^2 + 0.5^2 + 0.025^2 + 1^2 + 2.025^2 + 1.025^2
  //               = 0.000625 + 0.25 + 0.000625 + 1 + 4.100625 + 1.050625 = 6.4025.
  const float norm = std::sqrt(6.4025f);  // 2.5303
  for (const double clip : {10.0, 1.0}) {
    SCOPED_TRACE(clip);
    LearnerDef def = TinyDef();
    def.huber_delta = 1;
    def.grad_clip = clip;
    Rng rng(1);
    QLearner q(def, kActions, rng);
    SetNets(q);
    EXPECT_NEAR(q.Update(TwoSamples()), 2.250625f, 1e-5);
    // clip 10 > 2.53: untouched; clip 1: every gradient times 1 / 2.5303.
    const float scale = clip > norm ? 1.0f : float(clip) / norm;
    const nn::Linear& hidden = q.q().layers()[0];
    const nn::Linear& out = q.q().layers()[1];
    EXPECT_NEAR(out.db(0), 0.025f * scale, 1e-6);
    EXPECT_NEAR(out.db(1), 0.5f * scale, 1e-6);
    EXPECT_NEAR(out.dw(1, 0), 1.0f * scale, 1e-6);
    EXPECT_NEAR(hidden.dw(0, 0), 2.025f * scale, 1e-6);
    EXPECT_NEAR(hidden.db(0), 1.025f * scale, 1e-6);
    EXPECT_NEAR(nn::GradNorm(q.q()), std::min(float(clip), norm), 1e-5);
    // Adam's first step does not see the scale (lr sign(g))...
    ExpectFirstAdamStep(q, +1, +1, +1, +1, +1, +1);
    // ...its moments do: m = 0.1 g, with g the clipped gradient.
    EXPECT_NEAR(q.optimizer().moments()[0].m_w(0, 0), 0.1f * 2.025f * scale, 1e-7);
  }
}

TEST(QLearnerUpdate, TargetNetworkIsCopiedEveryIntervalUpdatesAndOnlyThen) {
  LearnerDef def = TinyDef();
  def.target_update_interval = 3;
  Rng rng(1);
  QLearner q(def, kActions, rng);
  SetNets(q);
  const Batch batch = TwoSamples();
  const std::vector<float> set_target = q.target().FlattenParams();
  ASSERT_NE(set_target, q.q().FlattenParams());
  // Updates 1 and 2: the target stays as set, while the online net moves.
  for (int u = 1; u <= 2; ++u) {
    q.Update(batch);
    EXPECT_EQ(q.target().FlattenParams(), set_target) << u;
    EXPECT_NE(q.target().FlattenParams(), q.q().FlattenParams()) << u;
  }
  // Update 3: the copy, of the online net after its step, bit for bit.
  q.Update(batch);
  EXPECT_EQ(q.updates(), 3u);
  const std::vector<float> synced = q.q().FlattenParams();
  EXPECT_EQ(q.target().FlattenParams(), synced);
  // Updates 4 and 5: the target keeps the copy.
  for (int u = 4; u <= 5; ++u) {
    q.Update(batch);
    EXPECT_EQ(q.target().FlattenParams(), synced) << u;
    EXPECT_NE(q.q().FlattenParams(), synced) << u;
  }
  // Update 6: the next copy.
  q.Update(batch);
  EXPECT_EQ(q.target().FlattenParams(), q.q().FlattenParams());
}

}  // namespace
}  // namespace ddq
