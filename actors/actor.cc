#include "actors/actor.h"

#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <thread>

#include "core/dds.h"
#include "core/layout.h"
#include "core/q_policy.h"
#include "core/rng.h"
#include "core/vec_arena.h"
#include "core/wire_check.h"
#include "trainingPubSubTypes.h"

namespace ddq {

using Clock = std::chrono::steady_clock;

double ActorEpsilon(const DdqConfig& cfg, int id, int num_actors, uint64_t global_episodes) {
  const ServiceDef& s = cfg.service;
  const double spread = num_actors > 1 ? double(id) / double(num_actors - 1) : 0.0;
  const double exponent = 1.0 + s.epsilon_alpha * spread;
  if (s.epsilon == "apex") return std::pow(s.epsilon_base, exponent);
  return std::pow(LinearEpsilon(cfg.learner, global_episodes), exponent);
}

uint64_t ActorArenaSeed(const DdqConfig& cfg, int id) { return MixSeed(cfg.run.seed, 0xAC7000u, uint64_t(id)); }

struct Actor::Impl {
  Impl(const DdqConfig& c, int i, int n)
      : cfg(c),
        id(i),
        num_actors(n),
        vec(c.arena, c.run.arenas, ActorArenaSeed(c, i), c.run.threads),
        rng(MixSeed(c.run.seed, 0xE951u, uint64_t(i))),
        participant(c.dds, "ddq-actor-" + std::to_string(i)),
        transitions(participant, dds::kTransitionsTopic, dds::Channel::kTransitions,
                    c.service.history_depth),
        episodes(participant, dds::kEpisodesTopic, dds::Channel::kEvents, 1000),
        // Depth 8, not 1: a burst of bad samples must not push a good one out unseen.
        weights(participant, dds::kWeightsTopic, dds::Channel::kWeights, 8),
        status(participant, dds::kStatusTopic, dds::Channel::kStatus) {
    Rng init(0);
    q = std::make_unique<nn::Mlp>(QLayerSizes(c.learner, c.arena.NumActions()), init);
  }

  // Newest valid weights, if any newer than what we act with.
  void PollWeights(ActorCounters* k) {
    wire::Weights w;
    while (weights.Take(&w)) {
      const std::string why = CheckWeights(w, q->sizes());
      if (!why.empty()) {
        ++k->weights_rejected;
        spdlog::warn("actor {}: dropped weights sample: {}", id, why);
        continue;
      }
      // A restarted learner starts its versions where its checkpoint left them; anything not
      // newer is a duplicate or a stale sample.
      if (have_weights && w.version() <= k->policy_version) continue;
      MlpFromWeights(w, q.get());
      k->policy_version = w.version();
      ++k->weights_received;
      have_weights = true;
    }
  }

  void PollStatus(ActorCounters* k) {
    wire::LearnerStatus s;
    while (status.Take(&s)) {
      if (!CheckLearnerStatus(s).empty()) continue;
      learner_episodes = s.episodes();
      if (s.state() == 2) k->learner_finished = true;
    }
  }

  void StartBatch() {
    // Emptied, not replaced: the sequences keep their capacity from one batch to the next.
    batch.count(0);
    batch.obs().clear();
    batch.next_obs().clear();
    batch.action().clear();
    batch.reward().clear();
    batch.terminal().clear();
    batch.rects().clear();
    batch.layout().clear();
    batch.actor_id(uint32_t(id));
    batch.batch_seq(sequence);
    batch.policy_version(policy_of_batch);
    layout_in_batch.assign(size_t(vec.size()), -1);
  }

