// Acting with a Q-network: greedy and epsilon-greedy actions for a batch of observations.
// Shared by the learner (evaluation) and the actors (which never include learner code).
#pragma once

#include "core/nn.h"
#include "core/rng.h"

namespace ddq {

// Greedy actions for n observations (kObsDim x n, column-major).
void GreedyActions(const nn::Mlp& q, const float* obs, int n, int* actions);
// Uniform with probability epsilon, else greedy. Two draws per observation whatever the
// outcome, so the RNG stream does not depend on the network.
void EpsilonGreedyActions(const nn::Mlp& q, const float* obs, int n, double epsilon, Rng& rng,
                          int* actions);

}  // namespace ddq

#include <vector>

#include "core/arena_def.h"

namespace ddq {
// The Q-network's layer sizes: {30, hidden, |A|} (paper Fig. 8).
inline std::vector<int> QLayerSizes(int hidden, int num_actions) {
  return {kObsDim, hidden, num_actions};
}
}  // namespace ddq
