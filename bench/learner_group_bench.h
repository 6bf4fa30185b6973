// ddq bench learner-group: Learn calls per second of a learner group of P = 2 on synthetic replay
// against one learner (P = 1) in the same run, and their ratio (docs/SCALING.md, "The learner
// group"). Runs as MPI ranks: the command starts itself under mpirun when it was not.
#pragma once

#include <atomic>
#include <nlohmann/json.hpp>

#include "core/config/run_config.h"

namespace ddq::bench {

struct LearnerGroupBenchOptions {
  double seconds = 3.0;  // per measurement
  int repeats = 3;       // each measurement this many times; the medians are reported
};

// On every rank of the MPI job (2 or more); the figures on rank 0, null on the others.
// Measured, in this order, each `repeats` times:
//   p1:   Learn calls/s of one learner on the whole batch (rank 0; the others wait, asleep);
//   half: Learn calls/s of one learner on 1/P of every batch, which bounds what P members can
//         reach when the all-reduce is free (ideal_speedup = half / p1);
//   pP:   Learn calls/s of the group, each member on its share of every batch of the whole size,
//         gradients averaged over the group before every step.
nlohmann::json RunLearnerGroupBench(DdqConfig cfg, const LearnerGroupBenchOptions& opts,
                                    const std::atomic<bool>* stop);

}  // namespace ddq::bench
