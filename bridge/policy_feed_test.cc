// ServerPolicyFeed's watcher against a model server the test scripts on 127.0.0.1: a snapshot
// that fails validation, bytes that fail their checksum, and an outage. Through each the feed
// hands over nothing (so the bridge keeps the policy it has), says why in the log, and takes
// the next good snapshot. The tests wait on effects (versions, counts, log lines), never on time.
#include "bridge/policy_feed.h"

#include <gtest/gtest.h>
#include <spdlog/sinks/base_sink.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <functional>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "core/base/rng.h"
#include "core/io/sha256.h"
#include "core/policy/q_policy.h"
#include "model_server/test_snapshots.h"

// After the project headers (see model_server/server.cc).
#include <httplib.h>

namespace ddq {
namespace {

using nlohmann::json;

// Polls `done` every 10 ms for up to 20 s; true once it holds.
bool WaitFor(const std::function<bool()>& done) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (!done()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

// The default logger's lines while a test runs (the watcher reports through spdlog).
class LogLines : public spdlog::sinks::base_sink<std::mutex> {
 public:
  size_t Count(const std::string& text) {
    std::lock_guard<std::mutex> lock(mutex_);
    size_t n = 0;
    for (const std::string& l : lines_) n += l.find(text) != std::string::npos;
    return n;
  }
  std::string All() {
    std::lock_guard<std::mutex> lock(mutex_);
    std::string all;
    for (const std::string& l : lines_) all += l + "\n";
    return all;
  }

 protected:
  void sink_it_(const spdlog::details::log_msg& msg) override {
    lines_.emplace_back(msg.payload.data(), msg.payload.size());
  }
  void flush_() override {}

 private:
  std::vector<std::string> lines_;
};

// The model server's three routes the feed uses: latest's bytes, latest's entry, and bytes by
// SHA-256. Each sha may be served with other bytes than its own (a body corrupted in transit).
// Stop and Start(port) take it down and bring it back on the same port with the same contents.
class FakeModelServer {
 public:
  ~FakeModelServer() { Stop(); }

  void Start(int port = 0) {
    http_ = std::make_unique<httplib::Server>();
    http_->set_keep_alive_timeout(1);
    http_->Get(R"(/v1/snapshots/latest/meta)",
               [this](const httplib::Request&, httplib::Response& res) {
                 std::lock_guard<std::mutex> lock(mu_);
                 ++meta_requests_;
                 res.set_content(json({{"id", 1}, {"sha256", latest_}}).dump(), "application/json");
               });
    http_->Get(
        R"(/v1/snapshots/([^/]+))", [this](const httplib::Request& req, httplib::Response& res) {
          std::lock_guard<std::mutex> lock(mu_);
          const std::string sha = req.matches[1] == "latest" ? latest_ : req.matches[1].str();
          ++fetches_[sha];
          auto it = bytes_.find(sha);
          if (it == bytes_.end()) {
            res.status = 404;
            return res.set_content(R"({"error":"no snapshot"})", "application/json");
          }
          res.set_header("ETag", "\"" + sha + "\"");
          res.set_content(it->second, "application/octet-stream");
        });
    if (port == 0) {
      port_ = http_->bind_to_any_port("127.0.0.1");
    } else {
      ASSERT_TRUE(http_->bind_to_port("127.0.0.1", port)) << "cannot bind port " << port;
      port_ = port;
    }
    ASSERT_GT(port_, 0);
    thread_ = std::thread([this] { http_->listen_after_bind(); });
    // A stop() before the listening loop has begun is lost, and the join would wait forever.
    ASSERT_TRUE(WaitFor([this] { return http_->is_running(); }));
  }
  // Returns once nothing listens and every connection is closed.
  void Stop() {
    if (!http_) return;
    http_->stop();
    thread_.join();
    http_.reset();
  }

  std::string url() const { return "http://127.0.0.1:" + std::to_string(port_); }
  int port() const { return port_; }
  // `bytes` become latest; `served` (default: the same) are what goes out under their sha.
  std::string SetLatest(const std::string& bytes, const std::string* served = nullptr) {
    const std::string sha = ToHex(Sha256(bytes));
    std::lock_guard<std::mutex> lock(mu_);
    latest_ = sha;
    bytes_[sha] = served ? *served : bytes;
    return sha;
  }
  void Serve(const std::string& sha, const std::string& served) {
    std::lock_guard<std::mutex> lock(mu_);
    bytes_[sha] = served;
  }
  int fetches(const std::string& sha) {
    std::lock_guard<std::mutex> lock(mu_);
    return fetches_[sha];
  }
  int meta_requests() {
    std::lock_guard<std::mutex> lock(mu_);
    return meta_requests_;
  }

 private:
  std::unique_ptr<httplib::Server> http_;
  std::thread thread_;
  int port_ = 0;
  std::mutex mu_;
  std::string latest_;
  std::map<std::string, std::string> bytes_;
  std::map<std::string, int> fetches_;
  int meta_requests_ = 0;
};

// A well-formed snapshot whose Q-network holds a NaN (ParsePolicy refuses it by name).
std::string NonFiniteSnapshot() {
  const DdqConfig cfg = LoadConfig("", {});
  Rng rng(3);
  nn::Mlp q(QLayerSizes(cfg.learner, cfg.arena.NumActions()), rng);
  q.layers()[0].b(0) = std::nanf("");
  return PolicySnapshotBytes(cfg, q, 5);
}

class ServerFeed : public ::testing::Test {
 protected:
  void SetUp() override {
    previous_ = spdlog::default_logger();
    spdlog::set_default_logger(std::make_shared<spdlog::logger>("policy_feed_test", log_));
  }
  void TearDown() override { spdlog::set_default_logger(previous_); }

  // The version the next Poll hands over, once one arrives.
  uint64_t NextVersion(PolicyFeed& feed) {
    std::optional<PolicyUpdate> u;
    EXPECT_TRUE(WaitFor([&] { return bool(u = feed.Poll()); })) << log_->All();
    return u ? u->version : 0;
  }
  // Waits until the watcher has asked for latest's entry `n` more times: it has looked again.
  void WaitForPolls(int n) {
    const int until = server_.meta_requests() + n;
    EXPECT_TRUE(WaitFor([&] { return server_.meta_requests() >= until; })) << log_->All();
  }

  std::shared_ptr<spdlog::logger> previous_;
  std::shared_ptr<LogLines> log_ = std::make_shared<LogLines>();
  FakeModelServer server_;
};

TEST_F(ServerFeed, KeepsItsPolicyThroughBadSnapshotsAndTakesTheNextGoodOne) {
  server_.SetLatest(testing::MakeSnapshot(1, 0.5));
  ASSERT_NO_FATAL_FAILURE(server_.Start());
  ServerPolicyFeed feed(server_.url(), "", 0.02);
  EXPECT_EQ(NextVersion(feed), 1u);

  // Bytes that are no snapshot at all (their checksum is right): refused once, not fetched again.
  const std::string junk = server_.SetLatest(std::string(5000, 'j'));
  ASSERT_TRUE(WaitFor([&] { return feed.rejected() == 1; })) << log_->All();
  EXPECT_EQ(log_->Count("bridge: refused the model server's latest (" + junk + "): "), 1u)
      << log_->All();
  WaitForPolls(3);
  EXPECT_EQ(server_.fetches(junk), 1);
  EXPECT_FALSE(feed.Poll()) << "a refused snapshot was handed over";

  // A snapshot that parses but whose Q-network holds a NaN.
  const std::string nan = server_.SetLatest(NonFiniteSnapshot());
  ASSERT_TRUE(WaitFor([&] { return feed.rejected() == 2; })) << log_->All();
  EXPECT_EQ(log_->Count("(" + nan + "): "), 1u) << log_->All();
  EXPECT_EQ(log_->Count("layer 'q.0.bias' has 1 non-finite value"), 1u) << log_->All();
  EXPECT_FALSE(feed.Poll());

  server_.SetLatest(testing::MakeSnapshot(3, 0.6));
  EXPECT_EQ(NextVersion(feed), 3u);
  EXPECT_EQ(feed.rejected(), 2u);
  EXPECT_EQ(log_->Count("bridge: the model server's latest is now version 3"), 1u);
}

// Bytes that do not hash to their ETag are the transfer's fault, not the snapshot's: the feed
// asks again at the next poll, and takes the snapshot once it arrives intact.
TEST_F(ServerFeed, RetriesABodyThatFailsItsChecksumUntilItArrivesIntact) {
  server_.SetLatest(testing::MakeSnapshot(1, 0.5));
  ASSERT_NO_FATAL_FAILURE(server_.Start());
  ServerPolicyFeed feed(server_.url(), "", 0.02);
  EXPECT_EQ(NextVersion(feed), 1u);

  const std::string good = testing::MakeSnapshot(2, 0.5);
  std::string corrupt = good;
  corrupt[corrupt.size() / 2] ^= 1;
  const std::string sha = server_.SetLatest(good, &corrupt);
  ASSERT_TRUE(WaitFor([&] { return server_.fetches(sha) >= 2; })) << log_->All();
  EXPECT_GE(log_->Count("bridge: cannot check " + server_.url() + " for a new policy: " +
                        server_.url() + ": snapshot " + sha + ": checksum mismatch"),
            1u)
      << log_->All();
  EXPECT_FALSE(feed.Poll());
  EXPECT_EQ(feed.rejected(), 0u);

  server_.Serve(sha, good);
  EXPECT_EQ(NextVersion(feed), 2u);
}

TEST_F(ServerFeed, KeepsItsPolicyThroughAnOutageAndRecoversAfter) {
  server_.SetLatest(testing::MakeSnapshot(1, 0.5));
  ASSERT_NO_FATAL_FAILURE(server_.Start());
  const int port = server_.port();
  ServerPolicyFeed feed(server_.url(), "", 0.02);
  EXPECT_EQ(NextVersion(feed), 1u);
  WaitForPolls(2);  // the watcher is polling, on a kept-alive connection

  server_.Stop();
  const std::string lost = "bridge: cannot check " + server_.url() +
                           " for a new policy: " + server_.url() +
                           ": snapshot latest: cannot connect (refused or unreachable)";
  ASSERT_TRUE(WaitFor([&] { return log_->Count(lost) >= 3; })) << log_->All();
  EXPECT_FALSE(feed.Poll()) << "the outage handed over a policy";
  EXPECT_EQ(feed.rejected(), 0u);

  server_.SetLatest(testing::MakeSnapshot(2, 0.6));
  ASSERT_NO_FATAL_FAILURE(server_.Start(port));
  EXPECT_EQ(NextVersion(feed), 2u);
  EXPECT_EQ(feed.rejected(), 0u);
  EXPECT_EQ(feed.source(), server_.url());
}

}  // namespace
}  // namespace ddq
