#include "cli/signals.h"

#include <unistd.h>

#include <csignal>
#include <cstdint>
#include <ctime>

namespace ddq::cli {
namespace {
std::atomic<bool> g_stop{false};
std::atomic<int64_t> g_first_ns{0};  // CLOCK_MONOTONIC time of the first signal
std::atomic<int> g_signal{0};        // the first signal's number

int64_t NowNs() {  // clock_gettime is async-signal-safe
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return int64_t(t.tv_sec) * 1000000000 + t.tv_nsec;
}

extern "C" void OnStopSignal(int sig) {
  const int64_t now = NowNs();
  if (g_stop.exchange(true)) {
    // A second signal gives up now, unless it is the same event delivered twice.
    if (double(now - g_first_ns.load()) >= kAbortAfterSeconds * 1e9) _exit(128 + sig);
    return;
  }
  g_first_ns.store(now);
  g_signal.store(sig);
  static const char kMsg[] =
      "\nstopping cleanly (a second signal, a second or more later, aborts)\n";
  [[maybe_unused]] ssize_t n = write(STDERR_FILENO, kMsg, sizeof(kMsg) - 1);
}
}  // namespace

int StopSignal() { return g_signal.load(); }

const std::atomic<bool>* InstallStopSignals() {
  struct sigaction sa {};
  sa.sa_handler = OnStopSignal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  return &g_stop;
}

}  // namespace ddq::cli
