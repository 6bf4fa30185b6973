#include "bench/broadcast_bench.h"

#include <algorithm>
#include <map>
#include <numeric>
#include <string>
#include <thread>
#include <type_traits>
#include <utility>
#include <vector>

#include "bench/bench_util.h"
#include "core/base/rng.h"
#include "core/dds/dds.h"
#include "core/dds/wire_check.h"
#include "core/nn/nn.h"
#include "core/policy/q_policy.h"
#include "trainingPubSubTypes.h"

namespace ddq::bench {
namespace {

struct ReceiverResult {
  std::vector<double> latency_ms, load_ms;  // write -> swapped in; take -> swapped in
  std::vector<int> late_versions;           // versions that arrived more than 5 ms after write
  std::vector<std::pair<int64_t, int64_t>> spans;  // every delivery's (write, swapped-in) times, ns
  uint64_t received = 0, rejected = 0;
  std::string error;
};

}  // namespace

std::optional<nlohmann::json> RunBroadcastBench(DdqConfig cfg, const BroadcastBenchOptions& opts,
                                                const std::atomic<bool>* signal_stop) {
  UseLocalDomain(&cfg, opts.domain);
  ScratchDir scratch("broadcast");
  UseSecurity(&cfg, opts.security, scratch.path + "/pki");
  const std::vector<int> sizes = QLayerSizes(cfg.learner, cfg.arena.NumActions());
  constexpr int kWarmup = 5;
  const int total = kWarmup + opts.samples;
  // Write times (steady_clock ns) by version 1..total.
  std::vector<std::atomic<int64_t>> written(size_t(total) + 1);
  for (auto& w : written) w = 0;
  std::atomic<bool> stop{false};
  std::atomic<int> ready{0};
  std::vector<ReceiverResult> results(static_cast<size_t>(opts.actors));
  auto receiver = [&](int id) {
    ReceiverResult& r = results[size_t(id)];
    try {
      dds::Participant p(AsRole(cfg.dds, "actor"), "ddq-bench-receiver-" + std::to_string(id));
      dds::Reader<wire::Weights, wire::WeightsPubSubType> reader(p, dds::kWeightsTopic,
                                                                 dds::Channel::kWeights, 8);
      Rng init{uint64_t(id)};
      nn::Mlp net(sizes, init);
      bool counted = false;
      const auto t0 = Clock::now();
      uint64_t newest = 0;
      wire::Weights w;
      while (!stop.load() && newest < uint64_t(total)) {
        if (!counted && reader.matched() > 0) counted = true, ready.fetch_add(1);
        if (!counted && Seconds(t0, Clock::now()) > 20)
          throw std::runtime_error("no publisher after 20 s");
        // Poll as an actor does between decision steps (8 arenas take ~0.2 ms). Fast DDS
        // 2.9's wait_for_unread_message sometimes sleeps its whole timeout although a
        // sample is there, which would measure the wait, not the delivery.
        std::this_thread::sleep_for(std::chrono::microseconds(100));
        while (reader.Take(&w)) {
          const auto taken = Clock::now();
          if (!CheckWeights(w, net.sizes()).empty()) {
            ++r.rejected;
            continue;
          }
          if (w.version() <= newest || w.version() > uint64_t(total)) continue;
          MlpFromWeights(w, &net);
          const auto swapped = Clock::now();
          newest = w.version();
          ++r.received;
          const int64_t at = written[size_t(newest)].load(std::memory_order_acquire);
          if (newest > uint64_t(kWarmup) && at > 0) {
            r.latency_ms.push_back(1e-6 * double(swapped.time_since_epoch().count() - at));
            r.spans.emplace_back(at, swapped.time_since_epoch().count());
            if (r.latency_ms.back() > 5.0) r.late_versions.push_back(int(newest));
            r.load_ms.push_back(1e3 * Seconds(taken, swapped));
          }
        }
      }
    } catch (const std::exception& e) {
      r.error = e.what();
      if (ready.load() < opts.actors) ready.fetch_add(1);
    }
  };
  static_assert(std::is_same_v<Clock::duration, std::chrono::nanoseconds>);
  std::vector<double> prep_us, write_ms, probe_over_ms;
  std::vector<std::pair<int64_t, int64_t>> stalls;  // (start, end) ns of the probe's late sleeps
  {
    dds::Participant p(AsRole(cfg.dds, "learner"), "ddq-bench-weights");
    dds::Writer<wire::Weights, wire::WeightsPubSubType> writer(p, dds::kWeightsTopic,
                                                               dds::Channel::kWeights);
    std::vector<std::thread> threads;
    for (int i = 0; i < opts.actors; ++i) threads.emplace_back(receiver, i);
    // The machine's own scheduling noise, measured in the same run: a thread that only
    // sleeps 1 ms at a time and notes every wake-up more than 2 ms late. A delivery late
    // across such a stall was held up by the host, not by DDS.
    threads.emplace_back([&] {
      while (!stop.load()) {
        const auto a = Clock::now();
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
        const auto b = Clock::now();
        const double over_ms = 1e3 * Seconds(a, b) - 1.0;
        probe_over_ms.push_back(over_ms);
        if (over_ms > 2.0)
          stalls.emplace_back(a.time_since_epoch().count(), b.time_since_epoch().count());
      }
    });
    const auto t0 = Clock::now();
    while ((ready.load() < opts.actors || writer.matched() < opts.actors) && !signal_stop->load() &&
           Seconds(t0, Clock::now()) < 20)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    std::this_thread::sleep_for(std::chrono::milliseconds(200));  // let discovery settle
    Rng init(99);
    nn::Mlp net(sizes, init);
    wire::Weights w;
    for (int v = 1; v <= total && !signal_stop->load(); ++v) {
      const auto p0 = Clock::now();
      WeightsFromMlp(net, uint64_t(v), uint64_t(v),
                     &w);  // what ServiceLearner::Publish does first
      const auto p1 = Clock::now();
      if (v > kWarmup) prep_us.push_back(1e6 * Seconds(p0, p1));
      written[size_t(v)].store(Clock::now().time_since_epoch().count(), std::memory_order_release);
      const auto w0 = Clock::now();
      writer.Write(w);
      if (v > kWarmup) write_ms.push_back(1e3 * Seconds(w0, Clock::now()));
      SleepUnless(opts.interval_ms / 1e3, signal_stop);
    }
    // Receivers have a second to take the last sample.
    SleepUnless(1.0, signal_stop);
    stop = true;
    for (auto& t : threads) t.join();
  }
  for (const ReceiverResult& r : results)
    if (!r.error.empty()) throw std::runtime_error("bench broadcast: receiver failed: " + r.error);
  if (signal_stop->load()) return std::nullopt;
  std::vector<double> all, load;
  uint64_t received = 0, rejected = 0;
  for (const ReceiverResult& r : results) {
    all.insert(all.end(), r.latency_ms.begin(), r.latency_ms.end());
    load.insert(load.end(), r.load_ms.begin(), r.load_ms.end());
    received += r.received, rejected += r.rejected;
  }
  // A version late at every receiver points at the writer's side; late at one, at a reader.
  std::map<int, int> late_at;
  for (const ReceiverResult& r : results)
    for (int v : r.late_versions) ++late_at[v];
  int late_everywhere = 0;
  for (const auto& [v, n] : late_at) late_everywhere += n == opts.actors ? 1 : 0;
  size_t late = 0, late_in_stall = 0;
  std::vector<double> clear;  // latencies of deliveries no host stall overlapped
  for (const ReceiverResult& r : results)
    for (const auto& [w0, w1] : r.spans) {
      // Copies, not the bindings: clang 14 (clang-tidy) cannot capture a structured binding.
      const bool in_stall = std::any_of(
          stalls.begin(), stalls.end(),
          [w0 = w0, w1 = w1](const auto& st) { return st.first < w1 && w0 < st.second; });
      const double ms = 1e-6 * double(w1 - w0);
      if (!in_stall) clear.push_back(ms);
      if (ms > 5.0) ++late, late_in_stall += in_stall ? 1 : 0;
    }
  size_t stalls_over_5ms = 0;
  for (double o : probe_over_ms) stalls_over_5ms += o > 5.0 ? 1 : 0;
  return nlohmann::json{
      {"p50_ms", Percentile(all, 0.5)},
      {"late_versions", late_at.size()},
      {"late_at_every_receiver", late_everywhere},
      {"late_deliveries", late},
      {"late_during_host_stall", late_in_stall},
      {"p99_ms_outside_host_stalls", Percentile(clear, 0.99)},
      {"deliveries_outside_host_stalls", clear.size()},
      {"host_sleep_overshoot_p99_ms", Percentile(probe_over_ms, 0.99)},
      {"host_sleep_overshoot_max_ms",
       probe_over_ms.empty() ? 0.0 : *std::max_element(probe_over_ms.begin(), probe_over_ms.end())},
      {"host_stalls_over_5ms", stalls_over_5ms},
      {"p99_ms", Percentile(all, 0.99)},
      {"max_ms", all.empty() ? 0.0 : *std::max_element(all.begin(), all.end())},
      {"mean_ms",
       all.empty() ? 0.0 : std::accumulate(all.begin(), all.end(), 0.0) / double(all.size())},
      {"count", all.size()},
      {"expected", size_t(opts.samples) * size_t(opts.actors)},
      {"received_incl_warmup", received},
      {"rejected", rejected},
      {"validate_and_load_p50_ms", Percentile(load, 0.5)},
      {"publish_prep_p50_us", Percentile(prep_us, 0.5)},
      // How long write() itself took: a late delivery that starts here is the writer's.
      {"write_p99_ms", Percentile(write_ms, 0.99)},
      {"write_max_ms",
       write_ms.empty() ? 0.0 : *std::max_element(write_ms.begin(), write_ms.end())},
      {"actors", opts.actors},
      {"interval_ms", opts.interval_ms},
      {"layer_sizes", sizes},
      {"domain", cfg.dds.domain},
      {"security", SecurityName(cfg.dds)},
  };
}

}  // namespace ddq::bench
