// SIGINT/SIGTERM -> a stop flag that long-running commands poll; a second signal, at least
// kAbortAfterSeconds after the first, exits at once. Signals closer together count as one:
// `timeout` sends its signal to the command and then to the command's whole process group, so
// `ddq train` under `timeout` gets it twice within microseconds, and used to abort instead of
// stopping its children cleanly.
#pragma once

#include <atomic>

namespace ddq::cli {

inline constexpr double kAbortAfterSeconds = 1.0;

// Installs the handlers (idempotent) and returns the flag they set.
const std::atomic<bool>* InstallStopSignals();
// The first stop signal's number (SIGINT, SIGTERM), or 0 before any.
int StopSignal();

}  // namespace ddq::cli
