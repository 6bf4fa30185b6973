#include "learner/service/snapshot_publisher.h"

#include <spdlog/spdlog.h>

#include <chrono>

#include "core/io/files.h"
#include "model_server/client.h"

namespace ddq {
namespace {

constexpr uint64_t kMaxSnapshotFileBytes = 256ull << 20;
constexpr double kMaxBackoffSeconds = 10;

}  // namespace

SnapshotPublisher::SnapshotPublisher(std::string url, std::string token, std::string ca_cert_file)
    : url_(std::move(url)), token_(std::move(token)), ca_cert_file_(std::move(ca_cert_file)) {
  ParseServerUrl(url_);  // a bad URL is the caller's error, now rather than at the first push
  thread_ = std::thread([this] { Loop(); });
}

SnapshotPublisher::~SnapshotPublisher() { Stop(5.0); }

void SnapshotPublisher::Publish(const std::string& path) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (stopping_) return;
    queue_.push_back(path);
  }
  cv_.notify_all();
}

size_t SnapshotPublisher::pending() const {
  std::lock_guard<std::mutex> lock(mu_);
  return queue_.size() + (busy_ ? 1 : 0);
}

void SnapshotPublisher::Stop(double seconds) {
  {
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait_for(lock, std::chrono::duration<double>(seconds),
                 [&] { return queue_.empty() && !busy_; });
    stopping_ = true;
    if (!queue_.empty())
      spdlog::warn(
          "learner: {} snapshot(s) not pushed to {}; they stay in the run folder and are pushed "
          "when the learner next starts",
          queue_.size(), url_);
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void SnapshotPublisher::Loop() {
  ClientOptions options;
  options.token = token_;
  options.ca_cert_file = ca_cert_file_;
  options.timeout_seconds = 5;
  double backoff = 0.5;
  bool outage_reported = false;
  while (true) {
    std::string path;
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
      if (stopping_) return;
      path = queue_.front();
      busy_ = true;
    }
    bool done = true;  // pushed, or refused for good: either way it leaves the queue
    try {
      const std::string bytes = ReadFileBounded(path, kMaxSnapshotFileBytes);
      ModelClient client(url_, options);
      const auto j = client.Push(bytes);
      ++pushed_;
      spdlog::debug("learner: pushed {} as snapshot {}", path, j.value("id", uint64_t(0)));
      if (outage_reported) spdlog::info("learner: the model server at {} is back", url_);
      outage_reported = false;
      backoff = 0.5;
    } catch (const ModelServerError& e) {
      ++failures_;
      if (e.status() == 0 || e.status() >= 500) {
        done = false;  // unreachable or failing: keep it, try again
        if (!outage_reported)
          spdlog::warn(
              "learner: cannot push to the model server ({}); training goes on, and the "
              "snapshots are pushed when it is back",
              e.what());
        outage_reported = true;
      } else {
        spdlog::error("learner: the model server refused {}: {}", path, e.what());
      }
    } catch (const std::exception& e) {
      ++failures_;
      spdlog::error("learner: cannot push {}: {}", path, e.what());
    }
    std::unique_lock<std::mutex> lock(mu_);
    busy_ = false;
    if (done) {
      queue_.pop_front();
      cv_.notify_all();
      continue;
    }
    cv_.notify_all();
    cv_.wait_for(lock, std::chrono::duration<double>(backoff), [&] { return stopping_; });
    backoff = std::min(kMaxBackoffSeconds, backoff * 2);
  }
}

}  // namespace ddq
