// The Q-learner shared by DQN and Deep Dyna-Q: one Q-network (30 -> q_hidden -> |A|) for all
// three robots, a target network, Adam, and the Huber TD update. Used for direct updates on
// real transitions and for planning updates on imagined ones alike.
#pragma once

#include <cstdint>

#include "core/config/learner_def.h"
#include "core/group/group.h"
#include "core/nn/adam.h"
#include "core/nn/nn.h"
#include "learner/replay.h"

namespace ddq {

class QLearner {
 public:
  QLearner(const LearnerDef& def, int num_actions, Rng& init_rng);

  // One TD update on `batch`; returns the Huber loss before the step. In a learner group the
  // batch is this member's share: the gradients (and the loss) are averaged over the group
  // before the clip and the step, so the step is the whole batch's.
  float Update(const Batch& batch);
  // The group this learner trains in (nullptr or a group of one: alone). Not owned.
  void set_group(LearnerGroup* group) { group_ = group; }
  // Greedy actions for n observations (kObsDim x n, column-major).
  void Greedy(const float* obs, int n, int* actions) const;
  // epsilon-greedy: uniform with probability epsilon, else greedy.
  void EpsilonGreedy(const float* obs, int n, double epsilon, Rng& rng, int* actions) const;

  nn::Mlp& q() { return q_; }
  const nn::Mlp& q() const { return q_; }
  nn::Mlp& target() { return target_; }
  const nn::Mlp& target() const { return target_; }
  Adam& optimizer() { return opt_; }
  const Adam& optimizer() const { return opt_; }
  uint64_t updates() const { return updates_; }
  void set_updates(uint64_t n) { updates_ = n; }
  int num_actions() const { return num_actions_; }

 private:
  LearnerDef def_;
  int num_actions_;
  nn::Mlp q_, target_;
  Adam opt_;
  uint64_t updates_ = 0;
  LearnerGroup* group_ = nullptr;
  std::vector<float> grads_;  // the flattened gradients and the loss, for the group's average
  // Workspaces, reused across updates of the same batch size.
  Eigen::MatrixXf s_, s_next_, q_next_target_, q_next_online_;
  std::vector<int> a_next_;    // a* per sample
  std::vector<float> q_next_;  // Q_target(s', a*) per sample
  std::vector<float> y_;
};

}  // namespace ddq
