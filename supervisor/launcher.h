// Child processes of the ddq program itself, started, watched and stopped as a group.
#pragma once

#include <sys/types.h>

#include <string>
#include <vector>

namespace ddq::cli {

// "exited with code 3", "was killed by signal Killed": a waitpid status for a log line.
std::string DescribeExit(int status);

// Owns the children it started (the train launcher's learner and actors, the service bench's
// `ddq train`). Each child is this binary (/proc/self/exe) in its own process group, so a
// terminal's Ctrl-C reaches only the parent, which stops its children in order; a child gets
// SIGTERM if the parent dies, even by kill -9. Not thread-safe: one thread starts, reaps and
// stops.
class Launcher {
 public:
  struct Child {
    std::string name;  // in log lines: "learner", "actor 3", "ddq train"
    pid_t pid = -1;
    bool running = false;
    int status = 0;  // waitpid status, once it has ended
  };

  // `tag` starts the launcher's own log lines ("train", "bench service"); `grace_seconds` is how
  // long Stop waits after SIGTERM before it kills; `program` is the binary every child runs
  // (this one by default; a test names the ddq binary).
  Launcher(std::string tag, double grace_seconds, std::string program = "/proc/self/exe");
  // Stops the children still running: an exception that unwinds past the launcher does not
  // leave them behind.
  ~Launcher();
  Launcher(const Launcher&) = delete;
  Launcher& operator=(const Launcher&) = delete;

  // Starts the program with `args` (args[0] is the program name) as the child `name`; returns
  // its pid. stdout goes to `stdout_path`; stderr to `stderr_path`, or stays ours when empty.
  // A non-empty `log_file` is the child's DDQ_LOG_FILE: its log goes there, and only its errors
  // to stderr. Throws std::runtime_error when fork fails.
  pid_t Start(std::string name, const std::vector<std::string>& args,
              const std::string& stdout_path, const std::string& stderr_path = "",
              const std::string& log_file = "");

  // Reaps children that ended; returns the first newly ended one, or nullptr. The pointer is
  // good until the next Start.
  const Child* Reap();

  // The one way children are stopped: SIGTERM to every running child, SIGKILL to those still
  // running after the grace period, and every one reaped before it returns.
  void Stop();

  bool AnyRunning() const;
  const std::vector<Child>& children() const { return children_; }

 private:
  std::string tag_;
  double grace_seconds_;
  std::string program_;
  std::vector<Child> children_;
};

}  // namespace ddq::cli
