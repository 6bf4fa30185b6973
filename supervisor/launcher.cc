#include "supervisor/launcher.h"

#include <fcntl.h>
#include <spdlog/spdlog.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstring>
#include <stdexcept>
#include <thread>

namespace ddq::cli {
namespace {

using Clock = std::chrono::steady_clock;

void Redirect(const std::string& path, int fd) {
  if (path.empty()) return;
  const int f = open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (f >= 0) dup2(f, fd), close(f);
}

pid_t Spawn(const std::string& program, const std::vector<std::string>& args,
            const std::string& stdout_path, const std::string& stderr_path,
            const std::string& log_file) {
  // The child's environment is built here: between fork and exec only async-signal-safe calls
  // are allowed (the parent may have other threads, e.g. DDS's), and setenv is not one.
  std::vector<std::string> env;
  for (char** e = environ; *e; ++e)
    if (log_file.empty() || std::strncmp(*e, "DDQ_LOG_FILE=", 13) != 0) env.emplace_back(*e);
  if (!log_file.empty()) env.push_back("DDQ_LOG_FILE=" + log_file);
  std::vector<char*> envp;
  for (auto& e : env) envp.push_back(e.data());
  envp.push_back(nullptr);
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error(std::string("fork failed: ") + strerror(errno));
  if (pid == 0) {
    prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (getppid() != parent) _exit(1);  // the parent died before prctl took effect
    setpgid(0, 0);
    Redirect(stdout_path, STDOUT_FILENO);
    Redirect(stderr_path, STDERR_FILENO);
    execve(program.c_str(), argv.data(), envp.data());
    _exit(127);
  }
  return pid;
}

}  // namespace

std::string DescribeExit(int status) {
  if (WIFEXITED(status)) return "exited with code " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status))
    return std::string("was killed by signal ") + strsignal(WTERMSIG(status));
  return "ended";
}

Launcher::Launcher(std::string tag, double grace_seconds, std::string program)
    : tag_(std::move(tag)), grace_seconds_(grace_seconds), program_(std::move(program)) {}

Launcher::~Launcher() { Stop(); }

pid_t Launcher::Start(std::string name, const std::vector<std::string>& args,
                      const std::string& stdout_path, const std::string& stderr_path,
                      const std::string& log_file) {
  const pid_t pid = Spawn(program_, args, stdout_path, stderr_path, log_file);
  children_.push_back({std::move(name), pid, true, 0});
  return pid;
}

const Launcher::Child* Launcher::Reap() {
  for (Child& c : children_) {
    if (!c.running) continue;
    int st = 0;
    if (waitpid(c.pid, &st, WNOHANG) == c.pid) {
      c.running = false;
      c.status = st;
      return &c;
    }
  }
  return nullptr;
}

bool Launcher::AnyRunning() const {
  return std::any_of(children_.begin(), children_.end(), [](const Child& c) { return c.running; });
}

void Launcher::Stop() {
  for (Child& c : children_)
    if (c.running) {
      kill(c.pid, SIGTERM);
      kill(c.pid, SIGCONT);  // a stopped child (SIGSTOP, a debugger's) must run to hear it
    }
  const auto t0 = Clock::now();
  bool killed = false;
  while (AnyRunning()) {
    if (!killed && std::chrono::duration<double>(Clock::now() - t0).count() > grace_seconds_) {
      killed = true;
      for (const Child& c : children_)
        if (c.running) {
          spdlog::warn("{}: {} (pid {}) did not stop in {:.0f} s; killing it", tag_, c.name, c.pid,
                       grace_seconds_);
          kill(c.pid, SIGKILL);
        }
    }
    if (!Reap()) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

}  // namespace ddq::cli
