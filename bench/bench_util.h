// Helpers the distributed-service benches share: their DDS domain, scratch space, clocks.
#pragma once

#include <atomic>
#include <chrono>
#include <string>
#include <vector>

#include "core/config/run_config.h"

namespace ddq::bench {

using Clock = std::chrono::steady_clock;

inline double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// The bench's own DDS domain, always on the local profile (nothing leaves the machine).
// Throws ConfigError outside [60, 69], so a bench never talks to a test or a real run.
void UseLocalDomain(DdqConfig* cfg, int domain);

// A scratch directory removed when it goes out of scope.
struct ScratchDir {
  explicit ScratchDir(const std::string& tag);
  ~ScratchDir();
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  std::string path;
};

// Sleeps up to `seconds`, in small steps, returning early (false) when `stop` is raised.
bool SleepUnless(double seconds, const std::atomic<bool>* stop);

// CPU seconds (user + system) of this whole process so far.
double ProcessCpuSeconds();

// The `q` quantile (0..1) of `v`, interpolated between neighbours; 0 when `v` is empty.
double Percentile(std::vector<double> v, double q);

}  // namespace ddq::bench
