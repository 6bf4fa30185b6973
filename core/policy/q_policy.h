// Acting with a Q-network: greedy and epsilon-greedy actions for a batch of observations.
// Shared by the learner (evaluation) and the actors (which never include learner code).
#pragma once

#include "core/base/rng.h"
#include "core/nn/nn.h"

namespace ddq {

// Greedy actions for n observations (kObsDim x n, column-major).
void GreedyActions(const nn::Mlp& q, const float* obs, int n, int* actions);
// Uniform with probability epsilon, else greedy. Two draws per observation whatever the
// outcome, so the RNG stream does not depend on the network.
void EpsilonGreedyActions(const nn::Mlp& q, const float* obs, int n, double epsilon, Rng& rng,
                          int* actions);

}  // namespace ddq

#include <vector>

#include "core/config/arena_def.h"
#include "core/config/learner_def.h"

namespace ddq {
// The Q-network's layer sizes, {30, q_hidden x q_layers, |A|} (paper Fig. 8: one layer of 64),
// as every role builds it and as snapshots store it ("q.0.weight" (q_hidden, 30), ...).
inline std::vector<int> QLayerSizes(const LearnerDef& def, int num_actions) {
  std::vector<int> sizes(size_t(def.q_layers) + 2, def.q_hidden);
  sizes.front() = kObsDim;
  sizes.back() = num_actions;
  return sizes;
}
}  // namespace ddq
