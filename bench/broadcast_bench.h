// ddq bench broadcast: weight-broadcast latency, publish -> actors validated and swapped in,
// set against the host's own scheduling stalls measured in the same run.
#pragma once

#include <atomic>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "core/config/run_config.h"

namespace ddq::bench {

struct BroadcastBenchOptions {
  int samples = 200;              // weight samples measured (after 5 warm-up ones)
  int actors = 2;                 // receivers (threads, one participant each)
  double interval_ms = 20.0;      // between publications
  std::string security = "none";  // none, sign or encrypt (UseSecurity)
  int domain = 62;                // DDS domain (60-69), on the local profile
};

// One writer and `actors` receivers in this process, each on its own participant. Returns
// nullopt when `signal_stop` was raised; throws std::runtime_error when a receiver fails.
std::optional<nlohmann::json> RunBroadcastBench(DdqConfig cfg, const BroadcastBenchOptions& opts,
                                                const std::atomic<bool>* signal_stop);

}  // namespace ddq::bench
