// SIGINT/SIGTERM -> a stop flag that long-running commands poll; a second signal exits at once.
#pragma once

#include <atomic>

namespace ddq::cli {

// Installs the handlers (idempotent) and returns the flag they set.
const std::atomic<bool>* InstallStopSignals();

}  // namespace ddq::cli
