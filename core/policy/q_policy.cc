#include "core/policy/q_policy.h"

#include "core/config/arena_def.h"

namespace ddq {

void GreedyActions(const nn::Mlp& q, const float* obs, int n, int* actions) {
  thread_local Eigen::MatrixXf x, qv;
  x = Eigen::Map<const Eigen::MatrixXf>(obs, kObsDim, n);
  q.Infer(x, &qv);
  for (int j = 0; j < n; ++j) {
    Eigen::Index best;
    qv.col(j).maxCoeff(&best);
    actions[j] = int(best);
  }
}

void EpsilonGreedyActions(const nn::Mlp& q, const float* obs, int n, double epsilon, Rng& rng,
                          int* actions) {
  GreedyActions(q, obs, n, actions);
  const uint32_t num_actions = uint32_t(q.out_dim());
  for (int j = 0; j < n; ++j) {
    const bool explore = rng.Uniform() < epsilon;
    const int random = int(rng.Below(num_actions));
    if (explore) actions[j] = random;
  }
}

}  // namespace ddq
