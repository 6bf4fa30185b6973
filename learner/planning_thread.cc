#include "learner/planning_thread.h"

#include <stdexcept>
#include <utility>

#include "core/base/parallel.h"

namespace ddq {

PlanningThread::PlanningThread() : thread_([this] { Loop(); }) {}

PlanningThread::~PlanningThread() {
  try {
    Finish();
  } catch (...) {  // a job's error with nobody left to report it to
  }
  {
    std::lock_guard lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

template <class Pred>
void PlanningThread::Await(Pred pred) {
  // About 10 µs of spinning on the core the other thread is not using, then the condvar.
  for (int i = 0; i < 2000; ++i)
    if (pred()) return;
  std::unique_lock lock(mu_);
  cv_.wait(lock, pred);
}

void PlanningThread::Start(std::function<void()> job) {
  if (running_) throw std::logic_error("PlanningThread::Start: the previous job is not finished");
  ready_.store(0, std::memory_order_relaxed);
  done_.store(false, std::memory_order_relaxed);
  error_ = nullptr;
  running_ = true;
  {
    std::lock_guard lock(mu_);
    job_ = std::move(job);
  }
  cv_.notify_all();
}

void PlanningThread::Publish(int ready) {
  ready_.store(ready, std::memory_order_release);
  // The lock orders the store before a waiter's predicate check, so no wake-up is lost.
  { std::lock_guard lock(mu_); }
  cv_.notify_all();
}

int PlanningThread::WaitFor(int k) {
  Await([&] {
    return ready_.load(std::memory_order_acquire) >= k || done_.load(std::memory_order_acquire);
  });
  const int ready = ready_.load(std::memory_order_acquire);
  if (ready < k && error_) std::rethrow_exception(error_);
  return ready;
}

void PlanningThread::Finish() {
  if (!running_) return;
  Await([&] { return done_.load(std::memory_order_acquire); });
  running_ = false;
  if (error_) std::rethrow_exception(std::exchange(error_, nullptr));
}

void PlanningThread::Loop() {
  for (;;) {
    std::function<void()> job;
    {
      std::unique_lock lock(mu_);
      cv_.wait(lock, [&] { return stop_ || job_; });
      if (!job_) return;  // stop_, and no job left
      job = std::move(job_);
      job_ = nullptr;
    }
    const double start = ThisThreadCpuSeconds();
    try {
      job();
    } catch (...) {
      error_ = std::current_exception();
    }
    cpu_seconds_ += ThisThreadCpuSeconds() - start;
    done_.store(true, std::memory_order_release);
    { std::lock_guard lock(mu_); }
    cv_.notify_all();
  }
}

}  // namespace ddq
