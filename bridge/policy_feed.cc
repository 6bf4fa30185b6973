#include "bridge/policy_feed.h"

#include <spdlog/spdlog.h>

#include <chrono>

#include "bridge/bridge_core.h"
#include "core/dds/roles_dds.h"
#include "core/io/files.h"
#include "core/io/sha256.h"
#include "core/policy/q_policy.h"
#include "model_server/client.h"

namespace ddq {

PolicyUpdate ToUpdate(const LoadedPolicy& p, const std::string& bytes_sha256) {
  if (!AllFinite(p.q))
    throw SnapshotError("policy " + bytes_sha256, "its Q-network has a non-finite parameter");
  return {std::make_shared<const nn::Mlp>(p.q), p.config.arena, p.snapshot.version(), bytes_sha256};
}

FixedPolicyFeed::FixedPolicyFeed(PolicyUpdate update, std::string source)
    : update_(std::move(update)), source_(std::move(source)) {}

std::optional<PolicyUpdate> FixedPolicyFeed::Poll() {
  std::optional<PolicyUpdate> out;
  out.swap(update_);
  return out;
}

std::unique_ptr<PolicyFeed> FilePolicyFeed(const std::string& path) {
  const std::string bytes = ReadFileBounded(path, 1ull << 30);
  const LoadedPolicy p = ParsePolicy(bytes, path);
  return std::make_unique<FixedPolicyFeed>(ToUpdate(p, ToHex(Sha256(bytes))), path);
}

ServerPolicyFeed::ServerPolicyFeed(const std::string& url, const std::string& token,
                                   double poll_seconds)
    : url_(url), token_(token) {
  std::tie(server_, id_) = SplitSnapshotUrl(url);
  ClientOptions o;
  o.token = token_;
  ModelClient client(server_, o);
  const std::string bytes = client.Fetch(id_);
  sha_ = ToHex(Sha256(bytes));
  pending_ = ToUpdate(ParsePolicy(bytes, server_ + "/v1/snapshots/" + id_), sha_);
  if (poll_seconds > 0 && (id_ == "latest" || id_ == "best"))
    watcher_ = std::thread([this, poll_seconds] { Watch(poll_seconds); });
}

ServerPolicyFeed::~ServerPolicyFeed() {
  stop_ = true;
  if (watcher_.joinable()) watcher_.join();
}

std::optional<PolicyUpdate> ServerPolicyFeed::Poll() {
  std::lock_guard<std::mutex> lock(mu_);
  std::optional<PolicyUpdate> out;
  out.swap(pending_);
  return out;
}

void ServerPolicyFeed::Watch(double poll_seconds) {
  ClientOptions o;
  o.token = token_;
  o.timeout_seconds = std::min(10.0, std::max(1.0, poll_seconds));
  ModelClient client(server_, o);
  auto next = std::chrono::steady_clock::now();
  while (!stop_) {
    next += std::chrono::milliseconds(int64_t(poll_seconds * 1000));
    while (!stop_ && std::chrono::steady_clock::now() < next)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (stop_) break;
    try {
      const std::string sha = client.Meta(id_).value("sha256", "");
      if (sha.empty() || sha == sha_) continue;
      // By its SHA-256, so a newer `latest` pushed meanwhile cannot swap the bytes under us.
      const std::string bytes = client.Fetch(sha);
      PolicyUpdate u;
      try {
        u = ToUpdate(ParsePolicy(bytes, server_ + "/v1/snapshots/" + sha), sha);
      } catch (const std::exception& e) {
        ++rejected_;
        spdlog::warn("bridge: refused the model server's {} ({}): {}", id_, sha, e.what());
        sha_ = sha;  // do not fetch the same bad bytes again
        continue;
      }
      sha_ = sha;
      spdlog::info("bridge: the model server's {} is now version {} ({})", id_, u.version, sha);
      std::lock_guard<std::mutex> lock(mu_);
      pending_ = std::move(u);
    } catch (const std::exception& e) {
      spdlog::warn("bridge: cannot check {} for a new policy: {}", url_, e.what());
    }
  }
}

namespace {

class LiveFeed : public PolicyFeed {
 public:
  LiveFeed(const DdqConfig& cfg, const DdsDef& training)
      : cfg_(cfg),
        participant_(training, "ddq-bridge-weights"),
        source_(participant_, QLayerSizes(cfg.learner, cfg.arena.NumActions()), "bridge",
                cfg.service),
        name_("live:ddq/weights@domain" + std::to_string(training.domain)) {}
  std::optional<PolicyUpdate> Poll() override {
    if (!source_.Update() || !source_.weights()) return std::nullopt;
    if (!AllFinite(*source_.weights())) {
      ++non_finite_;
      spdlog::warn("bridge: refused live weights version {}: a non-finite parameter",
                   source_.version());
      return std::nullopt;
    }
    return PolicyUpdate{std::make_shared<const nn::Mlp>(*source_.weights()), cfg_.arena,
                        source_.version(), ""};
  }
  uint64_t rejected() const override { return source_.rejected() + non_finite_; }
  std::string source() const override { return name_; }

 private:
  DdqConfig cfg_;
  dds::Participant participant_;
  DdsWeightSource source_;
  std::string name_;
  uint64_t non_finite_ = 0;
};

}  // namespace

std::unique_ptr<PolicyFeed> LivePolicyFeed(const DdqConfig& cfg, const DdsDef& training) {
  return std::make_unique<LiveFeed>(cfg, training);
}

}  // namespace ddq
