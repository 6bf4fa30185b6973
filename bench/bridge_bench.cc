#include "bench/bridge_bench.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>
#include <thread>

#include "PoseStampedPubSubTypes.h"
#include "TwistPubSubTypes.h"
#include "bench/bench_util.h"
#include "bridge/bridge_node.h"
#include "bridge/field_layout.h"
#include "bridge/policy_feed.h"
#include "core/base/clock.h"
#include "core/base/parallel.h"
#include "core/dds/dds.h"
#include "core/policy/q_policy.h"
#include "core/sim/evaluate.h"
#include "core/sim/layout.h"

namespace ddq::bench {
namespace {

using Clock = std::chrono::steady_clock;

// The camera's side of the benchmark: every robot's pose at `hz`, and every cmd_vel drained.
class BenchCamera {
 public:
  BenchCamera(const DdsDef& ros, const std::vector<Layout>& layouts, int robots)
      : participant_(ros, "ddq-bench-camera"), layouts_(layouts) {
    for (int k = 0; k < robots; ++k) {
      const std::string name = "robot" + std::to_string(k);
      poses_.push_back(std::make_unique<dds::Writer<geometry_msgs::msg::PoseStamped,
                                                    geometry_msgs::msg::PoseStampedPubSubType>>(
          participant_, "rt/" + name + "/pose", dds::Channel::kRos2, 10));
      cmds_.push_back(std::make_unique<
                      dds::Reader<geometry_msgs::msg::Twist, geometry_msgs::msg::TwistPubSubType>>(
          participant_, "rt/" + name + "/cmd_vel", dds::Channel::kRos2, 10));
    }
  }
  // Until the bridge's endpoints are matched (true), or `seconds`.
  bool WaitMatched(double seconds) {
    const auto end = Clock::now() + std::chrono::duration<double>(seconds);
    while (Clock::now() < end) {
      bool all = true;
      for (size_t k = 0; k < poses_.size() && all; ++k)
        all = poses_[k]->matched() > 0 && cmds_[k]->matched() > 0;
      if (all) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return false;
  }
  void Run(double hz, const std::atomic<bool>* stop) {
    const auto period =
        std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / hz));
    auto next = Clock::now();
    std::mt19937 rng(1);
    std::uniform_real_distribution<float> jitter(-0.003f, 0.003f);
    geometry_msgs::msg::PoseStamped p;
    geometry_msgs::msg::Twist t;
    while (!stop->load()) {
      for (size_t k = 0; k < poses_.size(); ++k) {
        const Layout& l = layouts_[(k / kNumRobots) % layouts_.size()];
        const Vec2 s = l.starts[k % kNumRobots];
        p.pose().position().x(s.x + jitter(rng));
        p.pose().position().y(s.y + jitter(rng));
        p.pose().orientation().w(1);
        poses_[k]->Write(p);
      }
      for (auto& c : cmds_)
        while (c->Take(&t)) ++commands_;
      next += period;
      std::this_thread::sleep_until(next);
    }
  }
  uint64_t commands() const { return commands_; }