  // Sends the open batch; gives up after `max_attempts` blocked writes (0 = no limit).
  void Send(const std::atomic<bool>* stop, ActorCounters* k, int max_attempts = 0) {
    if (batch.count() == 0) return;
    bool ok = false;
    // With no learner matched (it is gone or restarting) a write would succeed and reach no
    // one: the batch is dropped, and counted so, rather than counted as sent.
    const bool learner_there = transitions.matched() > 0;
    // Reliable KEEP_ALL: write() blocks while the learner's buffers are full. Keep trying while
    // a learner is there (it is slow, not gone); drop the batch when none is.
    for (int attempt = 1; learner_there && !ok && !(stop && stop->load()) && !k->learner_finished;
         ++attempt) {
      ok = transitions.Write(batch);
      if (!ok && transitions.matched() == 0) break;
      if (!ok) {
        PollStatus(k);  // a learner that has finished takes nothing more
        PollWeights(k);
        Report(*k, false);
        if (max_attempts > 0 && attempt >= max_attempts) break;
      }
    }
    if (ok) {
      ++k->batches_sent;
      k->transitions += batch.count();
    } else {
      ++k->batches_dropped;
    }
    ++sequence;
  }

  void Report(const ActorCounters& k, bool force) {
    if (!progress) return;
    const auto now = Clock::now();
    if (force || std::chrono::duration<double>(now - last_progress).count() >= cfg.train.progress_seconds) {
      last_progress = now;
      progress(k);
    }
  }

