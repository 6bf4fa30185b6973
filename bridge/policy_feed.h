// Where the bridge's policy comes from (docs/BRIDGE.md): a snapshot file, a model server URL
// (re-checked every bridge.policy_poll_seconds when it names latest or best), or the training
// domain's live ddq/weights. Every feed hands over only a policy that passed validation: the
// snapshot's envelope, config and tensor shapes (ParsePolicy), or the weights sample's checks,
// and finite parameters. The bridge swaps a new one in between decision steps.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "bridge/fleet_control.h"
#include "core/config/run_config.h"
#include "core/nn/nn.h"
#include "core/policy/policy.h"

namespace ddq {

class PolicyFeed {
 public:
  virtual ~PolicyFeed() = default;
  // A newer validated policy, once; nullopt when there is none. Never blocks.
  virtual std::optional<PolicyUpdate> Poll() = 0;
  // Policies refused by validation so far.
  virtual uint64_t rejected() const { return 0; }
  // Where the policies come from, for the status topic and logs.
  virtual std::string source() const = 0;
};

// A policy loaded once (a file, or one download), as an update: `bytes_sha256` names it.
PolicyUpdate ToUpdate(const LoadedPolicy& p, const std::string& bytes_sha256);

// Hands over one policy, once.
class FixedPolicyFeed : public PolicyFeed {
 public:
  FixedPolicyFeed(PolicyUpdate update, std::string source);
  std::optional<PolicyUpdate> Poll() override;
  std::string source() const override { return source_; }

 private:
  std::optional<PolicyUpdate> update_;
  std::string source_;
};

// A snapshot file: loaded and verified now. Throws SnapshotError / ConfigError naming it.
std::unique_ptr<PolicyFeed> FilePolicyFeed(const std::string& path);

// A model server URL (SERVER, or SERVER/v1/snapshots/ID). The first policy is fetched now
// (throws when it cannot be); with latest or best and poll_seconds > 0 a thread re-checks the
// id's SHA-256 and fetches, verifies and hands over each new snapshot.
class ServerPolicyFeed : public PolicyFeed {
 public:
  ServerPolicyFeed(const std::string& url, const std::string& token, double poll_seconds);
  ~ServerPolicyFeed() override;
  std::optional<PolicyUpdate> Poll() override;
  uint64_t rejected() const override { return rejected_; }
  std::string source() const override { return url_; }

 private:
  void Watch(double poll_seconds);
  std::string url_, server_, id_, token_, sha_;
  std::mutex mu_;
  std::optional<PolicyUpdate> pending_;
  std::atomic<uint64_t> rejected_{0};
  std::atomic<bool> stop_{false};
  std::thread watcher_;
};

// The training run's ddq/weights on `training` (its domain, its profile), for a Q-network of
// `cfg`'s shape acting in `cfg`'s arena: the newest valid sample, newer than the last.
std::unique_ptr<PolicyFeed> LivePolicyFeed(const DdqConfig& cfg, const DdsDef& training);

}  // namespace ddq
