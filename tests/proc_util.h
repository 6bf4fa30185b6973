// Child processes for the integration tests: bin/ddq (or any program) started with its output
// in files, signalled, waited for with a deadline, and never left behind.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "temp_tree.h"

namespace ddq::testing {

inline std::string DdqBinary() { return std::string(DDQ_BINARY_DIR) + "/bin/ddq"; }

// An empty directory of this test process's own: <tmp>/ddqtest_<suite>_<name>_<pid>, emptied if
// an earlier run left it, removed when the process ends (tests/temp_tree.h).
// `a` then `b`: a command line and its settings.
inline std::vector<std::string> Cat(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

inline std::string FreshDir(const std::string& suite, const std::string& name) {
  return OwnedDir(suite + "_" + name);
}

inline std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

class Proc {
 public:
  Proc() = default;
  // Runs argv[0] (a path, or a name looked up on PATH) with stdout/stderr in the given files.
  Proc(const std::vector<std::string>& argv, const std::string& out, const std::string& err) {
    Start(argv, out, err);
  }
  ~Proc() {
    if (running()) {
      Signal(SIGKILL);
      Wait(5);
    }
  }
  Proc(const Proc&) = delete;
  Proc& operator=(const Proc&) = delete;

  void Start(const std::vector<std::string>& argv, const std::string& out, const std::string& err) {
    out_ = out, err_ = err;
    pid_ = fork();
    if (pid_ == 0) {
      prctl(PR_SET_PDEATHSIG, SIGKILL);
      const int o = open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      const int e = open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (o >= 0) dup2(o, STDOUT_FILENO);
      if (e >= 0) dup2(e, STDERR_FILENO);
      std::vector<char*> args;
      for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
      args.push_back(nullptr);
      execvp(args[0], args.data());
      _exit(127);
    }
    running_ = pid_ > 0;
  }
  pid_t pid() const { return pid_; }
  bool running() {
    if (!running_) return false;
    int st = 0;
    if (waitpid(pid_, &st, WNOHANG) == pid_) running_ = false, status_ = st;
    return running_;
  }
  void Signal(int sig) {
    if (running_) kill(pid_, sig);
  }
  // Waits up to `seconds`; true when the process ended (status() then says how).
  bool Wait(double seconds) {
    const auto t0 = std::chrono::steady_clock::now();
    while (running()) {
      if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > seconds)
        return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return true;
  }
  // The exit code, or 128 + signal.
  int exit_code() const {
    return WIFEXITED(status_) ? WEXITSTATUS(status_) : 128 + WTERMSIG(status_);
  }
  std::string out() const { return ReadFile(out_); }
  std::string err() const { return ReadFile(err_); }

 private:
  pid_t pid_ = -1;
  bool running_ = false;
  int status_ = 0;
  std::string out_, err_;
};

// The pids of this host, never this process's own, whose command line (its arguments joined
// by spaces) `match` accepts.
template <class Match>
std::vector<pid_t> PidsWhoseCommandLine(Match match) {
  std::vector<pid_t> out;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator("/proc", ec)) {
    const std::string name = e.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    const pid_t pid = pid_t(std::stol(name));
    if (pid == ::getpid()) continue;
    std::string cmd = ReadFile(e.path().string() + "/cmdline");
    for (char& c : cmd)
      if (c == '\0') c = ' ';
    if (match(cmd)) out.push_back(pid);
  }
  return out;
}

// Runs a shell command; its exit code.
inline int Sh(const std::string& cmd) {
  const int st = std::system(cmd.c_str());
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128;
}

}  // namespace ddq::testing