  Clock::time_point created = Clock::now();  // before the participant: its start-up counts too
  DdqConfig cfg;
  std::function<void(const ActorCounters&)> progress;
  Clock::time_point last_progress = Clock::now();
  int id, num_actors;
  VecArena vec;
  Rng rng;
  dds::Participant participant;
  dds::Writer<wire::TransitionBatch, wire::TransitionBatchPubSubType> transitions;
  dds::Writer<wire::EpisodeStats, wire::EpisodeStatsPubSubType> episodes;
  dds::Reader<wire::Weights, wire::WeightsPubSubType> weights;
  dds::Reader<wire::LearnerStatus, wire::LearnerStatusPubSubType> status;
  std::unique_ptr<nn::Mlp> q;
  bool have_weights = false;
  uint64_t learner_episodes = 0;
  uint64_t sequence = 0, policy_of_batch = 0;
  wire::TransitionBatch batch;
  std::vector<int> layout_in_batch;  // per arena: its episode's entry in batch.rects(), or -1
};

Actor::Actor(const DdqConfig& cfg, int id, int num_actors)
    : impl_(std::make_unique<Impl>(cfg, id, num_actors)) {}

Actor::~Actor() = default;

void Actor::Run(const std::atomic<bool>* stop, uint64_t max_steps,
                const std::function<void(const ActorCounters&)>& progress) {
  Impl& s = *impl_;
  s.progress = progress;
  ActorCounters& k = counters_;
  const auto stopping = [&] { return stop && stop->load(); };
  // The first weights: a learner publishes them at start (transient-local, so they are there
  // as soon as we match). The learner that sent them also reads ddq/transitions, but
  // discovery matches each pair of endpoints on its own: until our writer has matched that
  // reader too, a batch would reach no one.
  const auto wait_start = Clock::now();
  auto last_note = wait_start;
  while (!(s.have_weights && s.transitions.matched() > 0) && !stopping()) {
    if (!s.have_weights) {
      s.weights.Wait(0.1);
      s.PollWeights(&k);
      if (s.have_weights)
        spdlog::info("actor {}: first weights (version {}) after {:.0f} ms", s.id, k.policy_version,
                     1000.0 * std::chrono::duration<double>(Clock::now() - s.created).count());
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    const auto now = Clock::now();
    const double waited = std::chrono::duration<double>(now - wait_start).count();
    const std::string what = s.have_weights ? std::string("a ") + dds::kTransitionsTopic +
                                                  " reader of the learner that sent weights"
                                            : "weights from a learner";
    if (s.cfg.service.weights_wait_seconds > 0 && waited > s.cfg.service.weights_wait_seconds)
      throw std::runtime_error("actor " + std::to_string(s.id) + ": no " + what + " on DDS domain " +
                               std::to_string(s.cfg.dds.domain) + " after " +
                               std::to_string(int(waited)) + " s");
    if (std::chrono::duration<double>(now - last_note).count() >= 5) {
      spdlog::info("actor {}: waiting for {} on DDS domain {} ({:.0f} s)", s.id, what, s.cfg.dds.domain, waited);
      last_note = now;
    }
  }
  const int m = s.vec.size();
  const int n = m * kNumRobots;
  std::vector<int> actions(size_t(n), 0);
  VecStep out;
  std::vector<float> obs;
  int steps_in_batch = 0;
  s.policy_of_batch = k.policy_version;
  s.StartBatch();
  while (!stopping() && !k.learner_finished && (max_steps == 0 || k.steps < max_steps)) {
    s.PollWeights(&k);
    s.PollStatus(&k);
    // A batch carries one policy version: a new one closes the batch.
    if (k.policy_version != s.policy_of_batch && s.batch.count() > 0) {
      s.Send(stop, &k);
      steps_in_batch = 0;
      s.policy_of_batch = k.policy_version;
      s.StartBatch();
    }
    s.policy_of_batch = k.policy_version;
    s.batch.policy_version(k.policy_version);
    const uint64_t global = std::max(s.learner_episodes, k.episodes * uint64_t(s.num_actors));
    k.epsilon = ActorEpsilon(s.cfg, s.id, s.num_actors, global);
    // Each episode's static rectangles go into a batch once, at its first step in the batch,
    // before the step resets finished arenas; its later steps point back at them.
    for (int i = 0; i < m; ++i) {
      if (s.layout_in_batch[size_t(i)] >= 0) continue;
      s.layout_in_batch[size_t(i)] =
          int(s.batch.rects().size() / (size_t(kNumBoxes + kNumObstacles) * kRectFloats));
      const auto rects = StaticRects(s.vec.arena(i).layout());
      AppendRects(rects.data(), int(rects.size()), &s.batch.rects());
    }
    obs = s.vec.observations();
    EpsilonGreedyActions(*s.q, obs.data(), n, k.epsilon, s.rng, actions.data());
    s.vec.Step(actions.data(), &out);
    ++k.steps;
    wire::TransitionBatch& b = s.batch;
    b.obs().insert(b.obs().end(), obs.begin(), obs.end());
    b.next_obs().insert(b.next_obs().end(), out.next_obs.begin(), out.next_obs.end());
    for (int j = 0; j < n; ++j) {
      b.action().push_back(actions[size_t(j)]);
      b.reward().push_back(out.reward[size_t(j)]);
      // Episodes end by the time limit, not in a terminal state: the learner bootstraps.
      b.terminal().push_back(0);
      b.layout().push_back(uint16_t(s.layout_in_batch[size_t(j / kNumRobots)]));
    }
    b.count(b.count() + uint32_t(n));
    for (int i = 0; i < m; ++i)
      if (out.done[size_t(i)]) s.layout_in_batch[size_t(i)] = -1;  // its next episode's layout is new
    size_t f = 0;
    for (int i = 0; i < m && f < out.finished.size(); ++i) {
      if (!out.done[size_t(i)]) continue;
      const EpisodeStats& e = out.finished[f++];
      wire::EpisodeStats w;
      w.actor_id(uint32_t(s.id));
      w.arena_id(uint32_t(i));
      w.episode(++k.episodes);
      w.policy_version(k.policy_version);
      w.total_reward(float(e.total_reward));
      w.achieved(e.achieved);
      w.agent_collisions(uint32_t(e.agent_collisions));
      w.object_collisions(uint32_t(e.object_collisions));
      w.epsilon(float(k.epsilon));
      s.episodes.Write(w);
    }
    if (++steps_in_batch >= s.cfg.service.batch_steps) {
      s.Send(stop, &k);
      steps_in_batch = 0;
      s.StartBatch();
    }
    s.Report(k, false);
  }
  // What was played before a stop is still sent (unless the learner is gone).
  if (!k.learner_finished) s.Send(nullptr, &k, 5);
  s.Report(k, true);
}

}  // namespace ddq
