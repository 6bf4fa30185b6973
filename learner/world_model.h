// The Deep Dyna-Q world model (docs/LEARNING.md, paper Fig. 11-12): a transition network that
// predicts the next state as a Gaussian (mean and log-deviation heads, trained by Gaussian NLL) and
// a reward network (trained by MSE). Two forms:
//   structured: the transition net predicts only what the robot cannot know in advance, the
//     change of its own P and V and of the other robots' offsets R1-2 (8 values); the targets'
//     offsets G1-3 follow from the robot's own motion, the lidar is recomputed from the known
//     static layout, and the distance part of the reward is computed from the predicted next
//     observation, so the reward net only learns the collision penalties.
//   full: the transition net predicts the change of the whole 30-float observation and the
//     reward net the whole reward.
#pragma once

#include <cstdint>
#include <vector>

#include "core/config/arena_def.h"
#include "core/config/learner_def.h"
#include "core/group/group.h"
#include "core/nn/adam.h"
#include "core/nn/nn.h"
#include "learner/replay.h"

namespace ddq {

struct ModelLoss {
  float transition_nll = 0;
  float reward_mse = 0;
};

class WorldModel {
 public:
  WorldModel(const ArenaDef& arena, const LearnerDef& def, Rng& init_rng);

  // One update of both networks on real transitions. In a learner group the batch is this
  // member's share, and both networks' gradients (and the losses) are averaged over the group,
  // in one all-reduce, before the clips and steps.
  ModelLoss Update(const Batch& batch);
  // The group this model trains in (nullptr or a group of one: alone). Not owned.
  void set_group(LearnerGroup* group) { group_ = group; }
  // Imagined steps for n transitions: obs (kObsDim x n), actions (n), each transition's static
  // rectangles. Writes next_obs (kObsDim x n) and reward (n). `rng` is used only when sampling.
  void Predict(const float* obs, const int* actions, const StaticRectSet* rects, int n, Rng& rng,
               float* next_obs, float* reward);

  bool structured() const { return structured_; }
  int predicted_dims() const { return dims_; }
  uint64_t updates() const { return updates_; }
  void set_updates(uint64_t n) { updates_ = n; }
  nn::Mlp& transition() { return transition_; }
  const nn::Mlp& transition() const { return transition_; }
  nn::Mlp& reward() { return reward_; }
  const nn::Mlp& reward() const { return reward_; }
  Adam& transition_optimizer() { return transition_opt_; }
  const Adam& transition_optimizer() const { return transition_opt_; }
  Adam& reward_optimizer() { return reward_opt_; }
  const Adam& reward_optimizer() const { return reward_opt_; }

 private:
  void Inputs(const float* obs, const int* actions, int n, Eigen::MatrixXf* x) const;
  void Targets(const Batch& b, Eigen::MatrixXf* delta, Eigen::MatrixXf* reward) const;

  ArenaDef arena_;
  LearnerDef def_;
  bool structured_;
  int num_actions_;
  int dims_;  // predicted values per transition: 8 (structured) or kObsDim (full)
  nn::Mlp transition_, reward_;
  Adam transition_opt_, reward_opt_;
  uint64_t updates_ = 0;
  LearnerGroup* group_ = nullptr;
  std::vector<float> grads_;  // both networks' flattened gradients and the two losses
  Eigen::MatrixXf x_, delta_, rtarget_, mean_, log_std_, dmean_, dlog_std_, grad_, rgrad_, out_;
};

// Layer sizes of the transition and reward networks for a config.
std::vector<int> TransitionNetworkSizes(const LearnerDef& def, int num_actions);
std::vector<int> RewardNetworkSizes(const LearnerDef& def, int num_actions);

}  // namespace ddq
