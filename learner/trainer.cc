#include "learner/trainer.h"

#include <chrono>
#include <filesystem>

#include "core/nn_snapshot.h"
#include "core/snapshot_io.h"

namespace ddq {
namespace {

using Clock = std::chrono::steady_clock;
constexpr uint32_t kCheckpointFormat = 1;

void SaveNet(const nn::Mlp& net, const Adam* opt, pb::NetState* out) {
  for (float v : net.FlattenParams()) out->add_params(v);
  if (opt)
    for (float v : opt->ExportState()) out->add_adam(v);
}

void LoadNet(const pb::NetState& in, nn::Mlp* net, Adam* opt, const char* what) {
  if (in.params_size() != net->NumParams())
    throw SnapshotError("checkpoint",
                        std::string(what) + " has " + std::to_string(in.params_size()) +
                            " parameters, expected " + std::to_string(net->NumParams()));
  net->UnflattenParams(std::span<const float>(in.params().data(), in.params_size()));
  if (opt) opt->ImportState(std::vector<float>(in.adam().begin(), in.adam().end()));
}

StaticRectSet RectsOf(const Arena& a) { return StaticRects(a.layout()); }

void ToProto(const EvalMetrics& e, pb::EvalMetrics* out) {
  out->set_episodes(e.episodes);
  out->set_achievement_rate(e.achievement_rate);
  out->set_agent_collisions(e.agent_collisions);
  out->set_object_collisions(e.object_collisions);
  out->set_mean_reward(e.mean_reward);
}

EvalMetrics FromProto(const pb::EvalMetrics& p) {
  EvalMetrics e;
  e.episodes = int(p.episodes());
  e.achievement_rate = p.achievement_rate();
  e.agent_collisions = p.agent_collisions();
  e.object_collisions = p.object_collisions();
  e.mean_reward = p.mean_reward();
  return e;
}

}  // namespace

SyncTrainer::SyncTrainer(const DdqConfig& cfg, std::string checkpoint_dir)
    : cfg_(cfg),
      checkpoint_dir_(std::move(checkpoint_dir)),
      vec_(cfg.arena, cfg.run.arenas, cfg.run.seed, cfg.run.threads),
      agent_(cfg.arena, cfg.learner, cfg.run.seed),
      actions_(size_t(cfg.run.arenas) * kNumRobots) {}

double SyncTrainer::Epsilon() const {
  const LearnerDef& l = cfg_.learner;
  const double frac = std::min(1.0, double(episodes_) / l.epsilon_decay_episodes);
  return l.epsilon_start + (l.epsilon_end - l.epsilon_start) * frac;
}

void SyncTrainer::Step() {
  const int m = vec_.size();
  const double eps = Epsilon();
  // Rectangles of the episodes being played, before any reset.
  std::vector<StaticRectSet> rects(m);
  for (int i = 0; i < m; ++i) rects[i] = RectsOf(vec_.arena(i));
  const std::vector<float> obs = vec_.observations();
  agent_.Act(obs.data(), m * kNumRobots, eps, actions_.data());
  vec_.Step(actions_.data(), &out_);
  ++env_steps_;
  for (int i = 0; i < m; ++i)
    for (int r = 0; r < kNumRobots; ++r) {
      const size_t k = size_t(i) * kNumRobots + r;
      // Episodes end by the time limit, not in a terminal state: always bootstrap.
      agent_.Remember(&obs[k * kObsDim], actions_[k], out_.reward[k], &out_.next_obs[k * kObsDim],
                      false, rects[i]);
    }
  agent_.Learn(eps);
  for (const EpisodeStats& e : out_.finished)
    history_.push_back(
        {++episodes_, e.total_reward, e.achieved, e.agent_collisions, e.object_collisions});
}

EvalMetrics SyncTrainer::Evaluate(int episodes) const {
  GreedyController greedy(agent_.q());
  return ddq::Evaluate(cfg_.arena, greedy, episodes);
}

pb::Snapshot SyncTrainer::MakeSnapshot() const {
  pb::Snapshot s;
  s.set_format_version(1);
  s.set_version(agent_.q().updates());
  s.set_updates(agent_.q().updates());
  s.set_env_steps(env_steps_ * uint64_t(vec_.size()));
  s.set_episodes(episodes_);
  s.set_config_yaml(ConfigToYaml(cfg_));
  s.set_algorithm(cfg_.learner.algorithm);
  MlpToTensors(agent_.q().q(), "q", s.mutable_q_network());
  if (const WorldModel* m = agent_.model()) {
    MlpToTensors(m->transition(), "transition", s.mutable_transition_network());
    MlpToTensors(m->reward(), "reward", s.mutable_reward_network());
  }
  if (!evals_.empty()) ToProto(evals_.back().metrics, s.mutable_eval());
  return s;
}

pb::Checkpoint SyncTrainer::MakeCheckpoint() const {
  const DynaQAgent& a = agent_;
  pb::Checkpoint c;
  c.set_format_version(kCheckpointFormat);
  *c.mutable_snapshot() = MakeSnapshot();
  SaveNet(a.q().q(), &a.q().optimizer(), c.mutable_q());
  SaveNet(a.q().target(), nullptr, c.mutable_q_target());
  if (const WorldModel* m = a.model()) {
    SaveNet(m->transition(), &m->transition_optimizer(), c.mutable_transition());
    SaveNet(m->reward(), &m->reward_optimizer(), c.mutable_reward());
    c.set_model_updates(m->updates());
  }
  for (const Rng* rng : a.rngs())
    for (int k = 0; k < 4; ++k) c.add_rng_state(rng->state()[k]);
  for (int i = 0; i < vec_.size(); ++i) c.add_arena_episodes(vec_.episodes_started(i));
  if (cfg_.train.checkpoint_replay) c.set_replay(a.replay().Serialize());
  c.set_q_updates(a.q().updates());
  c.set_planning_updates(a.planning_updates());
  c.set_env_steps(env_steps_);
  c.set_episodes(episodes_);
  for (const EpisodeRecord& h : history_) {
    pb::EpisodeRecord* r = c.add_history();
    r->set_episode(h.episode);
    r->set_total_reward(h.total_reward);
    r->set_achieved(h.achieved);
    r->set_agent_collisions(h.agent_collisions);
    r->set_object_collisions(h.object_collisions);
  }
  for (const EvalPoint& e : evals_) {
    pb::EvalPoint* p = c.add_evals();
    p->set_episode(e.episode);
    p->set_wall_seconds(e.wall_seconds);
    ToProto(e.metrics, p->mutable_metrics());
  }
  c.set_wall_seconds(wall_seconds_);
  return c;
}

void SyncTrainer::RestoreCheckpoint(const pb::Checkpoint& c) {
  if (c.format_version() != kCheckpointFormat)
    throw SnapshotError("checkpoint", "format " + std::to_string(c.format_version()) + " is not " +
                                          std::to_string(kCheckpointFormat));
  // The run's definition must match; only the budget and cadence may change on resume.
  DdqConfig saved = LoadConfigText(c.snapshot().config_yaml(), "checkpoint config");
  saved.train = cfg_.train;
  if (ConfigToYaml(saved) != ConfigToYaml(cfg_))
    throw ConfigError(
        "checkpoint was written with a different config (other than the train "
        "section); resume with the config it was trained with");
  if (c.arena_episodes_size() != vec_.size() || c.rng_state_size() != 16)
    throw SnapshotError("checkpoint", "arena or RNG state does not match this run");
  DynaQAgent& a = agent_;
  LoadNet(c.q(), &a.q().q(), &a.q().optimizer(), "q");
  LoadNet(c.q_target(), &a.q().target(), nullptr, "q_target");
  if (WorldModel* m = a.model()) {
    LoadNet(c.transition(), &m->transition(), &m->transition_optimizer(), "transition");
    LoadNet(c.reward(), &m->reward(), &m->reward_optimizer(), "reward");
    m->set_updates(c.model_updates());
  }
  auto rngs = a.rngs();
  for (int s = 0; s < 4; ++s) {
    uint64_t st[4];
    for (int k = 0; k < 4; ++k) st[k] = c.rng_state(4 * s + k);
    rngs[s]->set_state(st);
  }
  if (c.replay().empty())
    throw SnapshotError("checkpoint", "holds no replay buffer (train.checkpoint_replay was off)");
  a.replay().Restore(c.replay());
  a.q().set_updates(c.q_updates());
  a.set_planning_updates(c.planning_updates());
  std::vector<uint64_t> eps(c.arena_episodes().begin(), c.arena_episodes().end());
  vec_.RestoreEpisodes(eps);
  env_steps_ = c.env_steps();
  episodes_ = c.episodes();
  history_.clear();
  for (const auto& r : c.history())
    history_.push_back({r.episode(), r.total_reward(), r.achieved(), int(r.agent_collisions()),
                        int(r.object_collisions())});
  evals_.clear();
  for (const auto& p : c.evals()) {
    evals_.push_back({p.episode(), FromProto(p.metrics()), p.wall_seconds()});
  }
  wall_seconds_ = c.wall_seconds();
  checkpoint_index_ = episodes_;
}

void SyncTrainer::SaveCheckpoint() {
  if (checkpoint_dir_.empty()) return;
  std::filesystem::create_directories(checkpoint_dir_);
  WriteEnvelope(CheckpointPath(checkpoint_dir_, episodes_), "checkpoint",
                MakeCheckpoint().SerializeAsString());
  PruneCheckpoints(checkpoint_dir_, cfg_.train.checkpoint_keep);
}

bool SyncTrainer::Resume(const std::function<void(const std::string&)>& log) {
  if (checkpoint_dir_.empty() || !std::filesystem::exists(checkpoint_dir_)) return false;
  auto loaded = LoadLatestGoodCheckpoint(checkpoint_dir_, "checkpoint");
  if (!loaded) return false;
  for (const std::string& s : loaded->skipped) log("skipped bad checkpoint " + s);
  pb::Checkpoint c;
  if (!c.ParseFromString(loaded->payload))
    throw SnapshotError(loaded->path, "checkpoint payload does not parse");
  RestoreCheckpoint(c);
  log("resumed from " + loaded->path + " at episode " + std::to_string(episodes_));
  return true;
}

void SyncTrainer::AtEpisodeBoundary() {
  const TrainDef& t = cfg_.train;
  const bool last = episodes_ >= uint64_t(t.episodes);
  const uint64_t m = uint64_t(vec_.size());
  // "Every N episodes" fires when a batch of M episodes crosses a multiple of N.
  auto crossed = [&](int interval) {
    return interval > 0 &&
           (episodes_ / uint64_t(interval)) != ((episodes_ - m) / uint64_t(interval));
  };
  if (crossed(t.eval_interval) || last)
    evals_.push_back({episodes_, Evaluate(t.eval_episodes), wall_seconds_});
  if (crossed(t.checkpoint_interval)) SaveCheckpoint();
}

void SyncTrainer::Run(const std::atomic<bool>* stop,
                      const std::function<void(const Progress&)>& progress) {
  const TrainDef& t = cfg_.train;
  auto segment_start = Clock::now();
  const double wall_at_start = wall_seconds_;
  auto last_report = segment_start;
  const uint64_t steps_at_start = env_steps_, episodes_at_start = episodes_;
  while (episodes_ < uint64_t(t.episodes)) {
    // A stop request is honoured at the next episode boundary (at most one episode away), so
    // the final checkpoint can be resumed bit for bit.
    if (stop && stop->load() && vec_.arena(0).step() == 0) break;
    const uint64_t before = episodes_;
    Step();
    wall_seconds_ =
        wall_at_start + std::chrono::duration<double>(Clock::now() - segment_start).count();
    if (episodes_ == before) continue;
    AtEpisodeBoundary();
    const auto now = Clock::now();
    if (progress &&
        (std::chrono::duration<double>(now - last_report).count() >= t.progress_seconds ||
         episodes_ >= uint64_t(t.episodes))) {
      last_report = now;
      Progress p;
      p.episode = episodes_;
      p.budget = uint64_t(t.episodes);
      p.env_steps = env_steps_ * uint64_t(vec_.size());
      p.epsilon = Epsilon();
      const size_t w = std::min(history_.size(), size_t(t.moving_average));
      for (size_t k = history_.size() - w; k < history_.size(); ++k) {
        p.mean_reward += history_[k].total_reward / double(w);
        p.achievement_rate += (history_[k].achieved ? 1.0 : 0.0) / double(w);
      }
      const double secs = std::chrono::duration<double>(now - segment_start).count();
      p.steps_per_second = double(env_steps_ - steps_at_start) * vec_.size() / std::max(secs, 1e-9);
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

LoadedPolicy LoadPolicy(const std::string& path) {
  LoadedPolicy p;
  p.snapshot = ReadSnapshot(path);
  p.config = LoadConfigText(p.snapshot.config_yaml(), path + " (embedded config)");
  Rng unused(0);
  p.q = std::make_unique<QLearner>(p.config.learner, p.config.arena.NumActions(), unused);
  p.q->q() = MlpFromTensors(p.snapshot.q_network(),
                            QNetworkSizes(p.config.learner, p.config.arena.NumActions()), "q",
                            path + " q_network");
  return p;
}

}  // namespace ddq
