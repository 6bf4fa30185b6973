// The actor process's node (`ddq actor`): the acting loop (actors/actor.h) on the training
// domain, with its DDS weight source (ddq/weights, ddq/learner_status) and experience sink
// (ddq/transitions, ddq/episodes). It owns its participant and endpoints.
#pragma once

#include <atomic>
#include <functional>
#include <memory>

#include "actors/actor.h"

namespace ddq {

class DdsActor {
 public:
  // Joins the DDS domain of cfg.dds. Throws std::runtime_error when DDS refuses.
  DdsActor(const DdqConfig& cfg, int id, int num_actors);
  ~DdsActor();

  // Actor::Run: waits for the first weights and a learner's transitions reader, then plays
  // until `stop` (or, when that is null, Stop()), until the learner has finished, or (when > 0)
  // `max_steps` decision steps.
  void Run(const std::atomic<bool>* stop, uint64_t max_steps = 0,
           const std::function<void(const ActorCounters&)>& progress = {});
  // Ends a Run that was given no stop flag, from another thread.
  void Stop() { stop_ = true; }

  const ActorCounters& counters() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::atomic<bool> stop_{false};
};

}  // namespace ddq
