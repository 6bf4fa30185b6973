#include "learner/learner.h"

#include <fmt/format.h>

#include <algorithm>
#include <filesystem>

#include "core/io/snapshot_io.h"
#include "core/sim/greedy_controller.h"
#include "learner/agent_state.h"

namespace ddq {
namespace {

uint64_t WallMillis() {
  return uint64_t(std::chrono::duration_cast<std::chrono::milliseconds>(
                      std::chrono::system_clock::now().time_since_epoch())
                      .count());
}

void WriteCreatingParent(const std::string& path, const pb::Snapshot& s) {
  const auto parent = std::filesystem::path(path).parent_path();
  std::error_code ec;
  if (!parent.empty()) std::filesystem::create_directories(parent, ec);
  if (ec) throw SnapshotError(parent.string(), "cannot make the folder: " + ec.message());
  WriteSnapshot(path, s);
}

// The first multiple of `interval` above `episodes` (0: no cadence).
uint64_t NextMultiple(uint64_t episodes, int interval) {
  return interval > 0 ? (episodes / uint64_t(interval) + 1) * uint64_t(interval) : 0;
}

}  // namespace

Learner::Learner(const DdqConfig& cfg, bool checkpoints, SnapshotFiles files)
    : cfg_(checkpoints ? CheckpointableConfig(cfg) : cfg),
      files_(std::move(files)),
      agent_(cfg_.arena, cfg_.learner, cfg_.run.seed),
      eval_suite_(EvalSuiteOf(cfg_.arena, cfg_.train.eval_suite)),
      next_eval_(NextMultiple(0, cfg_.train.eval_interval)) {}

void Learner::Ingest(const ExperienceBatch& batch) {
  RememberBatch(batch, &agent_);
  transitions_ += batch.count();
}

bool Learner::TakeEpisode(const EpisodeStats& e) {
  if (done()) return false;
  history_.push_back(
      {++episodes_, e.total_reward, e.achieved, e.agent_collisions, e.object_collisions});
  return true;
}

bool Learner::EvalDue() const {
  if (next_eval_ > 0 && episodes_ >= next_eval_) return true;
  return budget_reached() && !stopped_early() &&
         (evals_.empty() || evals_.back().episode != episodes_);
}

EvalMetrics Learner::Measure(int episodes, EvalSplit split) const {
  return EvaluateGreedyFor(cfg_.arena, eval_suite_, weights(), episodes, split);
}

const EvalPoint& Learner::Evaluate(std::vector<std::string>* written) {
  evals_.push_back({episodes_, Measure(cfg_.train.eval_episodes), wall_seconds()});
  next_eval_ = NextMultiple(episodes_, cfg_.train.eval_interval);
  const EvalPoint& p = evals_.back();
  if (files_.every_point.empty() && files_.best.empty()) return p;
  const pb::Snapshot snap = MakeSnapshot(&p.metrics);
  if (!files_.every_point.empty()) {
    const std::string path = fmt::format("{}/episode-{:09d}.ddq", files_.every_point, p.episode);
    WriteCreatingParent(path, snap);
    if (written) written->push_back(path);
  }
  if (!files_.best.empty() && BestEvalIndex(evals_) == int(evals_.size()) - 1) {
    WriteCreatingParent(files_.best, snap);
    if (written) written->push_back(files_.best);
  }
  return p;
}

uint64_t Learner::NextVersion() {
  version_ = std::max(version_ + 1, WallMillis() << 20);
  return version_;
}

pb::Snapshot Learner::MakeSnapshot(const EvalMetrics* eval) const {
  pb::Snapshot s =
      AgentSnapshot(agent_, cfg_, version(), transitions_ / kNumRobots, episodes_, eval);
  if (!run_id_.empty()) s.set_run_id(run_id_);
  return s;
}

void Learner::SaveTo(pb::Checkpoint* c) const {
  c->set_format_version(kCheckpointFormat);
  *c->mutable_snapshot() = MakeSnapshot(evals_.empty() ? nullptr : &evals_.back().metrics);
  SaveAgentState(agent_, cfg_.train.checkpoint_replay, c);
  c->set_episodes(episodes_);
  SaveCurves(history_, evals_, c);
  c->set_wall_seconds(wall_seconds());
  c->set_transitions_inserted(transitions_);
  c->set_policy_version(version_);
}

void Learner::RestoreFrom(const pb::Checkpoint& c) {
  // The run's definition must match; only the budget, cadence and deployment may change.
  CheckCheckpointFits(c, kCheckpointFormat, cfg_);
  RestoreAgentState(c, &agent_);
  RestoreCurves(c, &history_, &evals_);
  episodes_ = c.episodes();
  transitions_ = c.transitions_inserted();
  version_ = c.policy_version();
  wall_before_ = c.wall_seconds();
  RestartClock();
  if (!c.snapshot().run_id().empty()) run_id_ = c.snapshot().run_id();
  // The cadence carries on from the restored count.
  next_eval_ = NextMultiple(episodes_, cfg_.train.eval_interval);
}

double Learner::wall_seconds() const {
  return wall_before_ +
         std::chrono::duration<double>(std::chrono::steady_clock::now() - segment_start_).count();
}

}  // namespace ddq
