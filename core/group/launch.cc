#include "core/group/launch.h"

#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <stdexcept>

namespace ddq {

std::vector<std::string> LocalMpirun(int ranks) {
  return {"mpirun",
          "--mca",
          "btl",
          "self,vader",
          "--mca",
          "oob_tcp_if_include",
          "lo",
          "--mca",
          "btl_tcp_if_include",
          "lo",
          "--mca",
          "odls_base_sigkill_timeout",
          "10",
          "--bind-to",
          "none",
          "--oversubscribe",
          "-np",
          std::to_string(ranks)};
}

void ReexecUnderMpirun(int ranks) {
  std::ifstream in("/proc/self/cmdline", std::ios::binary);
  const std::string raw((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::vector<std::string> args = LocalMpirun(ranks);
  // The program itself by its real path (argv[0] may be relative to a directory mpirun does
  // not start in), then the arguments as given.
  char exe[4096];
  const ssize_t n = readlink("/proc/self/exe", exe, sizeof(exe) - 1);
  if (n <= 0) throw std::runtime_error("cannot read /proc/self/exe");
  args.emplace_back(exe, size_t(n));
  size_t at = raw.find('\0');
  while (at != std::string::npos && at + 1 < raw.size()) {
    const size_t end = raw.find('\0', at + 1);
    args.push_back(raw.substr(at + 1, end - at - 1));
    at = end;
  }
  ::setenv("OMPI_ALLOW_RUN_AS_ROOT", "1", 1);
  ::setenv("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1", 1);
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  execvp("mpirun", argv.data());
  throw std::runtime_error(std::string("cannot start mpirun (") + std::strerror(errno) +
                           "): install openmpi-bin (scripts/setup does)");
}

}  // namespace ddq
