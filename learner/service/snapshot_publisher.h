// The learner's side of the model server (docs/MODEL_SERVER.md): every snapshot the learner
// writes into its run folder (snapshots/, one per eval point, and final.ddq) is pushed over HTTP
// with the push token, from a thread of its own, so training never waits on the server. The run
// folder is the queue: a push that fails (the server is down or restarting) is retried with
// backoff until it lands, and a learner that starts (or resumes) pushes every snapshot already
// in the folder, which the server's content addressing turns into no-ops for those it has.
#pragma once

#include <atomic>
#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

namespace ddq {

class SnapshotPublisher {
 public:
  // `url`: the server ("http://127.0.0.1:8470"); `token`: its push token (may be empty);
  // `ca_cert_file`: for https, the CA to trust (empty: the system's).
  SnapshotPublisher(std::string url, std::string token, std::string ca_cert_file = "");
  // Gives the queue up to `flush_seconds` (Stop) and joins the thread.
  ~SnapshotPublisher();

  // Queues the snapshot file at `path` (read when it is pushed).
  void Publish(const std::string& path);
  // Waits up to `seconds` for the queue to empty, then stops the thread. What is left stays in
  // the run folder for the next start to push.
  void Stop(double seconds);

  uint64_t pushed() const { return pushed_; }
  uint64_t failures() const { return failures_; }
  size_t pending() const;

 private:
  void Loop();

  std::string url_, token_, ca_cert_file_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::string> queue_;
  bool stopping_ = false;
  bool busy_ = false;
  std::atomic<uint64_t> pushed_{0}, failures_{0};
  std::thread thread_;
};

}  // namespace ddq
