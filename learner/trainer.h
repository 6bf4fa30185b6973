// The synchronous single-process trainer: M arenas and the learner in one loop, deterministic
// for a given seed. Checkpoints are taken at episode boundaries (all arenas end their 35-step
// episodes together), so a resumed run continues bit for bit as an unbroken one.
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "checkpoint.pb.h"
#include "core/evaluate.h"
#include "core/q_policy.h"
#include "core/run_config.h"
#include "core/vec_arena.h"
#include "learner/agent_state.h"
#include "learner/dyna_q.h"

namespace ddq {

struct Progress {
  uint64_t episode = 0, budget = 0, env_steps = 0;
  double epsilon = 0;
  double mean_reward = 0;       // moving average of the total episode reward
  double achievement_rate = 0;  // over the same window
  double steps_per_second = 0;  // environment (decision) steps of all arenas
  double eta_seconds = 0;
  LearnStats learn;
};

// The greedy Q-network policy as a Controller (evaluation, rendering).
class GreedyController : public Controller {
 public:
  explicit GreedyController(const QLearner& q) : q_(q.q()) {}
  explicit GreedyController(const nn::Mlp& q) : q_(q) {}
  void Act(const Arena&, const float* obs, int* actions) override {
    GreedyActions(q_, obs, kNumRobots, actions);
  }

 private:
  const nn::Mlp& q_;
};

// Throws (ConfigError or SnapshotError, naming the difference) unless the newest good
// checkpoint in `checkpoint_dir`, if there is one, would resume under `cfg`. It reads the files
// and builds nothing, so a study can check every run before it trains any.
void CheckResumable(const DdqConfig& cfg, const std::string& checkpoint_dir);

class SyncTrainer {
 public:
  // `checkpoint_dir` empty = no checkpoints.
  SyncTrainer(const DdqConfig& cfg, std::string checkpoint_dir);

  // Loads the newest good checkpoint of checkpoint_dir (falling back past bad ones, which
  // `log` hears about). Returns false when there is none. Throws on a config mismatch.
  bool Resume(const std::function<void(const std::string&)>& log);
  // Trains until the episode budget or `stop`; checkpoints on the way and at the end.
  void Run(const std::atomic<bool>* stop, const std::function<void(const Progress&)>& progress);

  EvalMetrics Evaluate(int episodes) const;
  pb::Snapshot MakeSnapshot() const;
  pb::Checkpoint MakeCheckpoint() const;
  void RestoreCheckpoint(const pb::Checkpoint& ckpt);
  void SaveCheckpoint();

  const DdqConfig& config() const { return cfg_; }
  DynaQAgent& agent() { return agent_; }
  const std::vector<EpisodeRecord>& history() const { return history_; }
  const std::vector<EvalPoint>& evals() const { return evals_; }
  uint64_t episodes() const { return episodes_; }
  uint64_t env_steps() const { return env_steps_; }
  double wall_seconds() const { return wall_seconds_; }
  double Epsilon() const;

 private:
  void Step();
  void AtEpisodeBoundary();

  DdqConfig cfg_;
  std::string checkpoint_dir_;
  VecArena vec_;
  DynaQAgent agent_;
  std::vector<int> actions_;
  VecStep out_;
  uint64_t episodes_ = 0, env_steps_ = 0, checkpoint_index_ = 0;
  double wall_seconds_ = 0;  // accumulated over resumed segments
  std::vector<EpisodeRecord> history_;
  std::vector<EvalPoint> evals_;
};

// A snapshot's Q-network as a usable policy, with the config it was trained with. Throws
// SnapshotError / ConfigError naming the file.
struct LoadedPolicy {
  DdqConfig config;
  std::unique_ptr<QLearner> q;
  pb::Snapshot snapshot;
};
LoadedPolicy LoadPolicy(const std::string& snapshot_path);

}  // namespace ddq