 private:
  dds::Participant participant_;
  std::vector<Layout> layouts_;
  std::vector<std::unique_ptr<
      dds::Writer<geometry_msgs::msg::PoseStamped, geometry_msgs::msg::PoseStampedPubSubType>>>
      poses_;
  std::vector<
      std::unique_ptr<dds::Reader<geometry_msgs::msg::Twist, geometry_msgs::msg::TwistPubSubType>>>
      cmds_;
  uint64_t commands_ = 0;
};

// One fleet size: the bridge ticking at bridge.command_hz in its own thread for `seconds`.
nlohmann::json Point(const DdqConfig& cfg, const nn::Mlp& q, int teams, double seconds,
                     const std::atomic<bool>* stop) {
  DdsDef ros = cfg.dds;
  std::vector<Layout> layouts;
  BridgeOptions o;
  o.teams = teams;
  o.record_latency = true;
  for (int t = 0; t < teams; ++t) {
    layouts.push_back(GenerateLayout(cfg.arena, EvalSeed(t)));
    o.layouts.push_back(FieldLayoutOf(cfg.arena, layouts.back()));
  }
  PolicyUpdate u{std::make_shared<const nn::Mlp>(q), cfg.arena, 1, ""};
  BridgeNode bridge(cfg, ros, std::make_unique<FixedPolicyFeed>(u, "bench"), o);
  BenchCamera camera(ros, layouts, teams * kNumRobots);
  if (!camera.WaitMatched(30)) throw std::runtime_error("bench bridge: endpoints did not match");
  std::atomic<bool> done{false};
  std::thread cam([&] { camera.Run(cfg.bridge.command_hz, &done); });
  double cpu = 0;
  uint64_t ticks = 0;
  double measured = seconds;
  std::thread run([&] {
    bridge.Run(stop, 0.5);  // warm-up: discovery settles, every team decides
    bridge.TakeLatenciesMs();
    const uint64_t t0 = bridge.counters().ticks;
    const double c0 = ThisThreadCpuSeconds(), w0 = MonotonicSeconds();
    bridge.Run(stop, seconds);  // a signal ends the point early; the figures say how long it ran
    cpu = ThisThreadCpuSeconds() - c0;
    measured = std::max(1e-3, MonotonicSeconds() - w0);
    ticks = bridge.counters().ticks - t0;
  });
  run.join();
  done = true;
  cam.join();
  seconds = measured;
  std::vector<double> lat = bridge.TakeLatenciesMs();
  const double expected = seconds * cfg.bridge.command_hz;
  return {{"robots", teams * kNumRobots},
          {"p50_ms", Percentile(lat, 0.5)},
          {"p99_ms", Percentile(lat, 0.99)},
          {"max_ms", lat.empty() ? 0.0 : *std::max_element(lat.begin(), lat.end())},
          {"samples", lat.size()},
          {"ticks_per_s", ticks / seconds},
          {"tick_rate_held", ticks >= 0.95 * expected},
          {"bridge_thread_cpu", cpu / seconds}};
}

}  // namespace

nlohmann::json RunBridgeBench(const DdqConfig& cfg, const BridgeBenchOptions& opts,
                              const std::atomic<bool>* stop) {
  Rng rng(1);
  const nn::Mlp q(QLayerSizes(cfg.learner, cfg.arena.NumActions()), rng);
  nlohmann::json sweep = nlohmann::json::array();
  int max_robots = 0;
  double projected = 0;
  nlohmann::json first;
  for (int n : opts.robots) {
    if (stop->load()) break;
    const nlohmann::json point = Point(cfg, q, std::max(1, n / kNumRobots), opts.seconds, stop);
    spdlog::info("bench bridge: {} robots: p50 {:.3f} ms, p99 {:.3f} ms, {:.1f} ticks/s",
                 point["robots"].get<int>(), point["p50_ms"].get<double>(),
                 point["p99_ms"].get<double>(), point["ticks_per_s"].get<double>());
    if (first.is_null()) first = point;
    if (point["p99_ms"].get<double>() <= 10 && point["tick_rate_held"].get<bool>()) {
      max_robots = std::max(max_robots, point["robots"].get<int>());
      // A whole core at the largest held size's cost per robot.
      const double cpu = point["bridge_thread_cpu"].get<double>();
      if (cpu > 0) projected = point["robots"].get<int>() / cpu;
    }
    sweep.push_back(point);
  }
  const auto& r = opts.robots;
  return {{"robots", first.value("robots", 0)},
          {"p50_ms", first.value("p50_ms", 0.0)},
          {"p99_ms", first.value("p99_ms", 0.0)},
          {"command_hz", cfg.bridge.command_hz},
          {"max_robots_per_core", max_robots},
          {"robots_per_core_projected", int(projected)},
          {"max_robots_measured", r.empty() ? 0 : *std::max_element(r.begin(), r.end())},
          {"sweep", sweep}};
}

}  // namespace ddq::bench
