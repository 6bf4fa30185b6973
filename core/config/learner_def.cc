#include "core/config/learner_def.h"

#include <algorithm>
#include <cmath>

namespace ddq {

const char* Name(Algorithm a) { return a == Algorithm::kDqn ? "dqn" : "ddq"; }
const char* Name(WorldModelKind m) { return m == WorldModelKind::kFull ? "full" : "structured"; }

void ValidateLearnerDef(const LearnerDef& d) {
  if (d.epsilon_end > d.epsilon_start)
    throw ConfigError("config key 'learner.epsilon_end' must not exceed 'learner.epsilon_start'");
  if (d.min_log_std >= d.max_log_std)
    throw ConfigError("config key 'learner.min_log_std' must be below 'learner.max_log_std'");
  if (d.learning_starts < d.batch_size)
    throw ConfigError("config key 'learner.learning_starts' must be at least 'learner.batch_size'");
}

double LrBatchFactor(const LearnerDef& l) {
  const double ratio = double(l.batch_size) / double(l.lr_reference_batch);
  switch (l.lr_batch_scaling) {
    case LrBatchScaling::kSqrt:
      return std::sqrt(ratio);
    case LrBatchScaling::kLinear:
      return ratio;
    case LrBatchScaling::kNone:
      break;
  }
  return 1.0;
}

double QLearningRate(const LearnerDef& l, uint64_t episodes) {
  const double f = LrBatchFactor(l);
  if (l.learning_rate_decay_episodes <= 0) return f * l.learning_rate;
  const double frac = std::min(1.0, double(episodes) / l.learning_rate_decay_episodes);
  return f * (l.learning_rate + (l.learning_rate_end - l.learning_rate) * frac);
}

double LinearEpsilon(const LearnerDef& l, uint64_t episodes) {
  const double frac = std::min(1.0, double(episodes) / l.epsilon_decay_episodes);
  return l.epsilon_start + (l.epsilon_end - l.epsilon_start) * frac;
}

}  // namespace ddq
