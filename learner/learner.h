// The learner role (docs/ARCHITECTURE.md): what every driver of learning is made of. It takes
// experience in (Ingest), takes the actors' finished episodes (TakeEpisode), learns (Learn), says
// when the run's schedule wants an evaluation (EvalDue) and when the run is over (done), evaluates
// and writes the snapshot files an evaluation leaves, and composes and restores the part of a
// checkpoint that every driver shares. No transport and no clock of its own beyond the run's
// wall time: the synchronous trainer (trainer.h) feeds it from its acting loop in process, the
// service learner (service/service.h) from DDS.
//
// Each of these facts is written here once:
//   - episode counting: an episode is counted until the budget is reached or the run has stopped
//     early, never after, so the run's last episode is the one it stopped at;
//   - the eval cadence: an evaluation is due when the count crosses a multiple of
//     train.eval_interval, and at the budget when the last one was not at that episode;
//   - checkpoint composition: one format, the agent's state, the curve, the eval points, the
//     episode count, the transitions taken in, the published version and the wall time;
//   - snapshots: every evaluation's snapshot is made once and written to the files asked for.
#pragma once

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "checkpoint.pb.h"
#include "core/config/run_config.h"
#include "core/roles/experience.h"
#include "core/sim/evaluate.h"
#include "core/sim/suite.h"
#include "learner/dyna_q.h"

namespace ddq {

// Where an evaluation's snapshot goes. Both empty: nowhere.
struct SnapshotFiles {
  std::string best;         // rewritten whenever an evaluation beats every earlier one
  std::string every_point;  // a folder: <folder>/episode-<N, 9 digits>.ddq for each evaluation
};

class Learner {
 public:
  // The checkpoint format both drivers write (the synchronous trainer's also holds the arenas'
  // episode counters, the service's the learn calls).
  static constexpr uint32_t kCheckpointFormat = 1;

  // Refuses (ConfigError) a config whose checkpoints could not be written (CheckpointableConfig)
  // when `checkpoints` is set, before anything is allocated.
  Learner(const DdqConfig& cfg, bool checkpoints, SnapshotFiles files = {});

  // --- experience in ---
  // Every transition of an actor's batch into the replay, in order.
  void Ingest(const ExperienceBatch& batch);
  // An actor's finished episode: counted and added to the curve, unless the run is done (the
  // budget reached, or stopped early). Returns whether it was counted.
  bool TakeEpisode(const EpisodeStats& episode);

  // --- learning ---
  // One Learn call, at the schedules' point of the episodes counted so far.
  void Learn() { agent_.LearnAfter(episodes_); }
  double epsilon() const { return LinearEpsilon(cfg_.learner, episodes_); }

  // --- the run's schedule ---
  bool EvalDue() const;
  bool budget_reached() const { return episodes_ >= uint64_t(cfg_.train.episodes); }
  // The validation evaluations have stopped improving (train.early_stop_evals).
  bool stopped_early() const { return EarlyStopReached(evals_, cfg_.train.early_stop_evals); }
  bool done() const { return budget_reached() || stopped_early(); }

  // Evaluates the greedy policy now (train.eval_episodes on the validation layouts), records the
  // point, and writes its snapshot to the SnapshotFiles. `written` (when set) receives the paths
  // written, the every-point file first.
  const EvalPoint& Evaluate(std::vector<std::string>* written = nullptr);
  // The metrics alone: nothing recorded, nothing written.
  EvalMetrics Measure(int episodes, EvalSplit split = EvalSplit::kValidation) const;

  // --- weights out ---
  const nn::Mlp& weights() const { return agent_.q().q(); }
  // The version of the weights last published (NextVersion), or, for a learner that never
  // publishes, its Q updates.
  uint64_t version() const { return version_ ? version_ : agent_.q().updates(); }
  // A version for weights about to be published: above every earlier one, and above the wall
  // clock's milliseconds << 20, so that a restarted learner's versions stay above the ones its
  // actors hold even when its checkpoint is older than they are.
  uint64_t NextVersion();

  // --- state ---
  // The policy (and world model) now, with the config, counters, run id and `eval`.
  pb::Snapshot MakeSnapshot(const EvalMetrics* eval) const;
  // The shared part of a checkpoint (the driver adds its own fields).
  void SaveTo(pb::Checkpoint* c) const;
  // Inverse of SaveTo. Throws ConfigError or SnapshotError (naming the difference) when the
  // checkpoint is of another format or another run, or does not fit the agent.
  void RestoreFrom(const pb::Checkpoint& c);

  // The run's wall time: what restored checkpoints had, plus this process's since construction
  // (or the last RestartClock).
  double wall_seconds() const;
  void RestartClock() { segment_start_ = std::chrono::steady_clock::now(); }

  const DdqConfig& config() const { return cfg_; }
  DynaQAgent& agent() { return agent_; }
  const DynaQAgent& agent() const { return agent_; }
  const std::vector<EpisodeRecord>& history() const { return history_; }
  const std::vector<EvalPoint>& evals() const { return evals_; }
  uint64_t episodes() const { return episodes_; }
  // A learner group's member other than 0 counts no episodes of its own: it follows member 0's
  // count, for the schedules (the learning rate, epsilon) that every member must share.
  void FollowEpisodes(uint64_t n) { episodes_ = n; }
  uint64_t transitions() const { return transitions_; }
  void set_transitions(uint64_t n) { transitions_ = n; }
  const std::string& run_id() const { return run_id_; }
  void set_run_id(std::string id) { run_id_ = std::move(id); }

 private:
  DdqConfig cfg_;
  SnapshotFiles files_;
  DynaQAgent agent_;
  std::optional<Suite> eval_suite_;  // train.eval_suite, read once
  uint64_t episodes_ = 0, transitions_ = 0, version_ = 0;
  // The episode count at which the next evaluation falls due (0: train.eval_interval is 0).
  uint64_t next_eval_ = 0;
  std::vector<EpisodeRecord> history_;
  std::vector<EvalPoint> evals_;
  std::string run_id_;
  double wall_before_ = 0;
  std::chrono::steady_clock::time_point segment_start_ = std::chrono::steady_clock::now();
};

}  // namespace ddq
