#include "learner/trainer.h"

#include <chrono>
#include <filesystem>
#include <optional>

#include "core/io/nn_snapshot.h"
#include "core/io/snapshot_io.h"
#include "core/sim/suite.h"

namespace ddq {
namespace {

using Clock = std::chrono::steady_clock;
constexpr uint32_t kCheckpointFormat = 1;

}  // namespace

SyncTrainer::SyncTrainer(const DdqConfig& cfg, std::string checkpoint_dir)
    : cfg_(checkpoint_dir.empty() ? cfg : CheckpointableConfig(cfg)),
      checkpoints_(std::move(checkpoint_dir), cfg.train.checkpoint_keep),
      agent_(cfg.arena, cfg.learner, cfg.run.seed),
      weights_(
          agent_.q().q(), [this] { return agent_.q().updates(); },
          [this] {
            return LearnerProgress{episodes_, false};
          }),
      sink_(*this),
      actor_(
          cfg,
          ActorSetup{0, 1, cfg.run.seed, /*batch_steps=*/1, [this](uint64_t) { return Epsilon(); }},
          weights_, sink_, *agent_.rngs()[0]),
      eval_suite_(EvalSuiteOf(cfg_.arena, cfg_.train.eval_suite)) {}

double SyncTrainer::Epsilon() const { return LinearEpsilon(cfg_.learner, uint64_t(episodes_)); }

ExperienceSink::Result SyncTrainer::LearnerSink::Send(const ExperienceBatch& b) {
  RememberBatch(b, &t_.agent_);
  ++t_.env_steps_;
  t_.agent_.LearnAfter(uint64_t(t_.episodes_));  // the same episode count epsilon came from
  for (const EpisodeStats& e : pending_)
    t_.history_.push_back(
        {++t_.episodes_, e.total_reward, e.achieved, e.agent_collisions, e.object_collisions});
  pending_.clear();
  return Result::kSent;
}

void SyncTrainer::Step() { actor_.Step(); }

EvalMetrics SyncTrainer::Evaluate(int episodes, EvalSplit split) const {
  return EvaluateGreedyFor(cfg_.arena, eval_suite_, agent_.q().q(), episodes, split);
}

pb::Snapshot SyncTrainer::MakeSnapshot() const {
  return AgentSnapshot(agent_, cfg_, agent_.q().updates(), env_steps_ * uint64_t(vec().size()),
                       episodes_, evals_.empty() ? nullptr : &evals_.back().metrics);
}

pb::Checkpoint SyncTrainer::MakeCheckpoint() const {
  pb::Checkpoint c;
  c.set_format_version(kCheckpointFormat);
  *c.mutable_snapshot() = MakeSnapshot();
  SaveAgentState(agent_, cfg_.train.checkpoint_replay, &c);
  for (int i = 0; i < vec().size(); ++i) c.add_arena_episodes(vec().episodes_started(i));
  c.set_env_steps(env_steps_);
  c.set_episodes(episodes_);
  SaveCurves(history_, evals_, &c);
  c.set_wall_seconds(wall_seconds_);
  return c;
}

void SyncTrainer::RestoreCheckpoint(const pb::Checkpoint& c) {
  // The run's definition must match; only the budget, cadence and deployment may change.
  CheckCheckpointFits(c, kCheckpointFormat, cfg_);
  if (c.arena_episodes_size() != vec().size())
    throw SnapshotError("checkpoint", "arena state does not match this run");
  RestoreAgentState(c, &agent_);
  std::vector<uint64_t> eps(c.arena_episodes().begin(), c.arena_episodes().end());
  actor_.arenas().RestoreEpisodes(eps);
  env_steps_ = c.env_steps();
  episodes_ = c.episodes();
  RestoreCurves(c, &history_, &evals_);
  wall_seconds_ = c.wall_seconds();
  checkpoint_index_ = episodes_;
}

void SyncTrainer::SaveCheckpoint() { checkpoints_.Save(MakeCheckpoint(), episodes_); }

void CheckResumable(const DdqConfig& cfg, const std::string& checkpoint_dir) {
  pb::Checkpoint c;
  if (CheckpointDir(checkpoint_dir, 1).LoadNewest([](const std::string&) {}, &c))
    CheckCheckpointFits(c, kCheckpointFormat, cfg);
}

bool SyncTrainer::Resume(const std::function<void(const std::string&)>& log) {
  pb::Checkpoint c;
  const auto path =
      checkpoints_.LoadNewest(log, &c, [this](const pb::Checkpoint& k) { RestoreCheckpoint(k); });
  if (!path) return false;
  log("resumed from " + *path + " at episode " + std::to_string(episodes_));
  return true;
}

void SyncTrainer::AtEpisodeBoundary() {
  const TrainDef& t = cfg_.train;
  const bool last = episodes_ >= uint64_t(t.episodes);
  const uint64_t m = uint64_t(vec().size());
  // "Every N episodes" fires when a batch of M episodes crosses a multiple of N.
  auto crossed = [&](int interval) {
    return interval > 0 &&
           (episodes_ / uint64_t(interval)) != ((episodes_ - m) / uint64_t(interval));
  };
  if (crossed(t.eval_interval) || last) {
    evals_.push_back({episodes_, Evaluate(t.eval_episodes), wall_seconds_});
    if (!best_path_.empty() && BestEvalIndex(evals_) == int(evals_.size()) - 1) {
      const auto parent = std::filesystem::path(best_path_).parent_path();
      if (!parent.empty()) std::filesystem::create_directories(parent);
      WriteSnapshot(best_path_, MakeSnapshot());
    }
  }
  if (crossed(t.checkpoint_interval)) SaveCheckpoint();
}

void SyncTrainer::Run(const std::atomic<bool>* stop,
                      const std::function<void(const Progress&)>& progress) {
  const TrainDef& t = cfg_.train;
  auto segment_start = Clock::now();
  const double wall_at_start = wall_seconds_;
  auto last_report = segment_start;
  const uint64_t steps_at_start = env_steps_, episodes_at_start = episodes_;
  while (episodes_ < uint64_t(t.episodes) && !stopped_early()) {
    // A stop request is honoured at the next episode boundary (at most one episode away), so
    // the final checkpoint can be resumed bit for bit.
    if (stop && stop->load() && vec().arena(0).step() == 0) break;
    const uint64_t before = episodes_;
    Step();
    wall_seconds_ =
        wall_at_start + std::chrono::duration<double>(Clock::now() - segment_start).count();
    if (episodes_ == before) continue;
    AtEpisodeBoundary();
    const auto now = Clock::now();
    if (progress &&
        (std::chrono::duration<double>(now - last_report).count() >= t.progress_seconds ||
         episodes_ >= uint64_t(t.episodes) || stopped_early())) {
      last_report = now;
      Progress p;
      p.episode = episodes_;
      p.budget = uint64_t(t.episodes);
      p.env_steps = env_steps_ * uint64_t(vec().size());
      p.epsilon = Epsilon();
      RecentAverages(history_, t.moving_average, &p.mean_reward, &p.achievement_rate);
      const double secs = std::chrono::duration<double>(now - segment_start).count();
      p.steps_per_second =
          double(env_steps_ - steps_at_start) * vec().size() / std::max(secs, 1e-9);
      const double per_episode =
          secs / double(std::max<uint64_t>(1, episodes_ - episodes_at_start));
      p.eta_seconds =
          per_episode * double(uint64_t(t.episodes) - std::min(episodes_, uint64_t(t.episodes)));
      p.learn = agent_.stats();
      progress(p);
    }
  }
  // Final checkpoint, whether the budget was reached or the run was stopped: both happen at an
  // episode boundary.
  SaveCheckpoint();
}

}  // namespace ddq
