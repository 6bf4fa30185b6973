// The learner group on Open MPI (docs/SCALING.md, "The all-reduce engine": its shared memory is
// 5.8 times faster than Gloo's TCP at the Q gradients' size). One per process: it initialises
// MPI and finalises it when destroyed.
//
// Collectives are non-blocking (MPI_I*) and polled, so that a member waiting for a peer that has
// died, or told to stop (SIGTERM, which mpirun and Slurm send the survivors of a dead member),
// gives up with GroupAborted instead of blocking for ever in MPI; it can then write its
// checkpoint. After an abort the group is unusable, and the destructor does not finalise MPI
// (that would wait for the dead member): the process is expected to exit.
#pragma once

#include <atomic>
#include <memory>

#include "core/group/group.h"

namespace ddq {

// True when this process was started by an MPI launcher (mpirun, srun --mpi=pmix) as one rank of
// several or one: OMPI_COMM_WORLD_SIZE or PMIX_RANK is set.
bool LaunchedByMpi();

class MpiGroup final : public LearnerGroup {
 public:
  // Initialises MPI (threads: funnelled; only the learner's thread calls it). `stop`, when set,
  // is polled while a collective waits: once it has been true for 3 s of one wait (the other
  // members, told to stop too, would have answered by then), the collective throws GroupAborted.
  // So does a wait longer than `timeout_seconds` (0: none).
  // Throws std::runtime_error when MPI cannot start.
  explicit MpiGroup(const std::atomic<bool>* stop = nullptr, double timeout_seconds = 0);
  ~MpiGroup() override;
  MpiGroup(const MpiGroup&) = delete;
  MpiGroup& operator=(const MpiGroup&) = delete;

  int rank() const override { return rank_; }
  int size() const override { return size_; }
  void Average(std::span<float> values) override;
  void Max(std::span<int64_t> values) override;
  void Min(std::span<int64_t> values) override;
  void Broadcast(std::string* bytes) override;
  void Barrier() override;
  bool aborted() const { return aborted_; }
  // Collectives made, and the seconds spent in them (waiting included).
  uint64_t collectives() const { return collectives_; }
  double collective_seconds() const { return collective_seconds_; }

 private:
  struct Impl;
  // Waits for the request in `impl_`; throws GroupAborted on stop or timeout.
  void Wait(const char* what);
  std::unique_ptr<Impl> impl_;
  const std::atomic<bool>* stop_;
  double timeout_seconds_;
  int rank_ = 0, size_ = 1;
  bool aborted_ = false;
  double stop_seen_ = -1;  // when, into the current wait, `stop` was first seen (-1: not yet)
  static constexpr double kStopGraceSeconds = 3.0;
  uint64_t collectives_ = 0;
  double collective_seconds_ = 0;
};

}  // namespace ddq
