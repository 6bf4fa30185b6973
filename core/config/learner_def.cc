#include "core/config/learner_def.h"

#include <algorithm>

namespace ddq {

const char* Name(Algorithm a) { return a == Algorithm::kDqn ? "dqn" : "ddq"; }
const char* Name(WorldModelKind m) { return m == WorldModelKind::kFull ? "full" : "structured"; }

void VisitLearnerDef(LearnerDef& d, FieldVisitor& v) {
  v.Enum("algorithm", d.algorithm, {{"ddq", Algorithm::kDdq}, {"dqn", Algorithm::kDqn}},
         "ddq (Deep Dyna-Q) or dqn (the baseline)");
  v.Field("q_hidden", d.q_hidden, 1, 4096, "neurons per hidden layer of the Q-network (paper: 64)");
  v.Field("q_layers", d.q_layers, 1, 8,
          "hidden layers of the Q-network, q_hidden neurons each (paper: 1; the default 2 reaches "
          "a better formation, docs/LEARNING.md)");
  v.Field("learning_rate", d.learning_rate, 1e-6, 1.0,
          "Adam step size of the Q-network (paper: 0.01)");
  v.Field("learning_rate_end", d.learning_rate_end, 1e-6, 1.0,
          "Q-network step size at the end of its decay");
  v.Field("learning_rate_decay_episodes", d.learning_rate_decay_episodes, 0, 100000000,
          "episodes over which the Q-network step size falls linearly to learning_rate_end "
          "(0 = constant learning_rate)");
  v.Field("discount", d.discount, 0.0, 0.9999, "discount rate gamma (paper: 0.9)");
  v.Field("batch_size", d.batch_size, 1, 65536, "transitions per Q update");
  v.Field("replay_capacity", d.replay_capacity, 1, 100000000, "real transitions kept");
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
  v.Field("rollout_horizon", d.rollout_horizon, 1, 100, "imagined steps per rollout");
  v.Field("imagined_fraction", d.imagined_fraction, 0.0, 1.0,
          "share of a planning batch that is imagined (the rest is real)");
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

void VisitTrainDef(TrainDef& d, FieldVisitor& v) {
  v.Field("episodes", d.episodes, 1, 2000000000, "episode budget of the run");
  v.Field("eval_interval", d.eval_interval, 0, 2000000000,
          "episodes between evaluations (0 = at the end)");
  v.Field("eval_episodes", d.eval_episodes, 1, 100000,
          "evaluation episodes on the fixed evaluation seeds");
  v.Field("checkpoint_interval", d.checkpoint_interval, 0, 2000000000,
          "episodes between checkpoints (0 = at the end only)");
  v.Field("checkpoint_keep", d.checkpoint_keep, 1, 1000, "newest checkpoints kept on disk");
  v.Field("checkpoint_replay", d.checkpoint_replay, "store the replay buffer in checkpoints");
  v.Field("moving_average", d.moving_average, 1, 1000000, "episodes in the reward moving average");
  v.Field("progress_seconds", d.progress_seconds, 0.0, 86400.0,
          "seconds between progress lines (0 = every episode batch)");
}

void ValidateLearnerDef(const LearnerDef& d) {
  if (d.epsilon_end > d.epsilon_start)
    throw ConfigError("config key 'learner.epsilon_end' must not exceed 'learner.epsilon_start'");
  if (d.min_log_std >= d.max_log_std)
    throw ConfigError("config key 'learner.min_log_std' must be below 'learner.max_log_std'");
  if (d.learning_starts < d.batch_size)
    throw ConfigError("config key 'learner.learning_starts' must be at least 'learner.batch_size'");
}

double QLearningRate(const LearnerDef& l, uint64_t episodes) {
  if (l.learning_rate_decay_episodes <= 0) return l.learning_rate;
  const double frac = std::min(1.0, double(episodes) / l.learning_rate_decay_episodes);
  return l.learning_rate + (l.learning_rate_end - l.learning_rate) * frac;
}

double LinearEpsilon(const LearnerDef& l, uint64_t episodes) {
  const double frac = std::min(1.0, double(episodes) / l.epsilon_decay_episodes);
  return l.epsilon_start + (l.epsilon_end - l.epsilon_start) * frac;
}

}  // namespace ddq
