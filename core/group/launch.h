// Starting a learner group on this host: mpirun with the settings that keep Open MPI on shared
// memory and loopback (the same as scripts/mpirun-local).
#pragma once

#include <string>
#include <vector>

namespace ddq {

// mpirun and its options for `ranks` processes on this host, up to (not including) the program:
// btl self,vader (shared memory), Open MPI's out-of-band channel and any TCP on loopback only,
// no binding to cores, oversubscription allowed, and 30 s between mpirun's SIGTERM to the
// survivors of a dead member and its SIGKILL (time for their checkpoints).
std::vector<std::string> LocalMpirun(int ranks);

// Replaces this process by `mpirun ... <this program and its arguments, as it was started>`, for
// a command that needs `ranks` ranks and was started without mpirun. Root may run it (Open MPI
// needs to be told). Throws std::runtime_error when mpirun cannot be started.
[[noreturn]] void ReexecUnderMpirun(int ranks);

}  // namespace ddq
