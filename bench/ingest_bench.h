// ddq bench ingest: the learner's ingest path (take, CheckTransitionBatch, replay insert) fed by
// synthetic publishers at full speed: transitions accepted into replay per second.
#pragma once

#include <atomic>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "core/config/run_config.h"

namespace ddq::bench {

struct IngestBenchOptions {
  double seconds = 5.0;  // measured, after 0.5 s of warm-up
  int publishers = 2;    // threads, one participant each
  // Full speed: big batches and a deep window. Actor-sized batches (96) are limited by the
  // reliable protocol's round trips over an 8-deep window, not by the learner (docs/SCALING.md).
  int batch = 1024;               // transitions per TransitionBatch
  int depth = 32;                 // flow-control window in batches (service.history_depth)
  std::string security = "none";  // none, sign or encrypt (UseSecurity)
  int domain = 61;                // DDS domain (60-69), on the local profile
};

// The real ServiceLearner, with learning disabled, on a thread of this process. Returns nullopt
// when `signal_stop` was raised (the figures would cover a cut-short window); throws
// std::runtime_error when the learner or a publisher fails.
std::optional<nlohmann::json> RunIngestBench(DdqConfig cfg, const IngestBenchOptions& opts,
                                             const std::atomic<bool>* signal_stop);

}  // namespace ddq::bench
