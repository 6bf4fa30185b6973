// A fixed pool of worker threads for data-parallel loops. Work is split into contiguous,
// deterministic chunks, so results do not depend on the thread count as long as each index
// writes only its own outputs.
#pragma once

#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace ddq {

// CPU seconds the calling thread has used (CLOCK_THREAD_CPUTIME_ID).
double ThisThreadCpuSeconds();

class ThreadPool {
 public:
  // `threads` includes the calling thread; 1 runs everything inline.
  explicit ThreadPool(int threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int threads() const { return int(workers_.size()) + 1; }
  // Calls fn(begin, end) over a partition of [0, n) and returns when all chunks are done.
  void ParallelFor(int n, const std::function<void(int, int)>& fn);

 private:
  void WorkerLoop(int worker);
  std::vector<std::thread> workers_;
  std::mutex mu_;
  std::condition_variable start_cv_, done_cv_;
  const std::function<void(int, int)>* job_ = nullptr;
  int job_n_ = 0;
  uint64_t generation_ = 0;
  int pending_ = 0;
  bool stop_ = false;
};

}  // namespace ddq
