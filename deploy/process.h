// Child processes of the ddq program itself (the train launcher, the service bench).
#pragma once

#include <sys/types.h>

#include <string>
#include <vector>

namespace ddq::cli {

// Starts this binary (/proc/self/exe) with `args` (args[0] is the program name) in its own
// process group, so a terminal's Ctrl-C reaches only the parent, which stops its children in
// order. stdout goes to `stdout_path`; stderr to `stderr_path`, or stays ours when empty. The
// child gets SIGTERM if the parent dies, even by kill -9. Throws std::runtime_error when fork
// fails.
pid_t SpawnSelf(const std::vector<std::string>& args, const std::string& stdout_path,
                const std::string& stderr_path = "");

}  // namespace ddq::cli
