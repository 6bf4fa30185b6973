#include "deploy/process.h"

#include <fcntl.h>
#include <sys/prctl.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstring>
#include <stdexcept>

namespace ddq::cli {
namespace {
void Redirect(const std::string& path, int fd) {
  if (path.empty()) return;
  const int f = open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (f >= 0) dup2(f, fd), close(f);
}
}  // namespace

pid_t SpawnSelf(const std::vector<std::string>& args, const std::string& stdout_path,
                const std::string& stderr_path) {
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error(std::string("fork failed: ") + strerror(errno));
  if (pid == 0) {
    prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (getppid() != parent) _exit(1);  // the parent died before prctl took effect
    setpgid(0, 0);
    Redirect(stdout_path, STDOUT_FILENO);
    Redirect(stderr_path, STDERR_FILENO);
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv("/proc/self/exe", argv.data());
    _exit(127);
  }
  return pid;
}

}  // namespace ddq::cli
