#include "core/group/mpi_group.h"

#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

namespace ddq {

namespace {
using Clock = std::chrono::steady_clock;

std::string MpiError(int code) {
  char text[MPI_MAX_ERROR_STRING];
  int len = 0;
  MPI_Error_string(code, text, &len);
  return std::string(text, size_t(len));
}
}  // namespace

bool LaunchedByMpi() {
  return std::getenv("OMPI_COMM_WORLD_SIZE") != nullptr || std::getenv("PMIX_RANK") != nullptr;
}

struct MpiGroup::Impl {
  MPI_Comm comm = MPI_COMM_NULL;
  MPI_Request request = MPI_REQUEST_NULL;
};

MpiGroup::MpiGroup(const std::atomic<bool>* stop, double timeout_seconds)
    : impl_(std::make_unique<Impl>()), stop_(stop), timeout_seconds_(timeout_seconds) {
  int provided = 0;
  if (const int rc = MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);
      rc != MPI_SUCCESS)
    throw std::runtime_error("learner group: MPI_Init_thread failed: " + MpiError(rc));
  // A duplicate, so that nothing else in the process (a library) shares its collectives.
  MPI_Comm_dup(MPI_COMM_WORLD, &impl_->comm);
  MPI_Comm_set_errhandler(impl_->comm, MPI_ERRORS_RETURN);
  MPI_Comm_rank(impl_->comm, &rank_);
  MPI_Comm_size(impl_->comm, &size_);
}

MpiGroup::~MpiGroup() {
  // A group that aborted has a collective that never completes: finalising would wait for the
  // dead member. The process exits without it (mpirun is ending the job anyway).
  if (aborted_) return;
  MPI_Comm_free(&impl_->comm);
  MPI_Finalize();
}

void MpiGroup::Wait(const char* what) {
  const auto t0 = Clock::now();
  int done = 0, spins = 0;
  stop_seen_ = -1;
  while (true) {
    const int rc = MPI_Test(&impl_->request, &done, MPI_STATUS_IGNORE);
    if (rc != MPI_SUCCESS) {
      aborted_ = true;
      throw GroupAborted(std::string("learner group: ") + what + " failed: " + MpiError(rc));
    }
    if (done) break;
    // Checked every 64 polls: a poll is about 0.1 us, a clock read is not free either.
    if ((++spins & 63) == 0) {
      const double waited = std::chrono::duration<double>(Clock::now() - t0).count();
      // Told to stop: the other members, told too, are on their way to the turn where the
      // group agrees to stop; a member that does not come within the grace has died.
      if (stop_ && stop_->load(std::memory_order_relaxed)) {
        if (stop_seen_ < 0) stop_seen_ = waited;
        if (waited - stop_seen_ > kStopGraceSeconds) {
          aborted_ = true;
          throw GroupAborted(std::string("learner group: told to stop, and ") + what +
                             " had no answer from every member for " +
                             std::to_string(int(kStopGraceSeconds)) + " s (a member has died)");
        }
      }
      if (timeout_seconds_ > 0 && waited > timeout_seconds_) {
        aborted_ = true;
        throw GroupAborted(std::string("learner group: ") + what + " waited " +
                           std::to_string(int(waited)) + " s for the other members");
      }
      // A member waiting long (for its peers' data, an evaluation) lets the core go.
      if (waited > 0.002) std::this_thread::sleep_for(std::chrono::microseconds(50));
    }
  }
  ++collectives_;
  collective_seconds_ += std::chrono::duration<double>(Clock::now() - t0).count();
}

void MpiGroup::Average(std::span<float> v) {
  if (size_ == 1 || v.empty()) return;
  MPI_Iallreduce(MPI_IN_PLACE, v.data(), int(v.size()), MPI_FLOAT, MPI_SUM, impl_->comm,
                 &impl_->request);
  Wait("the gradient all-reduce");
  const float inv = 1.0f / float(size_);
  for (float& x : v) x *= inv;
}

void MpiGroup::Max(std::span<int64_t> v) {
  if (size_ == 1 || v.empty()) return;
  MPI_Iallreduce(MPI_IN_PLACE, v.data(), int(v.size()), MPI_INT64_T, MPI_MAX, impl_->comm,
                 &impl_->request);
  Wait("the control all-reduce");
}

void MpiGroup::Min(std::span<int64_t> v) {
  if (size_ == 1 || v.empty()) return;
  MPI_Iallreduce(MPI_IN_PLACE, v.data(), int(v.size()), MPI_INT64_T, MPI_MIN, impl_->comm,
                 &impl_->request);
  Wait("the control all-reduce");
}

void MpiGroup::Broadcast(std::string* bytes) {
  if (size_ == 1) return;
  int64_t n = int64_t(bytes->size());
  MPI_Ibcast(&n, 1, MPI_INT64_T, 0, impl_->comm, &impl_->request);
  Wait("a broadcast");
  bytes->resize(size_t(n));
  // In pieces of at most 1 GiB: MPI counts are ints.
  constexpr int64_t kPiece = int64_t(1) << 30;
  for (int64_t at = 0; at < n; at += kPiece) {
    MPI_Ibcast(bytes->data() + at, int(std::min(kPiece, n - at)), MPI_BYTE, 0, impl_->comm,
               &impl_->request);
    Wait("a broadcast");
  }
}

void MpiGroup::Barrier() {
  if (size_ == 1) return;
  MPI_Ibarrier(impl_->comm, &impl_->request);
  Wait("a barrier");
}

}  // namespace ddq
