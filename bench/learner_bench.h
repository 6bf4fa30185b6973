// ddq bench learner: learner update rates on one thread, and this core's GEMM limit measured in
// the same run (docs/BENCHMARKS.md).
#pragma once

#include <nlohmann/json.hpp>

#include "core/config/run_config.h"

namespace ddq {
class DynaQAgent;
}

namespace ddq::bench {

struct LearnerBenchOptions {
  double seconds = 2.0;  // per measurement
};

// Q updates/s at batch 64 and 256, world-model updates/s and imagined transitions/s of a Deep
// Dyna-Q agent (whatever cfg.learner.algorithm says) on a replay of random play, against GEMM.
nlohmann::json RunLearnerBench(DdqConfig cfg, const LearnerBenchOptions& opts);

// Fills the agent's replay with `n` transitions of random play in 8 arenas of `d`.
void FillReplay(const ArenaDef& d, DynaQAgent& agent, int n, uint64_t seed);

}  // namespace ddq::bench
