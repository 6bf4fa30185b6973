// LearnerDef: the learning core's hyperparameters (docs/LEARNING.md), YAML section `learner`;
// TrainDef: a run's budget and cadence, section `train`. Each field's unit, range and meaning are
// written once, in the Visit functions below; `ddq config --doc` prints them. Plain data in core/
// so that every role can read a config; the algorithms live in learner/.
#pragma once

#include <cstdint>
#include <string>

#include "core/config/config.h"

namespace ddq {

enum class Algorithm { kDdq, kDqn };
enum class WorldModelKind { kStructured, kFull };
// How the Q-network's step size follows the batch (the data-rich regime, docs/SCALING.md): not at
// all, or with the square root or the ratio of batch_size to lr_reference_batch.
enum class LrBatchScaling { kNone, kSqrt, kLinear };
const char* Name(Algorithm a);  // "ddq", "dqn": the config's and the snapshot's word
const char* Name(WorldModelKind m);

struct LearnerDef {
  Algorithm algorithm = Algorithm::kDdq;
  // --- Q-network (paper Fig. 8: 30 -> 64 -> |A|), shared by the three robots ---
  int q_hidden = 64;
  int q_layers = 2;
  double learning_rate = 0.001;
  double learning_rate_end = 0.0001;
  int learning_rate_decay_episodes = 15000;
  double discount = 0.9;
  int batch_size = 128;
  LrBatchScaling lr_batch_scaling = LrBatchScaling::kNone;
  int lr_reference_batch = 128;
  int replay_capacity = 100000;
  int learning_starts = 2000;
  int updates_per_step = 1;
  int target_update_interval = 250;
  bool double_dqn = true;
  double huber_delta = 1.0;
  double grad_clip = 10.0;
  double epsilon_start = 1.0;
  double epsilon_end = 0.05;
  int epsilon_decay_episodes = 4000;
  // --- Deep Dyna-Q (Peng et al. 2018; paper Fig. 7) ---
  int planning_steps = 4;
  int rollout_horizon = 1;
  double imagined_fraction = 0.5;
  bool batched_planning = false;
  bool planning_thread = false;
  WorldModelKind model = WorldModelKind::kStructured;
  int model_hidden = 64;
  int model_layers = 2;
  double model_learning_rate = 0.001;
  int model_batch_size = 64;
  int model_updates_per_step = 1;
  int model_warmup_updates = 500;
  bool model_sample = false;
  double min_log_std = -6.0;
  double max_log_std = 1.0;
};

// The fields' units, ranges and meanings, written once: YAML keys, --set, range checks, the
// resolved-config dump and `ddq config --doc` all come from here.
inline void VisitLearnerDef(LearnerDef& d, FieldVisitor& v) {
  v.Enum("algorithm", d.algorithm, {{"ddq", Algorithm::kDdq}, {"dqn", Algorithm::kDqn}},
         "ddq (Deep Dyna-Q) or dqn (the baseline)");
  // 30 -> 64 -> 64 -> |A|: the paper's width with a second hidden layer, which gets robots
  // round boxes and obstacles that one layer of 64 or 128 did not (docs/LEARNING.md).
  v.Field("q_hidden", d.q_hidden, 1, 4096, "neurons per hidden layer of the Q-network (paper: 64)");
  v.Field("q_layers", d.q_layers, 1, 8,
          "hidden layers of the Q-network, q_hidden neurons each (paper: 1; the default 2 reaches "
          "a better formation, docs/LEARNING.md)");
  v.Field("learning_rate", d.learning_rate, 1e-6, 1.0,
          "Adam step size of the Q-network (paper: 0.01)");
  // Linear decay of the Q-network's step size, by episodes (0 = constant). The default steadies
  // the late evaluations; over 15,000 episodes it ends after Deep Dyna-Q has learned the
  // formation and before DQN has (docs/LEARNING.md, "The decay's length").
  v.Field("learning_rate_end", d.learning_rate_end, 1e-6, 1.0,
          "Q-network step size at the end of its decay");
  v.Field("learning_rate_decay_episodes", d.learning_rate_decay_episodes, 0, 100000000,
          "episodes over which the Q-network step size falls linearly to learning_rate_end "
          "(0 = constant learning_rate)");
  v.Field("discount", d.discount, 0.0, 0.9999, "discount rate gamma (paper: 0.9)");
  v.Field("batch_size", d.batch_size, 1, 65536,
          "transitions per Q update (128 is steadier than 64: docs/LEARNING.md)");
  v.Enum("lr_batch_scaling", d.lr_batch_scaling,
         {{"none", LrBatchScaling::kNone},
          {"sqrt", LrBatchScaling::kSqrt},
          {"linear", LrBatchScaling::kLinear}},
         "Q step size times sqrt or the ratio of batch_size / lr_reference_batch (none: as set)");
  v.Field("lr_reference_batch", d.lr_reference_batch, 1, 65536,
          "the batch that learning_rate and learning_rate_end are meant for (lr_batch_scaling)");
  v.Field("replay_capacity", d.replay_capacity, 1, 100000000,
          "real transitions kept (each robot's step is one)");
  v.Field("learning_starts", d.learning_starts, 1, 100000000,
          "real transitions before the first update");
  v.Field("updates_per_step", d.updates_per_step, 0, 1000, "direct Q updates per environment step");
  v.Field("target_update_interval", d.target_update_interval, 1, 100000000,
          "Q updates between target-network copies");
  v.Field("double_dqn", d.double_dqn,
          "choose a' with the online network, value it with the target");
  v.Field("huber_delta", d.huber_delta, 1e-6, 1e6, "TD error where the Huber loss turns linear");
  v.Field("grad_clip", d.grad_clip, 0.0, 1e6, "global gradient-norm clip (0 = off)");
  v.Field("epsilon_start", d.epsilon_start, 0.0, 1.0, "exploration rate at episode 0");
  v.Field("epsilon_end", d.epsilon_end, 0.0, 1.0, "exploration rate after the decay");
  v.Field("epsilon_decay_episodes", d.epsilon_decay_episodes, 1, 100000000,
          "episodes over which epsilon falls linearly");
  v.Field("planning_steps", d.planning_steps, 0, 1000,
          "K planning updates per environment step (0 = DQN)");
  v.Field("rollout_horizon", d.rollout_horizon, 1, 100,
          "imagined steps per rollout from a real start state");
  // Share of a planning batch that is imagined (the rest is real). Half-real batches reach the
  // same formation at a third less compute than all-imagined ones (docs/LEARNING.md).
  v.Field("imagined_fraction", d.imagined_fraction, 0.0, 1.0,
          "share of a planning batch that is imagined (the rest is real)");
  // One policy pass and one model pass for all K planning batches of a step, instead of one
  // each: the imagined actions then come from the Q-network as it was before the step's first
  // planning update. docs/SCALING.md measures the cost, docs/RESULTS.md the learning.
  v.Field("batched_planning", d.batched_planning,
          "imagine the K planning batches of a step in one pass, with the policy before their "
          "updates (false: each after the previous update, as the paper's Fig. 7 reads)");
  // A second learner thread for the world model and imagining (learner/planning_thread.h). It
  // shortens a Learn call where a core is spare and costs a little CPU; docs/SCALING.md has both.
  v.Field("planning_thread", d.planning_thread,
          "update the world model and imagine the planning batches on a second thread while the "
          "direct Q updates run, with a copy of the Q-network from the start of the step");
  v.Enum("model", d.model,
         {{"structured", WorldModelKind::kStructured}, {"full", WorldModelKind::kFull}},
         "world model: structured (own motion learned, lidar and targets recomputed) or full");
  v.Field("model_hidden", d.model_hidden, 1, 4096,
          "neurons per hidden layer of the model nets (paper: 16)");
  v.Field("model_layers", d.model_layers, 1, 8, "hidden layers of the model nets (paper: 1)");
  v.Field("model_learning_rate", d.model_learning_rate, 1e-6, 1.0,
          "Adam step size of the world model");
  v.Field("model_batch_size", d.model_batch_size, 1, 65536, "transitions per world-model update");
  v.Field("model_updates_per_step", d.model_updates_per_step, 0, 1000,
          "world-model updates per environment step");
  v.Field("model_warmup_updates", d.model_warmup_updates, 0, 100000000,
          "world-model updates before planning starts");
  v.Field("model_sample", d.model_sample,
          "sample imagined next states from the Gaussian (else its mean)");
  v.Field("min_log_std", d.min_log_std, -20.0, 5.0, "lower clamp of the transition log-deviation");
  v.Field("max_log_std", d.max_log_std, -20.0, 5.0, "upper clamp of the transition log-deviation");
}

// The linear exploration schedule: epsilon_start falling to epsilon_end over
// epsilon_decay_episodes, then flat. The synchronous trainer, the service learner and the
// actors all read it from here.
double LinearEpsilon(const LearnerDef& def, uint64_t episodes);
// The Q-network's step size after `episodes`: learning_rate, falling linearly to
// learning_rate_end over learning_rate_decay_episodes when that is not 0.
// Times LrBatchFactor: 1, or sqrt or the ratio of batch_size / lr_reference_batch.
double QLearningRate(const LearnerDef& def, uint64_t episodes);
double LrBatchFactor(const LearnerDef& def);

// A training run's budget, evaluation and checkpoint cadence (YAML section `train`).
struct TrainDef {
  int episodes = 20000;
  int eval_interval = 1000;
  int eval_episodes = 100;
  int early_stop_evals = 0;
  int checkpoint_interval = 2000;
  int checkpoint_keep = 3;
  bool checkpoint_replay = true;
  int moving_average = 500;
  double progress_seconds = 10.0;
  std::string eval_suite;
};

// The fields' units, ranges and meanings, written once: YAML keys, --set, range checks, the
// resolved-config dump and `ddq config --doc` all come from here.
inline void VisitTrainDef(TrainDef& d, FieldVisitor& v) {
  v.Field("episodes", d.episodes, 1, 2000000000, "episode budget of the run (all arenas together)");
  v.Field("eval_interval", d.eval_interval, 0, 2000000000,
          "episodes between evaluations (0 = at the end)");
  v.Field("eval_episodes", d.eval_episodes, 1, 100000,
          "evaluation episodes on the validation seeds (the test seeds are for reports only)");
  v.Field("early_stop_evals", d.early_stop_evals, 0, 1000000,
          "stop when this many evaluations in a row have not beaten the best one on the "
          "validation seeds (0 = train the whole budget)");
  v.Field("checkpoint_interval", d.checkpoint_interval, 0, 2000000000,
          "episodes between checkpoints (0 = at the end only)");
  v.Field("checkpoint_keep", d.checkpoint_keep, 1, 1000, "newest checkpoints kept on disk");
  v.Field("checkpoint_replay", d.checkpoint_replay,
          "store the replay buffer in checkpoints (needed for a bit-exact resume)");
  v.Field("moving_average", d.moving_average, 1, 1000000, "episodes in the reward moving average");
  v.Field("progress_seconds", d.progress_seconds, 0.0, 86400.0,
          "seconds between progress lines (0 = every episode batch)");
  v.Field("eval_suite", d.eval_suite, {},
          "a generalisation suite (configs/suite.yaml): evaluate on its families' validation "
          "draws, eval_episodes shared evenly among them, instead of the training world's "
          "validation layouts; it then picks best.ddq and early stopping (empty = the training "
          "world)");
}
void ValidateLearnerDef(const LearnerDef& def);

}  // namespace ddq
