// Deep Dyna-Q (Peng et al. 2018; paper Fig. 7), with DQN as the K = 0 / no-model special case.
// After every environment step the agent runs, in order:
//   1. direct RL: `updates_per_step` Q updates on real transitions;
//   2. world-model learning: `model_updates_per_step` updates of the transition and reward nets;
//   3. planning: K Q updates on batches whose `imagined_fraction` comes from the world model:
//      start states drawn from real experience, actions from the current epsilon-greedy policy,
//      next states and rewards from the model, rolled `rollout_horizon` steps. With
//      `batched_planning` the K batches are imagined together (one policy and one model pass
//      over K times the states) before the K updates; without it, each batch just before its
//      update.
// With `planning_thread`, stages 2 and 3's imagining run on a second thread (PlanningThread)
// while this one makes the direct updates, and each imagined batch is handed back for its Q
// update as soon as it is ready. The imagined actions then come from a copy of the Q-network
// taken at the start of the call. Still deterministic (the threads meet at fixed points, and
// each owns its RNG streams), and with epsilon 1 bit-identical to one thread.
// Real and imagined experience are kept apart: imagined transitions never enter the replay.
// Each stage draws from its own RNG stream, so with K = 0 the Q-network follows exactly the
// trajectory DQN does, whatever the model does meanwhile.
#pragma once

#include <memory>
#include <vector>

#include "core/config/arena_def.h"
#include "core/config/learner_def.h"
#include "core/roles/experience.h"
#include "learner/dqn_update.h"
#include "learner/planning_thread.h"
#include "learner/replay.h"
#include "learner/world_model.h"

namespace ddq {

struct LearnStats {
  float q_loss = 0;      // last direct update
  float plan_loss = 0;   // last planning update
  ModelLoss model_loss;  // last model update
};

class DynaQAgent {
 public:
  DynaQAgent(const ArenaDef& arena, const LearnerDef& def, uint64_t seed);
  ~DynaQAgent();

  // epsilon-greedy actions for n observations (kObsDim x n), from the acting stream.
  void Act(const float* obs, int n, double epsilon, int* actions);
  // Stores one real transition.
  void Remember(const float* obs, int action, float reward, const float* next_obs, bool terminal,
                const StaticRectSet& rects);
  // The three stages above, after one environment step. `epsilon` is the policy's current one.
  void Learn(double epsilon);
  // Learn at the schedules' point after `episodes`: the Q step size from QLearningRate and the
  // policy's epsilon from LinearEpsilon (what both trainers do after every environment step).
  void LearnAfter(uint64_t episodes);

  // CPU time spent inside Learn (the calling thread's, plus the planning thread's), and the number
  // of calls, since this agent was made (not checkpointed: it describes this process, not the
  // training state). Both trainers report it, so a Learn call's cost can be compared between them.
  double learn_cpu_seconds() const { return learn_cpu_seconds_ + planning_thread_cpu_seconds(); }
  // The planning thread's share of it (0 without one): a caller that reads its own thread's CPU
  // clock adds this to count the whole of the learner's.
  double planning_thread_cpu_seconds() const { return thread_ ? thread_->cpu_seconds() : 0.0; }
  uint64_t learn_calls() const { return learn_calls_; }

  // Trains as one member of `group` (not owned; nullptr: alone). Each member's replay is its own
  // shard, and each update samples this member's share of the batch from it (batch_size / P,
  // model_batch_size / P: both must divide), whose gradients the group averages: the same update
  // as one learner sampling the whole batch. With `replicated` every member holds the same replay
  // and RNG streams, samples the whole batch and keeps its own rows of it: then the group's
  // networks follow one learner's to rounding (the equivalence tests). Throws ConfigError when
  // the batches do not divide or the planning thread is on (its collectives would interleave
  // with the calling thread's).
  void set_group(LearnerGroup* group, bool replicated = false);
  const LearnerGroup* group() const { return group_; }
  // Member 0's networks (Q, target, world model) to every member; a collective. The optimisers'
  // state is not sent: set_group calls this on fresh agents, and a resumed group restores the
  // same checkpointed state on every member.
  void SyncNetworks();
  // Sharded members (not replicated) other than member 0 re-derive their sampling streams (q,
  // model, plan) from their present state and their rank, so that members started from one
  // seed, or resumed from one checkpoint, do not draw the same replay positions and imagined
  // starts as each other. set_group calls it; a resumed group calls it after the restore.
  void SeparateSamplingStreams();

  bool uses_model() const { return model_ != nullptr; }
  QLearner& q() { return q_; }
  const QLearner& q() const { return q_; }
  WorldModel* model() { return model_.get(); }
  const WorldModel* model() const { return model_.get(); }
  ReplayBuffer& replay() { return replay_; }
  const ReplayBuffer& replay() const { return replay_; }
  const LearnStats& stats() const { return stats_; }
  uint64_t planning_updates() const { return planning_updates_; }
  void set_planning_updates(uint64_t n) { planning_updates_ = n; }
  // RNG streams in checkpoint order: act, q, model, plan.
  std::array<Rng*, 4> rngs() { return {&rng_act_, &rng_q_, &rng_model_, &rng_plan_}; }
  std::array<const Rng*, 4> rngs() const { return {&rng_act_, &rng_q_, &rng_model_, &rng_plan_}; }

 private:
  // Stage 1: the direct Q updates on real experience.
  void UpdateQ();
  // Stage 2: the world-model updates.
  void UpdateModel();
  // Imagines planning batches first .. first + count - 1 of this step in one pass, choosing
  // actions with `policy`. With count 1 it is one step of the paper's planning loop.
  void Imagine(const nn::Mlp& policy, double epsilon, int first, int count);
  // One Q update on planning batch c.
  void PlanUpdate(int c);
  // What this member samples for a batch of n: n alone, n / P sharded, n replicated.
  int Sampled(int n) const;
  // This member's rows of `b` when replicated, else `b` itself (`scratch` holds the rows).
  const Batch& Mine(const Batch& b, Batch* scratch) const;
  // Stages 2 and 3 with the planning thread.
  void LearnThreaded(double epsilon);

  ArenaDef arena_;
  LearnerDef def_;
  Rng rng_init_, rng_act_, rng_q_, rng_model_, rng_plan_;
  QLearner q_;
  std::unique_ptr<WorldModel> model_;
  ReplayBuffer replay_;
  LearnStats stats_;
  uint64_t planning_updates_ = 0;
  double learn_cpu_seconds_ = 0;
  uint64_t learn_calls_ = 0;
  Batch batch_, model_batch_, real_part_;
  std::vector<Batch> plan_batches_;
  std::vector<float> starts_, next_;
  std::vector<StaticRectSet> rects_;
  std::vector<int> actions_;
  std::vector<float> rewards_;
  LearnerGroup* group_ = nullptr;
  bool replicated_ = false;
  Batch share_;                             // Mine's rows
  nn::Mlp policy_;                          // the planning thread's copy of the Q-network
  std::unique_ptr<PlanningThread> thread_;  // made by the first threaded Learn call
};

// Stores every transition of an actor's batch, in order, with its episode's rectangles.
void RememberBatch(const ExperienceBatch& batch, DynaQAgent* agent);

}  // namespace ddq
