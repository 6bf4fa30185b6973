// ddq bench service: environment steps/s of `ddq train` with 1 and 2 actors, against the
// synchronous trainer measured in windows either side of each run (docs/SCALING.md).
#pragma once

#include <atomic>
#include <nlohmann/json.hpp>
#include <optional>

#include "core/config/run_config.h"

namespace ddq::bench {

struct ServiceBenchOptions {
  double seconds = 10.0;  // measured per configuration
  double warmup = 3.0;    // seconds of learning before each measurement
  int domain = 63;        // of the 1-actor run; the 2-actor run uses the next (60-68)
};

// Starts `ddq train` as /proc/self/exe (supervisor/launcher.h), so it runs only inside the ddq
// program. Returns nullopt when `stop` was raised; throws std::runtime_error when a run fails.
std::optional<nlohmann::json> RunServiceBench(DdqConfig cfg, const ServiceBenchOptions& opts,
                                              const std::atomic<bool>* stop);

}  // namespace ddq::bench
