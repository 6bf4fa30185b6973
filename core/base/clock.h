// Time for rates, timeouts and liveness: a monotonic clock in seconds (its epoch is arbitrary,
// so only differences mean anything).
#pragma once

#include <chrono>

namespace ddq {

inline double MonotonicSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace ddq
