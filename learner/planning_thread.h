// A second learner thread for Deep Dyna-Q (learner.planning_thread, docs/SCALING.md): during a
// Learn call it runs the world-model updates and imagines the planning batches while the calling
// thread makes the direct Q updates, and hands each batch over as soon as it is ready. One job
// per Learn call, started and finished inside the call, so nothing crosses a call and a
// checkpoint between calls sees a quiet agent.
//
// The thread is made once and sleeps between jobs. Progress is a count the job raises with
// Publish; the caller waits for a count with WaitFor. Both spin for a few microseconds before
// they block, because a job is about a millisecond and a futex round trip would be a visible
// share of it.
#pragma once

#include <atomic>
#include <condition_variable>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>

namespace ddq {

class PlanningThread {
 public:
  PlanningThread();
  ~PlanningThread();  // finishes a running job, then stops and joins the thread
  PlanningThread(const PlanningThread&) = delete;
  PlanningThread& operator=(const PlanningThread&) = delete;

  // Runs `job` on the thread; the previous job must have been Finish()ed.
  void Start(std::function<void()> job);
  // From inside the job: `ready` steps (planning batches) are now complete.
  void Publish(int ready);
  // Blocks until at least `k` steps are published or the job has ended; returns the count
  // published. Rethrows what the job threw.
  int WaitFor(int k);
  // Blocks until the job has returned; rethrows what it threw. A no-op without a job.
  void Finish();
  // CPU time this thread spent inside jobs, summed over finished jobs.
  double cpu_seconds() const { return cpu_seconds_; }

 private:
  void Loop();
  // Spins briefly, then sleeps on cv_, until pred() holds.
  template <class Pred>
  void Await(Pred pred);

  std::mutex mu_;
  std::condition_variable cv_;
  std::function<void()> job_;     // guarded by mu_
  bool stop_ = false;             // guarded by mu_
  std::atomic<int> ready_{0};     // steps published by the running job
  std::atomic<bool> done_{true};  // the last job has returned
  bool running_ = false;          // the caller's view: Start without Finish yet
  std::exception_ptr error_;      // written by the job before done_, read after it
  double cpu_seconds_ = 0;        // written by the thread before done_, read after it
  std::thread thread_;            // last: starts after the members it uses
};

}  // namespace ddq
