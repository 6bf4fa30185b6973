#include "learner/dyna_q.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "core/base/parallel.h"

namespace ddq {

DynaQAgent::DynaQAgent(const ArenaDef& arena, const LearnerDef& def, uint64_t seed)
    : arena_(arena),
      def_(def),
      rng_init_(MixSeed(seed, 0x696E6974)),  // "init"
      rng_act_(MixSeed(seed, 0x61637421)),
      rng_q_(MixSeed(seed, 0x71757064)),
      rng_model_(MixSeed(seed, 0x6D6F646C)),
      rng_plan_(MixSeed(seed, 0x706C616E)),
      q_(def, arena.NumActions(), rng_init_),
      replay_(def.replay_capacity) {
  // The model's initial weights come from their own stream, after the Q-network's, so adding
  // a model never changes the Q-network's initial weights.
  if (def.algorithm == Algorithm::kDdq) {
    Rng model_init(MixSeed(seed, 0x6D696E69));
    model_ = std::make_unique<WorldModel>(arena, def, model_init);
  }
}

void DynaQAgent::Act(const float* obs, int n, double epsilon, int* actions) {
  q_.EpsilonGreedy(obs, n, epsilon, rng_act_, actions);
}

void DynaQAgent::Remember(const float* obs, int action, float reward, const float* next_obs,
                          bool terminal, const StaticRectSet& rects) {
  replay_.Add(obs, action, reward, next_obs, terminal, rects);
}

void DynaQAgent::LearnAfter(uint64_t episodes) {
  // Two clock reads a call (well under a microsecond) against a Learn of about a millisecond.
  const double start = ThisThreadCpuSeconds();
  q_.optimizer().set_learning_rate(QLearningRate(def_, episodes));
  Learn(LinearEpsilon(def_, episodes));
  learn_cpu_seconds_ += ThisThreadCpuSeconds() - start;
  ++learn_calls_;
}

void DynaQAgent::Learn(double epsilon) {
  if (replay_.size() < def_.learning_starts) return;
  // 1. Direct RL on real experience.
  for (int u = 0; u < def_.updates_per_step; ++u) {
    replay_.Sample(def_.batch_size, rng_q_, &batch_);
    stats_.q_loss = q_.Update(batch_);
  }
  if (!model_) return;
  // 2. World-model learning on real experience.
  for (int u = 0; u < def_.model_updates_per_step; ++u) {
    replay_.Sample(def_.model_batch_size, rng_model_, &batch_);
    stats_.model_loss = model_->Update(batch_);
  }
  // 3. Planning on imagined experience, once the model has had its warm-up.
  if (model_->updates() < uint64_t(def_.model_warmup_updates)) return;
  for (int k = 0; k < def_.planning_steps; ++k) Plan(epsilon);
}

void DynaQAgent::Plan(double epsilon) {
  const int b = def_.batch_size;
  const int imagined = std::clamp(int(std::lround(b * def_.imagined_fraction)), 0, b);
  const int horizon = def_.rollout_horizon;
  const int starts = (imagined + horizon - 1) / std::max(horizon, 1);
  plan_batch_.Resize(b);
  int filled = 0;
  if (imagined > 0) {
    replay_.SampleStates(starts, rng_plan_, &starts_, &rects_);
    actions_.resize(starts);
    rewards_.resize(starts);
    next_.resize(starts_.size());
    for (int h = 0; h < horizon && filled < imagined; ++h) {
      q_.EpsilonGreedy(starts_.data(), starts, epsilon, rng_plan_, actions_.data());
      model_->Predict(starts_.data(), actions_.data(), rects_.data(), starts, rng_plan_,
                      next_.data(), rewards_.data());
      for (int j = 0; j < starts && filled < imagined; ++j, ++filled) {
        std::memcpy(&plan_batch_.obs[size_t(filled) * kObsDim], &starts_[size_t(j) * kObsDim],
                    kObsDim * sizeof(float));
        std::memcpy(&plan_batch_.next_obs[size_t(filled) * kObsDim], &next_[size_t(j) * kObsDim],
                    kObsDim * sizeof(float));
        plan_batch_.action[filled] = actions_[j];
        plan_batch_.reward[filled] = rewards_[j];
        plan_batch_.terminal[filled] = 0.0f;  // episodes end by time limit only: bootstrap
        plan_batch_.index[filled] = 0;
      }
      starts_.swap(next_);
    }
  }
  if (filled < b) {  // the real share of the planning batch
    replay_.Sample(b - filled, rng_plan_, &real_part_);
    for (int j = 0; j < b - filled; ++j) {
      const int k = filled + j;
      std::memcpy(&plan_batch_.obs[size_t(k) * kObsDim], &real_part_.obs[size_t(j) * kObsDim],
                  kObsDim * sizeof(float));
      std::memcpy(&plan_batch_.next_obs[size_t(k) * kObsDim],
                  &real_part_.next_obs[size_t(j) * kObsDim], kObsDim * sizeof(float));
      plan_batch_.action[k] = real_part_.action[j];
      plan_batch_.reward[k] = real_part_.reward[j];
      plan_batch_.terminal[k] = real_part_.terminal[j];
      plan_batch_.index[k] = real_part_.index[j];
    }
  }
  stats_.plan_loss = q_.Update(plan_batch_);
  ++planning_updates_;
}

void RememberBatch(const ExperienceBatch& b, DynaQAgent* agent) {
  for (size_t k = 0; k < b.count(); ++k)
    agent->Remember(&b.obs[k * kObsDim], b.action[k], b.reward[k], &b.next_obs[k * kObsDim],
                    b.terminal[k] != 0, b.layouts[b.layout[k]]);
}

}  // namespace ddq
