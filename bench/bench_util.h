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

// A bench's DDS Security (`--security none|sign|encrypt`, docs/SECURITY.md "Costs"): "none"
// leaves cfg as it is (no security, allowed: the bench's domain is on loopback); "sign" or
// "encrypt" makes a PKI for cfg's domain in `dir` and sets dds.security_dir and
// dds.protection. Each participant then joins as its role (AsRole). Throws ConfigError on
// another word.
void UseSecurity(DdqConfig* cfg, const std::string& security, const std::string& dir);
// `d` as `role` ("learner", "actor") when it has a security_dir; `d` itself when not.
DdsDef AsRole(DdsDef d, const char* role);
// "none", "sign" or "encrypt": what `d` runs with.
std::string SecurityName(const DdsDef& d);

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
