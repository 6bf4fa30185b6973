// The `ddq actor` process around the DDS actor (dds_actor.h): its Prometheus page (ddq_actor_*,
// listed in the run's endpoints.json) and its progress log, so that the command only parses and
// prints.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>

#include "actors/actor.h"
#include "core/config/run_config.h"

namespace ddq {

// An actor's Prometheus page: its counters, its steps per second, version, epsilon and whether
// the learner has said the run is finished.
std::string ActorMetricsPage(const ActorCounters& k, double steps_per_second);

// Actor `id`'s metrics port: service.actor_metrics_port + id x its stride (0: any free port, or
// none when the base is 0). Throws ConfigError naming the keys when that is past 65535.
int ActorMetricsPort(const ServiceDef& sv, int id);

struct ActorNodeOptions {
  int id = 0, actors = 1;
  uint64_t max_steps = 0;  // 0: until stopped or the learner finishes
  std::string endpoints;   // the run's endpoints.json to list the metrics page in ("": none)
};

// Plays as actor `o.id` of `o.actors` on cfg.dds until `stop`, the learner's end or max_steps,
// serving its page (unless service.metrics_host is "") and logging every
// train.progress_seconds. Returns the final counters. Throws ConfigError on a bad id.
ActorCounters RunActorNode(const DdqConfig& cfg, const ActorNodeOptions& o,
                           const std::atomic<bool>* stop);

}  // namespace ddq
