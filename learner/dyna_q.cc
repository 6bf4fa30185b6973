#include "learner/dyna_q.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "core/base/parallel.h"
#include "core/config/config.h"
#include "core/policy/q_policy.h"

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

DynaQAgent::~DynaQAgent() = default;

void DynaQAgent::Learn(double epsilon) {
  if (replay_.size() < def_.learning_starts) return;
  if (model_ && def_.planning_thread) return LearnThreaded(epsilon);
  // 1. Direct RL on real experience.
  UpdateQ();
  if (!model_) return;
  // 2. World-model learning on real experience.
  UpdateModel();
  // 3. Planning on imagined experience, once the model has had its warm-up.
  if (model_->updates() < uint64_t(def_.model_warmup_updates)) return;
  const int k_steps = def_.planning_steps;
  if (def_.batched_planning) {
    if (k_steps > 0) Imagine(q_.q(), epsilon, 0, k_steps);
    for (int c = 0; c < k_steps; ++c) PlanUpdate(c);
  } else {
    for (int c = 0; c < k_steps; ++c) {
      Imagine(q_.q(), epsilon, c, 1);
      PlanUpdate(c);
    }
  }
}

void DynaQAgent::LearnThreaded(double epsilon) {
  if (!thread_) thread_ = std::make_unique<PlanningThread>();
  const int k_steps = def_.planning_steps;
  // Everything the planning thread touches is its own for the call: the model, rng_model_ and
  // rng_plan_, the imagining workspaces, the planning batches and this copy of the Q-network.
  // Both threads only read the replay, which nothing writes during a call.
  policy_.CopyFrom(q_.q());
  if (int(plan_batches_.size()) < k_steps) plan_batches_.resize(size_t(k_steps));
  thread_->Start([this, epsilon, k_steps] {
    UpdateModel();  // 2.
    if (model_->updates() < uint64_t(def_.model_warmup_updates)) return;
    if (def_.batched_planning) {
      if (k_steps > 0) Imagine(policy_, epsilon, 0, k_steps);
      thread_->Publish(k_steps);
    } else {
      for (int c = 0; c < k_steps; ++c) {
        Imagine(policy_, epsilon, c, 1);
        thread_->Publish(c + 1);
      }
    }
  });
  try {
    UpdateQ();  // 1., meanwhile
    // 3. Each planning update as soon as its batch is ready (none before the warm-up).
    for (int c = 0; c < k_steps && thread_->WaitFor(c + 1) > c; ++c) PlanUpdate(c);
  } catch (...) {
    try {
      thread_->Finish();  // the job uses this agent: it must end before the error leaves
    } catch (...) {       // the first error is the one reported
    }
    throw;
  }
  thread_->Finish();
}

void DynaQAgent::set_group(LearnerGroup* group, bool replicated) {
  const int p = group ? group->size() : 1;
  if (p > 1) {
    if (def_.batch_size % p != 0 || (model_ && def_.model_batch_size % p != 0))
      throw ConfigError("a learner group of " + std::to_string(p) +
                        " splits every batch evenly: learner.batch_size (" +
                        std::to_string(def_.batch_size) + ") and learner.model_batch_size (" +
                        std::to_string(def_.model_batch_size) + ") must be multiples of " +
                        std::to_string(p));
    if (model_ && def_.planning_thread)
      throw ConfigError("learner.planning_thread cannot be used in a learner group (group size " +
                        std::to_string(p) +
                        "): its collectives would interleave with the learner thread's");
  }
  group_ = group;
  replicated_ = replicated;
  q_.set_group(group);
  if (model_) model_->set_group(group);
  if (p > 1) SyncNetworks();
  SeparateSamplingStreams();
}

void DynaQAgent::SeparateSamplingStreams() {
  if (!group_ || group_->size() < 2 || replicated_ || group_->rank() == 0) return;
  for (Rng* r : {&rng_q_, &rng_model_, &rng_plan_})
    r->Seed(MixSeed(r->state()[0], r->state()[3], uint64_t(group_->rank())));
}

void DynaQAgent::SyncNetworks() {
  // Member 0's networks to every member: members may start from their own seeds.
  const auto sync = [this](nn::Mlp& net) {
    std::vector<float> flat = net.FlattenParams();
    std::string bytes(reinterpret_cast<const char*>(flat.data()), flat.size() * sizeof(float));
    group_->Broadcast(&bytes);
    std::memcpy(flat.data(), bytes.data(), bytes.size());
    net.UnflattenParams(flat);
  };
  sync(q_.q());
  sync(q_.target());
  if (model_) {
    sync(model_->transition());
    sync(model_->reward());
  }
}

int DynaQAgent::Sampled(int n) const { return group_ && !replicated_ ? n / group_->size() : n; }

