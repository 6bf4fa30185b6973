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
#include "learner/learner.h"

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
  // `checkpoint_dir` empty = no checkpoints. Each evaluation's snapshot goes to `files` (the
  // study keeps best.ddq only).
  SyncTrainer(const DdqConfig& cfg, std::string checkpoint_dir, SnapshotFiles files = {});

  // Loads the newest good checkpoint of checkpoint_dir (falling back past bad ones, which
  // `log` hears about). Returns false when there is none. Throws on a config mismatch.
  bool Resume(const std::function<void(const std::string&)>& log);
  // Trains until the episode budget, early stopping (train.early_stop_evals) or `stop`;
  // checkpoints on the way and at the end.
  void Run(const std::atomic<bool>* stop, const std::function<void(const Progress&)>& progress);

  // The greedy policy now, on `split` (the trainer's own evaluations use validation).
  EvalMetrics Evaluate(int episodes, EvalSplit split = EvalSplit::kValidation) const {
    return learner_.Measure(episodes, split);
  }
  // True once the run's validation evaluations have stopped improving (train.early_stop_evals);
  // a resumed run that had stopped early trains no further.
  bool stopped_early() const { return learner_.stopped_early(); }
  pb::Snapshot MakeSnapshot() const;
  pb::Checkpoint MakeCheckpoint() const;
  void RestoreCheckpoint(const pb::Checkpoint& ckpt);
  // One decision step of every arena and the learning it triggers (Run's loop body, without
  // the episode-boundary work), e.g. to train on a just-restored state (tests/fuzz).
  void Step();
  void SaveCheckpoint();

  const DdqConfig& config() const { return learner_.config(); }
  DynaQAgent& agent() { return learner_.agent(); }
  const std::vector<EpisodeRecord>& history() const { return learner_.history(); }
  const std::vector<EvalPoint>& evals() const { return learner_.evals(); }
  uint64_t episodes() const { return learner_.episodes(); }
  // Decision steps of all arenas (one per Learn call).
  uint64_t env_steps() const { return env_steps_; }
  double wall_seconds() const { return learner_.wall_seconds(); }
  double Epsilon() const { return learner_.epsilon(); }

 private:
  // The in-process sink: each batch (one step of all arenas) goes to the learner, then one
  // Learn call, then the step's finished episodes are counted.
  class LearnerSink : public ExperienceSink {
   public:
    explicit LearnerSink(SyncTrainer& t) : t_(t) {}
    Result Send(const ExperienceBatch& batch) override;
    void Episode(const EpisodeReport& e) override { pending_.push_back(e.stats); }

   private:
    SyncTrainer& t_;
    std::vector<EpisodeStats> pending_;
  };

  // After a step whose arenas finished episodes (`before`: the count before it).
  void AtEpisodeBoundary(uint64_t before);
  const VecArena& vec() const { return actor_.arenas(); }

  Learner learner_;
  CheckpointDir checkpoints_;
  uint64_t env_steps_ = 0;
  LiveWeights weights_;
  LearnerSink sink_;
  Actor actor_;
};

}  // namespace ddq
