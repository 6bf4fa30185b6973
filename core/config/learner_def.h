// LearnerDef: the learning core's hyperparameters (DESIGN §5), YAML section `learner`.
// Plain data in core/ so that every role can read a config; the algorithms live in learner/.
#pragma once

#include <cstdint>
#include <string>

#include "core/config/config.h"

namespace ddq {

enum class Algorithm { kDdq, kDqn };
enum class WorldModelKind { kStructured, kFull };
const char* Name(Algorithm a);  // "ddq", "dqn": the config's and the snapshot's word
const char* Name(WorldModelKind m);

struct LearnerDef {
  Algorithm algorithm = Algorithm::kDdq;  // Deep Dyna-Q, or DQN (the baseline)
  // --- Q-network (paper Fig. 8: 30 -> 64 -> |A|), shared by the three robots ---
  // 30 -> 64 -> 64 -> |A|: the paper's width with a second hidden layer, which gets robots
  // round boxes and obstacles that one layer of 64 or 128 did not (docs/LEARNING.md).
  int q_hidden = 64;             // neurons per hidden layer (paper: 64)
  int q_layers = 2;              // hidden layers (paper: 1)
  double learning_rate = 0.001;  // Adam step size of the Q-network (paper: 0.01; docs/LEARNING.md)
  // Linear decay of the Q-network's step size, by episodes (0 = constant). The default steadies
  // the late evaluations; over 15,000 episodes it ends after Deep Dyna-Q has learned the
  // formation and before DQN has (docs/LEARNING.md, "The decay's length").
  double learning_rate_end = 0.0001;  // step size once the decay is over
  int learning_rate_decay_episodes = 15000;
  double discount = 0.9;         // gamma (paper's best: 0.9)
  int batch_size = 128;          // transitions per Q update (steadier than 64: docs/LEARNING.md)
  int replay_capacity = 100000;  // real transitions kept (each robot's step is one)
  int learning_starts = 2000;    // real transitions before the first update
  int updates_per_step = 1;      // direct Q updates per environment step (of all arenas)
  int target_update_interval = 250;   // Q updates between hard target-network copies
  bool double_dqn = true;             // select a' with the online net, evaluate with the target
  double huber_delta = 1.0;           // TD-error where the Huber loss turns linear
  double grad_clip = 10.0;            // global gradient-norm clip (0 = off)
  double epsilon_start = 1.0;         // exploration at episode 0
  double epsilon_end = 0.05;          // exploration after the decay
  int epsilon_decay_episodes = 4000;  // linear decay length, in episodes
  // --- Deep Dyna-Q (Peng et al. 2018; paper Fig. 7) ---
  int planning_steps = 4;   // K planning updates per environment step; 0 = DQN exactly
  int rollout_horizon = 1;  // imagined steps per rollout from a real start state
  // Share of a planning batch that is imagined (the rest is real). Half-real batches reach the
  // same formation at a third less compute than all-imagined ones (docs/LEARNING.md).
  double imagined_fraction = 0.5;
  // kStructured: own motion learned, lidar and targets recomputed; kFull: the whole next
  // observation learned.
  WorldModelKind model = WorldModelKind::kStructured;
  int model_hidden = 64;               // neurons per hidden layer of transition and reward nets
  int model_layers = 2;                // hidden layers (paper: 1 layer of 16)
  double model_learning_rate = 0.001;  // Adam step size of the world model
  int model_batch_size = 64;           // transitions per world-model update
  int model_updates_per_step = 1;      // world-model updates per environment step
  int model_warmup_updates = 500;      // world-model updates before planning starts
  bool model_sample = false;           // sample imagined next states (else use the mean)
  double min_log_std = -6.0;           // clamp of the transition net's log-deviation head
  double max_log_std = 1.0;
};

void VisitLearnerDef(LearnerDef& def, FieldVisitor& v);

// The linear exploration schedule: epsilon_start falling to epsilon_end over
// epsilon_decay_episodes, then flat. The synchronous trainer, the service learner and the
// actors all read it from here.
double LinearEpsilon(const LearnerDef& def, uint64_t episodes);
// The Q-network's step size after `episodes`: learning_rate, falling linearly to
// learning_rate_end over learning_rate_decay_episodes when that is not 0.
double QLearningRate(const LearnerDef& def, uint64_t episodes);

// A training run's budget, evaluation and checkpoint cadence (YAML section `train`).
struct TrainDef {
  int episodes = 20000;            // episode budget (all arenas together)
  int eval_interval = 1000;        // episodes between greedy evaluations (0 = only at the end)
  int eval_episodes = 100;         // evaluation episodes, on the fixed evaluation seeds
  int checkpoint_interval = 2000;  // episodes between checkpoints (0 = only at the end)
  int checkpoint_keep = 3;         // newest checkpoints kept
  bool checkpoint_replay = true;   // include the replay buffer (needed for a bit-exact resume)
  int moving_average = 500;        // episodes in the reward curve's moving average
  double progress_seconds = 10.0;  // seconds between progress lines
};
void VisitTrainDef(TrainDef& def, FieldVisitor& v);
void ValidateLearnerDef(const LearnerDef& def);

}  // namespace ddq