const Batch& DynaQAgent::Mine(const Batch& b, Batch* scratch) const {
  if (!group_ || !replicated_ || group_->size() == 1) return b;
  const Share s = ShareOf(b.size(), group_->rank(), group_->size());
  scratch->Resize(s.count());
  const auto rows = [&](const auto& from, auto& to, size_t width) {
    std::copy(from.begin() + std::ptrdiff_t(s.begin * width),
              from.begin() + std::ptrdiff_t(s.end * width), to.begin());
  };
  rows(b.obs, scratch->obs, kObsDim);
  rows(b.next_obs, scratch->next_obs, kObsDim);
  rows(b.action, scratch->action, 1);
  rows(b.reward, scratch->reward, 1);
  rows(b.terminal, scratch->terminal, 1);
  rows(b.index, scratch->index, 1);
  return *scratch;
}

void DynaQAgent::UpdateQ() {
  for (int u = 0; u < def_.updates_per_step; ++u) {
    replay_.Sample(Sampled(def_.batch_size), rng_q_, &batch_);
    stats_.q_loss = q_.Update(Mine(batch_, &share_));
  }
}

void DynaQAgent::UpdateModel() {
  for (int u = 0; u < def_.model_updates_per_step; ++u) {
    replay_.Sample(Sampled(def_.model_batch_size), rng_model_, &model_batch_);
    stats_.model_loss = model_->Update(Mine(model_batch_, &share_));
  }
}

namespace {

// Slot k of `to` := slot j of (obs, next_obs) with the given action, reward and terminal flag.
void PutTransition(Batch& to, int k, const float* obs, const float* next_obs, int j, int action,
                   float reward, float terminal, uint32_t index) {
  std::memcpy(&to.obs[size_t(k) * kObsDim], &obs[size_t(j) * kObsDim], kObsDim * sizeof(float));
  std::memcpy(&to.next_obs[size_t(k) * kObsDim], &next_obs[size_t(j) * kObsDim],
              kObsDim * sizeof(float));
  to.action[k] = action;
  to.reward[k] = reward;
  to.terminal[k] = terminal;
  to.index[k] = index;
}

}  // namespace

void DynaQAgent::Imagine(const nn::Mlp& policy, double epsilon, int first, int count) {
  const int b = Sampled(def_.batch_size);
  const int imagined = std::clamp(int(std::lround(b * def_.imagined_fraction)), 0, b);
  const int horizon = def_.rollout_horizon;
  const int starts = (imagined + horizon - 1) / std::max(horizon, 1);  // per planning batch
  const int all = starts * count;
  if (int(plan_batches_.size()) < first + count) plan_batches_.resize(size_t(first + count));
  for (int c = 0; c < count; ++c) plan_batches_[size_t(first + c)].Resize(b);
  // Batch first + c holds rollouts c * starts .. (c + 1) * starts - 1, step by step of the
  // horizon.
  int filled = 0;
  if (imagined > 0) {
    replay_.SampleStates(all, rng_plan_, &starts_, &rects_);
    actions_.resize(all);
    rewards_.resize(all);
    next_.resize(starts_.size());
    for (int h = 0; h < horizon && filled < imagined; ++h) {
      EpsilonGreedyActions(policy, starts_.data(), all, epsilon, rng_plan_, actions_.data());
      model_->Predict(starts_.data(), actions_.data(), rects_.data(), all, rng_plan_, next_.data(),
                      rewards_.data());
      const int take = std::min(starts, imagined - filled);
      for (int c = 0; c < count; ++c)
        for (int j = 0; j < take; ++j) {
          const int r = c * starts + j;
          // Episodes end by time limit only: an imagined step bootstraps.
          PutTransition(plan_batches_[size_t(first + c)], filled + j, starts_.data(), next_.data(),
                        r, actions_[r], rewards_[r], 0.0f, 0);
        }
      filled += take;
      starts_.swap(next_);
    }
  }
  if (filled < b)  // the real share of each planning batch
    for (int c = 0; c < count; ++c) {
      replay_.Sample(b - filled, rng_plan_, &real_part_);
      for (int j = 0; j < b - filled; ++j)
        PutTransition(plan_batches_[size_t(first + c)], filled + j, real_part_.obs.data(),
                      real_part_.next_obs.data(), j, real_part_.action[j], real_part_.reward[j],
                      real_part_.terminal[j], real_part_.index[j]);
    }
}

void DynaQAgent::PlanUpdate(int c) {
  stats_.plan_loss = q_.Update(Mine(plan_batches_[size_t(c)], &share_));
  ++planning_updates_;
}

void RememberBatch(const ExperienceBatch& b, DynaQAgent* agent) {
  for (size_t k = 0; k < b.count(); ++k)
    agent->Remember(&b.obs[k * kObsDim], b.action[k], b.reward[k], &b.next_obs[k * kObsDim],
                    b.terminal[k] != 0, b.layouts[b.layout[k]]);
}

}  // namespace ddq
