#include "learner/dqn_update.h"

#include <algorithm>
#include <cstring>

#include "core/policy/q_policy.h"

namespace ddq {

QLearner::QLearner(const LearnerDef& def, int num_actions, Rng& init_rng)
    : def_(def),
      num_actions_(num_actions),
      q_(QLayerSizes(def, num_actions), init_rng),
      opt_(q_, AdamDef{def.learning_rate}) {
  target_.CopyFrom(q_);
}

namespace {
void ToMatrix(const float* data, int n, Eigen::MatrixXf* m) {
  m->resize(kObsDim, n);
  std::memcpy(m->data(), data, sizeof(float) * size_t(kObsDim) * n);
}
}  // namespace

float QLearner::Update(const Batch& b) {
  const int n = b.size();
  // 1. TD targets from the target network: y = r + gamma (1 - terminal) Q_target(s', a*),
  //    a* = argmax of the online net (double DQN) or of the target net. With double DQN only
  //    Q_target(s'_j, a*_j) is needed, one output per sample (InferAt).
  ToMatrix(b.next_obs.data(), n, &s_next_);
  a_next_.resize(n);
  q_next_.resize(n);
  auto argmax = [&](const Eigen::MatrixXf& q) {
    for (int j = 0; j < n; ++j) {
      Eigen::Index best;
      q.col(j).maxCoeff(&best);
      a_next_[j] = int(best);
    }
  };
  if (def_.double_dqn) {
    q_.Infer(s_next_, &q_next_online_);
    argmax(q_next_online_);
    target_.InferAt(s_next_, a_next_, q_next_);
  } else {
    target_.Infer(s_next_, &q_next_target_);
    argmax(q_next_target_);
    for (int j = 0; j < n; ++j) q_next_[j] = q_next_target_(a_next_[j], j);
  }
  y_.resize(n);
  const float gamma = float(def_.discount);
  for (int j = 0; j < n; ++j) y_[j] = b.reward[j] + gamma * (1.0f - b.terminal[j]) * q_next_[j];
  // 2. Huber loss on Q(s, a), its gradient and the backward pass in one (the same as Forward,
  //    HuberLoss, ZeroGrad, Backward; see Mlp::TdHuberForwardBackward).
  ToMatrix(b.obs.data(), n, &s_);
  const float loss = q_.TdHuberForwardBackward(s_, std::span<const int>(b.action),
                                               std::span<const float>(y_), float(def_.huber_delta));
  // 3. In a group, the whole batch's gradient: the mean of the members' (equal shares). Then
  //    clip, step.
  float mean_loss = loss;
  if (group_ && group_->size() > 1) {
    const size_t np = size_t(q_.NumParams());
    grads_.resize(np + 1);
    q_.FlattenGrads(std::span<float>(grads_.data(), np));
    grads_[np] = loss;
    group_->Average(grads_);
    q_.UnflattenGrads(std::span<const float>(grads_.data(), np));
    mean_loss = grads_[np];
  }
  nn::ClipGradNorm(q_, float(def_.grad_clip));
  opt_.Step(q_);
  // 4. Hard target sync.
  if (++updates_ % uint64_t(def_.target_update_interval) == 0) target_.CopyFrom(q_);
  return mean_loss;
}

void QLearner::Greedy(const float* obs, int n, int* actions) const {
  GreedyActions(q_, obs, n, actions);
}

void QLearner::EpsilonGreedy(const float* obs, int n, double epsilon, Rng& rng,
                             int* actions) const {
  EpsilonGreedyActions(q_, obs, n, epsilon, rng, actions);
}

}  // namespace ddq
