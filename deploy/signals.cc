#include "deploy/signals.h"

#include <csignal>
#include <unistd.h>

namespace ddq::cli {
namespace {
std::atomic<bool> g_stop{false};

extern "C" void OnStopSignal(int sig) {
  if (g_stop.exchange(true)) _exit(128 + sig);  // second signal: give up now
  static const char kMsg[] = "\nstopping at the next episode boundary (signal again to abort)\n";
  [[maybe_unused]] ssize_t n = write(STDERR_FILENO, kMsg, sizeof(kMsg) - 1);
}
}  // namespace

const std::atomic<bool>* InstallStopSignals() {
  struct sigaction sa {};
  sa.sa_handler = OnStopSignal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  return &g_stop;
}

}  // namespace ddq::cli
