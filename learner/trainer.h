// The synchronous single-process trainer: the acting loop (actors/actor.h) and the learner in
// one loop, deterministic for a given seed. The actor sees the learner's own network as its
// weight source and hands every step's transitions to the learner in process, which learns at
// once: one decision step of all arenas, then one Learn call. Checkpoints are taken at episode
// boundaries (all arenas end their 35-step episodes together), so a resumed run continues bit for
// bit as an unbroken one.
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "actors/actor.h"
#include "checkpoint.pb.h"
#include "core/config/run_config.h"
#include "core/policy/q_policy.h"
#include "core/roles/in_process.h"
#include "core/sim/evaluate.h"
#include "core/sim/greedy_controller.h"
#include "core/sim/vec_arena.h"
#include "learner/agent_state.h"
#include "learner/checkpoint_dir.h"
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
  // Trains until the episode budget, early stopping (train.early_stop_evals) or `stop`;
  // checkpoints on the way and at the end.
  void Run(const std::atomic<bool>* stop, const std::function<void(const Progress&)>& progress);

  // The greedy policy now, on `split` (the trainer's own evaluations use validation).
  EvalMetrics Evaluate(int episodes, EvalSplit split = EvalSplit::kValidation) const;
  // Where to write the snapshot of every evaluation that beats all earlier ones (empty: none).
  void set_best_snapshot_path(std::string path) { best_path_ = std::move(path); }
  // True once the run's validation evaluations have stopped improving (train.early_stop_evals);
  // a resumed run that had stopped early trains no further.
  bool stopped_early() const { return EarlyStopReached(evals_, cfg_.train.early_stop_evals); }
  pb::Snapshot MakeSnapshot() const;
  pb::Checkpoint MakeCheckpoint() const;
  void RestoreCheckpoint(const pb::Checkpoint& ckpt);
  // One decision step of every arena and the learning it triggers (Run's loop body, without
  // the episode-boundary work), e.g. to train on a just-restored state (tests/fuzz).
  void Step();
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
  // The in-process sink: each batch (one step of all arenas) goes into the replay, then one
  // Learn call, then the step's finished episodes join the curve.
  class LearnerSink : public ExperienceSink {
   public:
    explicit LearnerSink(SyncTrainer& t) : t_(t) {}
    Result Send(const ExperienceBatch& batch) override;
    void Episode(const EpisodeReport& e) override { pending_.push_back(e.stats); }

   private:
    SyncTrainer& t_;
    std::vector<EpisodeStats> pending_;
  };

  void AtEpisodeBoundary();
  const VecArena& vec() const { return actor_.arenas(); }

  DdqConfig cfg_;
  CheckpointDir checkpoints_;
  DynaQAgent agent_;
  uint64_t episodes_ = 0, env_steps_ = 0, checkpoint_index_ = 0;
  LiveWeights weights_;
  LearnerSink sink_;
  Actor actor_;
  double wall_seconds_ = 0;  // accumulated over resumed segments
  std::vector<EpisodeRecord> history_;
  std::vector<EvalPoint> evals_;
  std::string best_path_;
  std::optional<Suite> eval_suite_;  // train.eval_suite, read once
};

}  // namespace ddq
