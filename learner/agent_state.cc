#include "learner/agent_state.h"

#include <fmt/format.h>

#include <chrono>
#include <stdexcept>

#include "core/io/nn_snapshot.h"
#include "core/io/snapshot_io.h"
#include "core/version/version.h"

namespace ddq {
namespace {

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

}  // namespace

const DdqConfig& CheckpointableConfig(const DdqConfig& cfg) {
  if (!cfg.train.checkpoint_replay) return cfg;
  // What the networks, curves and counters may take beside the replay.
  constexpr uint64_t kRest = 256ull << 20;
  constexpr uint64_t kLimit = (1ull << 31) - 1;
  const uint64_t replay = ReplayBuffer::SerializedBytes(cfg.learner.replay_capacity);
  if (replay + kRest <= kLimit) return cfg;
  const uint64_t per_slot = ReplayBuffer::SerializedBytes(2) - ReplayBuffer::SerializedBytes(1);
  const uint64_t most = (kLimit - kRest - ReplayBuffer::SerializedBytes(0)) / per_slot;
  throw ConfigError(fmt::format(
      "learner.replay_capacity {} makes a checkpoint of {:.2f} GiB, over protobuf's 2 GiB limit: "
      "use at most {}, or set train.checkpoint_replay=false (then a run cannot resume)",
      cfg.learner.replay_capacity, double(replay) / double(1ull << 30), most));
}

void SaveAgentState(const DynaQAgent& a, bool with_replay, pb::Checkpoint* c) {
  SaveNet(a.q().q(), &a.q().optimizer(), c->mutable_q());
  SaveNet(a.q().target(), nullptr, c->mutable_q_target());
  if (const WorldModel* m = a.model()) {
    SaveNet(m->transition(), &m->transition_optimizer(), c->mutable_transition());
    SaveNet(m->reward(), &m->reward_optimizer(), c->mutable_reward());
    c->set_model_updates(m->updates());
  }
  for (const Rng* rng : a.rngs())
    for (int k = 0; k < 4; ++k) c->add_rng_state(rng->state()[k]);
  if (with_replay) c->set_replay(a.replay().Serialize());
  c->set_q_updates(a.q().updates());
  c->set_planning_updates(a.planning_updates());
}

namespace {

void RestoreAgentStateUnwrapped(const pb::Checkpoint& c, DynaQAgent* a) {
  if (c.rng_state_size() != 16)
    throw SnapshotError("checkpoint", "RNG state does not match this run");
  LoadNet(c.q(), &a->q().q(), &a->q().optimizer(), "q");
  LoadNet(c.q_target(), &a->q().target(), nullptr, "q_target");
  if (WorldModel* m = a->model()) {
    LoadNet(c.transition(), &m->transition(), &m->transition_optimizer(), "transition");
    LoadNet(c.reward(), &m->reward(), &m->reward_optimizer(), "reward");
    m->set_updates(c.model_updates());
  }
  auto rngs = a->rngs();
  for (int s = 0; s < 4; ++s) {
    uint64_t st[4];
    for (int k = 0; k < 4; ++k) st[k] = c.rng_state(4 * s + k);
    rngs[s]->set_state(st);
  }
  if (c.replay().empty())
    throw SnapshotError("checkpoint", "holds no replay buffer (train.checkpoint_replay was off)");
  a->replay().Restore(c.replay());
  if (const std::string why = a->replay().Check(a->q().q().out_dim()); !why.empty())
    throw SnapshotError("checkpoint", why);
  a->q().set_updates(c.q_updates());
  a->set_planning_updates(c.planning_updates());
}

}  // namespace

void RestoreAgentState(const pb::Checkpoint& c, DynaQAgent* a) {
  // The pieces' own refusals (Adam::ImportState, ReplayBuffer::Restore, the networks' loads)
  // are std::runtime_error or std::logic_error; callers catch SnapshotError (found by tests/fuzz's
  // checkpoint target: a corrupt Adam step count escaped the resume as a plain runtime_error).
  try {
    RestoreAgentStateUnwrapped(c, a);
  } catch (const SnapshotError&) {
    throw;
  } catch (const std::runtime_error& e) {
    throw SnapshotError("checkpoint", e.what());
  } catch (const std::logic_error& e) {
    throw SnapshotError("checkpoint", e.what());
  }
}

void SaveCurves(const std::vector<EpisodeRecord>& history, const std::vector<EvalPoint>& evals,
                pb::Checkpoint* c) {
  for (const EpisodeRecord& h : history) {
    pb::EpisodeRecord* r = c->add_history();
    r->set_episode(h.episode);
    r->set_total_reward(h.total_reward);
    r->set_achieved(h.achieved);
    r->set_agent_collisions(uint32_t(h.agent_collisions));
    r->set_object_collisions(uint32_t(h.object_collisions));
  }
  for (const EvalPoint& e : evals) {
    pb::EvalPoint* p = c->add_evals();
    p->set_episode(e.episode);
    p->set_wall_seconds(e.wall_seconds);
    EvalToProto(e.metrics, p->mutable_metrics());
  }
}

void RestoreCurves(const pb::Checkpoint& c, std::vector<EpisodeRecord>* history,
                   std::vector<EvalPoint>* evals) {
  history->clear();
  for (const auto& r : c.history())
    history->push_back({r.episode(), r.total_reward(), r.achieved(), int(r.agent_collisions()),
                        int(r.object_collisions())});
  evals->clear();
  for (const auto& p : c.evals())
    evals->push_back({p.episode(), EvalFromProto(p.metrics()), p.wall_seconds()});
}

pb::Snapshot AgentSnapshot(const DynaQAgent& a, const DdqConfig& cfg, uint64_t version,
                           uint64_t env_steps, uint64_t episodes, const EvalMetrics* eval) {
  pb::Snapshot s;
  s.set_format_version(1);
  s.set_version(version);
  s.set_updates(a.q().updates());
  s.set_env_steps(env_steps);
  s.set_episodes(episodes);
  s.set_config_yaml(ConfigToYaml(cfg));
  s.set_algorithm(Name(cfg.learner.algorithm));
  s.set_producer(VersionString());
  s.set_created_unix_ms(std::chrono::duration_cast<std::chrono::milliseconds>(
                            std::chrono::system_clock::now().time_since_epoch())
                            .count());
  MlpToTensors(a.q().q(), "q", s.mutable_q_network());
  if (const WorldModel* m = a.model()) {
    MlpToTensors(m->transition(), "transition", s.mutable_transition_network());
    MlpToTensors(m->reward(), "reward", s.mutable_reward_network());
  }
  if (eval) EvalToProto(*eval, s.mutable_eval());
  return s;
}

void CheckCheckpointFits(const pb::Checkpoint& c, uint32_t format, const DdqConfig& cfg) {
  if (c.format_version() != format)
    throw SnapshotError("checkpoint", "format " + std::to_string(c.format_version()) + " is not " +
                                          std::to_string(format));
  const DdqConfig saved = LoadStoredConfig(c.snapshot().config_yaml(), "checkpoint config");
  const std::vector<std::string> diff = RunDifferences(saved, cfg);
  if (!diff.empty()) {
    std::string list;
    for (const std::string& d : diff) list += (list.empty() ? "" : ", ") + d;
    throw ConfigError("checkpoint was written with a different config (checkpoint -> now: " + list +
                      "); resume with the config it was trained with, or start over with --fresh " +
                      "(ddq learner: without --resume) or in another --out directory");
  }
}

void RecentAverages(const std::vector<EpisodeRecord>& h, int window, double* mean_reward,
                    double* achievement_rate) {
  *mean_reward = 0;
  *achievement_rate = 0;
  const size_t w = std::min(h.size(), size_t(std::max(1, window)));
  for (size_t k = h.size() - w; k < h.size(); ++k) {
    *mean_reward += h[k].total_reward / double(w);
    *achievement_rate += (h[k].achieved ? 1.0 : 0.0) / double(w);
  }
}

}  // namespace ddq
