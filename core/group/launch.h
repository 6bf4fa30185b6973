// Starting a learner group on this host: mpirun with the settings that keep Open MPI on shared
// memory and loopback (the same as scripts/mpirun-local).
#pragma once

#include <string>
#include <vector>

namespace ddq {

// mpirun and its options for `ranks` processes on this host, up to (not including) the program:
// btl self,vader (shared memory), Open MPI's out-of-band channel and any TCP on loopback only,
// no binding to cores, oversubscription allowed, and odls_base_sigkill_timeout 10 (the same as
// scripts/mpirun-local and docs/SCALING.md). mpirun waits that long after a member dies before it
// sends the survivors SIGTERM, and again before its SIGKILL: a survivor has 10 s for its 3 s grace
// and its checkpoint. It was 30 here, which made every recovery from a dead member a minute.
std::vector<std::string> LocalMpirun(int ranks);

// Replaces this process by `mpirun ... <this program and its arguments, as it was started>`, for
// a command that needs `ranks` ranks and was started without mpirun. Root may run it (Open MPI
// needs to be told). Throws std::runtime_error when mpirun cannot be started.
[[noreturn]] void ReexecUnderMpirun(int ranks);

}  // namespace ddq
