#include "learner/trainer.h"

#include <algorithm>
#include <chrono>

#include "core/io/snapshot_io.h"

namespace ddq {

using Clock = std::chrono::steady_clock;

SyncTrainer::SyncTrainer(const DdqConfig& cfg, std::string checkpoint_dir, SnapshotFiles files)
    : learner_(cfg, !checkpoint_dir.empty(), std::move(files)),
      checkpoints_(std::move(checkpoint_dir), cfg.train.checkpoint_keep),
      weights_(
          learner_.weights(), [this] { return learner_.version(); },
          [this] {
            return LearnerProgress{learner_.episodes(), false};
          }),
      sink_(*this),
      actor_(
          cfg,
          ActorSetup{0, 1, cfg.run.seed, /*batch_steps=*/1, [this](uint64_t) { return Epsilon(); }},
          weights_, sink_, *learner_.agent().rngs()[0]) {}

ExperienceSink::Result SyncTrainer::LearnerSink::Send(const ExperienceBatch& b) {
  t_.learner_.Ingest(b);
  ++t_.env_steps_;
  t_.learner_.Learn();  // at the same episode count epsilon came from
  for (const EpisodeStats& e : pending_) t_.learner_.TakeEpisode(e);
  pending_.clear();
  return Result::kSent;
}

void SyncTrainer::Step() { actor_.Step(); }

pb::Snapshot SyncTrainer::MakeSnapshot() const {
  const auto& evals = learner_.evals();
  return learner_.MakeSnapshot(evals.empty() ? nullptr : &evals.back().metrics);
}

pb::Checkpoint SyncTrainer::MakeCheckpoint() const {
  pb::Checkpoint c;
  learner_.SaveTo(&c);
  for (int i = 0; i < vec().size(); ++i) c.add_arena_episodes(vec().episodes_started(i));
  c.set_env_steps(env_steps_);
  return c;
}

void SyncTrainer::RestoreCheckpoint(const pb::Checkpoint& c) {
  if (c.arena_episodes_size() != vec().size())
    throw SnapshotError("checkpoint", "arena state does not match this run");
  learner_.RestoreFrom(c);
  std::vector<uint64_t> eps(c.arena_episodes().begin(), c.arena_episodes().end());
  actor_.arenas().RestoreEpisodes(eps);
  env_steps_ = c.env_steps();
  // A checkpoint written before the learner counted transitions: every step of every arena
  // brings one per robot.
  if (learner_.transitions() == 0)
    learner_.set_transitions(env_steps_ * uint64_t(vec().size()) * kNumRobots);
}

void SyncTrainer::SaveCheckpoint() { checkpoints_.Save(MakeCheckpoint(), episodes()); }

void CheckResumable(const DdqConfig& cfg, const std::string& checkpoint_dir) {
  pb::Checkpoint c;
  if (CheckpointDir(checkpoint_dir, 1).LoadNewest([](const std::string&) {}, &c))
    CheckCheckpointFits(c, Learner::kCheckpointFormat, cfg);
}

bool SyncTrainer::Resume(const std::function<void(const std::string&)>& log) {
  pb::Checkpoint c;
  const auto path =
      checkpoints_.LoadNewest(log, &c, [this](const pb::Checkpoint& k) { RestoreCheckpoint(k); });
  if (!path) return false;
  log("resumed from " + *path + " at episode " + std::to_string(episodes()));
  return true;
}

void SyncTrainer::AtEpisodeBoundary(uint64_t before) {
  if (learner_.EvalDue()) learner_.Evaluate();
  // "Every N episodes" fires when a step's episodes cross a multiple of N.
  const uint64_t every = uint64_t(std::max(0, learner_.config().train.checkpoint_interval));
  if (every > 0 && episodes() / every != before / every) SaveCheckpoint();
}

void SyncTrainer::Run(const std::atomic<bool>* stop,
                      const std::function<void(const Progress&)>& progress) {
  const TrainDef& t = learner_.config().train;
  learner_.RestartClock();
  auto segment_start = Clock::now();
  auto last_report = segment_start;
  const uint64_t steps_at_start = env_steps_, episodes_at_start = episodes();
  const uint64_t budget = uint64_t(t.episodes);
  while (!learner_.done()) {
    // A stop request is honoured at the next episode boundary (at most one episode away), so
    // the final checkpoint can be resumed bit for bit.
    if (stop && stop->load() && vec().arena(0).step() == 0) break;
    const uint64_t before = episodes();
    Step();
    if (episodes() == before) continue;
    AtEpisodeBoundary(before);
    const auto now = Clock::now();
    if (progress &&
        (std::chrono::duration<double>(now - last_report).count() >= t.progress_seconds ||
         learner_.done())) {
      last_report = now;
      Progress p;
      p.episode = episodes();
      p.budget = budget;
      p.env_steps = env_steps_ * uint64_t(vec().size());
      p.epsilon = Epsilon();
      RecentAverages(history(), t.moving_average, &p.mean_reward, &p.achievement_rate);
      const double secs = std::chrono::duration<double>(now - segment_start).count();
      p.steps_per_second =
          double(env_steps_ - steps_at_start) * vec().size() / std::max(secs, 1e-9);
      const double per_episode =
          secs / double(std::max<uint64_t>(1, episodes() - episodes_at_start));
      p.eta_seconds = per_episode * double(budget - std::min(episodes(), budget));
      p.learn = learner_.agent().stats();
      progress(p);
    }
  }
  // Final checkpoint, whether the budget was reached or the run was stopped: both happen at an
  // episode boundary.
  SaveCheckpoint();
}

}  // namespace ddq
