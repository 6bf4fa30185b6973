// An environment actor (DESIGN §2): M Box2D arenas played with an epsilon-greedy Q-network
// policy. It streams its real transitions to the learner on ddq/transitions in batches tagged
// with the policy version it acted with, reports finished episodes on ddq/episodes, and swaps
// in new weights from ddq/weights as they arrive. It never includes learner code.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "core/run_config.h"

namespace ddq {

struct ActorCounters {
  uint64_t steps = 0;            // decision steps of all arenas
  uint64_t transitions = 0;      // transitions sent
  uint64_t episodes = 0;
  uint64_t batches_sent = 0;
  uint64_t batches_dropped = 0;  // no learner matched, or one that stayed full past the attempts allowed
  uint64_t weights_received = 0;
  uint64_t weights_rejected = 0;  // failed validation
  uint64_t policy_version = 0;    // version acting now
  double epsilon = 0;
  bool learner_finished = false;
};

// Exploration rate of actor `id` of `num_actors` (DESIGN §6, Ape-X style): `global_episodes`
// is the run's episode count as far as the actor knows it.
double ActorEpsilon(const DdqConfig& cfg, int id, int num_actors, uint64_t global_episodes);

// Seed of actor `id`'s arenas: its own stream of layouts, distinct from every other actor's
// and from the evaluation seeds. A VecArena built with it replays the actor's episodes.
uint64_t ActorArenaSeed(const DdqConfig& cfg, int id);

class Actor {
 public:
  // Joins the DDS domain of cfg.dds. Throws std::runtime_error when DDS refuses.
  Actor(const DdqConfig& cfg, int id, int num_actors);
  ~Actor();

  // Plays until `stop`, until the learner reports it has finished, or (when > 0) `max_steps`
  // decision steps. Waits for the first weights (cfg.service.weights_wait_seconds, 0 = for
  // ever; throws when that runs out). `progress` hears about every `progress_seconds`.
  void Run(const std::atomic<bool>* stop, uint64_t max_steps = 0,
           const std::function<void(const ActorCounters&)>& progress = {});

  const ActorCounters& counters() const { return counters_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  ActorCounters counters_;
};

}  // namespace ddq
