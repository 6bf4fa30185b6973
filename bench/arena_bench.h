// ddq bench arena: decision steps per second per core, against a raw Box2D loop of the same
// scene measured in the same run (docs/BENCHMARKS.md).
#pragma once

#include <nlohmann/json.hpp>

#include "core/config/run_config.h"

namespace ddq::bench {

struct ArenaBenchOptions {
  int arenas = 16;         // arenas stepped side by side on the one thread
  int decisions = 200000;  // decision steps per measurement (over all arenas)
};

// Steps/s of cfg.arena with each lidar method and of the raw Box2D floor, and the lidar's cost
// alone (ns per decision); both lidar methods are measured whatever cfg.arena.lidar says.
nlohmann::json RunArenaBench(const DdqConfig& cfg, const ArenaBenchOptions& opts);

}  // namespace ddq::bench
