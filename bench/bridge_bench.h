// ddq bench bridge: the bridge's pose -> Twist latency at bridge.command_hz, and how many robots
// one bridge core holds (docs/BRIDGE.md). A camera participant writes every robot's pose and
// drains its cmd_vel, on cfg.dds's domain and transport.
#pragma once

#include <atomic>
#include <nlohmann/json.hpp>
#include <vector>

#include "core/config/run_config.h"

namespace ddq::bench {

struct BridgeBenchOptions {
  double seconds = 3;                                     // measured per fleet size
  std::vector<int> robots = {3, 30, 150, 300, 450, 600};  // fleet sizes (multiples of 3)
};

// The first size's latency, the largest size held (p99 <= 10 ms and >= 95% of the ticks), the
// robots per core projected from it, and every size's figures in "sweep". `stop` ends it early.
nlohmann::json RunBridgeBench(const DdqConfig& cfg, const BridgeBenchOptions& opts,
                              const std::atomic<bool>* stop);

}  // namespace ddq::bench
