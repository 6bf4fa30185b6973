// ddq bench ingest | broadcast | service: the distributed service's figures (docs/SCALING.md).
//   ingest     the learner's ingest path (take, CheckTransitionBatch, replay insert) fed by
//              synthetic publishers at full speed: transitions accepted into replay per second
//   broadcast  weight-broadcast latency: publish -> actors validated and swapped in
//   service    environment steps/s of `ddq train` with 1 and 2 actors, against SyncTrainer
// Every participant uses the local profile (shared memory + 127.0.0.1) on a domain of its own
// (60-69), so a bench never talks to a test or a real run.
#include <fcntl.h>
#include <spdlog/spdlog.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <numeric>
#include <sstream>
#include <thread>

#include "core/base/parallel.h"
#include "core/base/rng.h"
#include "core/dds/dds.h"
#include "core/dds/wire_check.h"
#include "core/policy/q_policy.h"
#include "core/sim/layout.h"
#include "deploy/cli.h"
#include "deploy/process.h"
#include "deploy/signals.h"
#include "learner/replay.h"
#include "learner/service/service.h"
#include "learner/trainer.h"
#include "trainingPubSubTypes.h"

namespace ddq::cli {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// The bench's own DDS domain, always on the local profile (nothing leaves the machine).
void UseLocalDomain(DdqConfig* cfg, int domain) {
  if (domain < 60 || domain > 69)
    throw ConfigError("--domain " + std::to_string(domain) + " must be in [60, 69]");
  cfg->dds.profile = DdsProfile::kLocal;
  cfg->dds.domain = domain;
}

// A scratch directory removed when it goes out of scope.
struct ScratchDir {
  explicit ScratchDir(const std::string& tag) {
    path = (fs::temp_directory_path() / ("ddq-bench-" + tag + "-" + std::to_string(getpid())))
               .string();
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~ScratchDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  std::string path;
};

// Sleeps up to `seconds`, in small steps, returning early (false) when `stop` is raised.
bool SleepUnless(double seconds, const std::atomic<bool>* stop) {
  const auto end = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                      std::chrono::duration<double>(seconds));
  while (Clock::now() < end) {
    if (stop && stop->load()) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

double ProcessCpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const double pos = q * double(v.size() - 1);
  const size_t lo = size_t(pos), hi = std::min(v.size() - 1, lo + 1);
  return v[lo] + (v[hi] - v[lo]) * (pos - double(lo));
}

// --- bench ingest ---

// A valid batch of `n` transitions shaped like an actor's: one layout per arena-step (3
// transitions), real generated layouts, observations and rewards in their usual ranges.
wire::TransitionBatch SyntheticBatch(const DdqConfig& cfg, int n, uint32_t actor, uint64_t seed) {
  Rng rng(seed);
  wire::TransitionBatch b;
  b.actor_id(actor);
  b.count(uint32_t(n));
  const int layouts = (n + kNumRobots - 1) / kNumRobots;
  std::vector<std::array<Obb, kNumBoxes + kNumObstacles>> pool;
  for (int k = 0; k < 8; ++k)
    pool.push_back(StaticRects(GenerateLayout(cfg.arena, MixSeed(seed, 0xB47Cu, uint64_t(k)))));
  for (int l = 0; l < layouts; ++l)
    AppendRects(pool[size_t(l) % pool.size()].data(), kNumBoxes + kNumObstacles, &b.rects());
  b.obs().resize(size_t(n) * kObsDim);
  b.next_obs().resize(size_t(n) * kObsDim);
  for (float& x : b.obs()) x = float(rng.Uniform() * 2 - 1);
  for (float& x : b.next_obs()) x = float(rng.Uniform() * 2 - 1);
  for (int k = 0; k < n; ++k) {
    b.action().push_back(int32_t(rng.Below(cfg.arena.NumActions())));
    b.reward().push_back(float(rng.Uniform() - 0.5));
    b.terminal().push_back(0);
    b.layout().push_back(uint16_t(k / kNumRobots));
  }
  return b;
}

struct PublisherResult {
  uint64_t sent = 0, blocked = 0;
  double write_seconds = 0, write_max_seconds = 0;  // time spent inside Write
  std::string error;
};

// One synthetic actor: its own participant, the learner's current policy version, then batches
// as fast as the reliable KEEP_ALL flow control lets them through, until `stop` or `max_batches`.
void RunPublisher(const DdqConfig& cfg, int id, int n, uint64_t max_batches,
                  const std::atomic<bool>* go, const std::atomic<bool>* stop,
                  std::atomic<int>* ready, PublisherResult* out) {
  try {
    dds::Participant p(cfg.dds, "ddq-bench-publisher-" + std::to_string(id));
    dds::Writer<wire::TransitionBatch, wire::TransitionBatchPubSubType> writer(
        p, dds::kTransitionsTopic, dds::Channel::kTransitions, cfg.service.history_depth);
    dds::Reader<wire::Weights, wire::WeightsPubSubType> weights(p, dds::kWeightsTopic,
                                                                dds::Channel::kWeights, 8);
    wire::TransitionBatch batch =
        SyntheticBatch(cfg, n, uint32_t(id), MixSeed(cfg.run.seed, 0x1A9E57u, uint64_t(id)));
    // The learner's newest version: batches acted on an unknown version are dropped as stale.
    wire::Weights w;
    bool have = false;
    const auto t0 = Clock::now();
    while (!have && !stop->load() && Seconds(t0, Clock::now()) < 20) {
      weights.Wait(0.05);
      while (weights.Take(&w)) have = true;
    }
    while (have && writer.matched() == 0 && !stop->load() && Seconds(t0, Clock::now()) < 20)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    if (!have || writer.matched() == 0)
      throw std::runtime_error("no learner on the bench domain after 20 s");
    batch.policy_version(w.version());
    ready->fetch_add(1);
    while (!go->load() && !stop->load()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    // Like an actor's Send: a write that flow control refused is retried with the same batch.
    for (uint64_t seq = 0; seq < max_batches && !stop->load();) {
      batch.batch_seq(seq);
      const auto w0 = Clock::now();
      const bool ok = writer.Write(batch);
      const double took = Seconds(w0, Clock::now());
      out->write_seconds += took;
      out->write_max_seconds = std::max(out->write_max_seconds, took);
      if (ok) {
        ++out->sent;
        ++seq;
      } else {
        ++out->blocked;  // flow control stayed full for max_blocking_time: the learner is slow
        if (writer.matched() == 0) break;
      }
    }
  } catch (const std::exception& e) {
    out->error = e.what();
    ready->fetch_add(1);
  }
}

struct StatusPoint {
  Clock::time_point t;
  uint64_t inserted = 0, received = 0, invalid = 0, stale = 0, lost = 0;
  double learner_cpu = 0;  // CPU seconds of the learner's thread
};

void RegisterBenchIngest(CLI::App* bench) {
  auto* cmd = bench->add_subcommand(
      "ingest",
      "learner ingest (take, validate, replay insert) from synthetic publishers at full speed");
  auto opts = std::make_shared<ConfigOptions>();
  auto seconds = std::make_shared<double>(5.0);
  auto publishers = std::make_shared<int>(2);
  // Full speed: big batches and a deep window. Actor-sized batches (96) are limited by the
  // reliable protocol's round trips over an 8-deep window, not by the learner (docs/SCALING.md).
  auto batch = std::make_shared<int>(1024);
  auto depth = std::make_shared<int>(32);
  auto domain = std::make_shared<int>(61);
  AddConfigOptions(cmd, opts.get());
  cmd->add_option("--seconds", *seconds, "measured seconds (after 0.5 s of warm-up)")
      ->check(CLI::Range(0.5, 120.0));
  cmd->add_option("--publishers", *publishers,
                  "synthetic publishers (threads, one participant each)")
      ->check(CLI::Range(1, 16));
  cmd->add_option("--batch", *batch, "transitions per TransitionBatch")
      ->check(CLI::Range(1, 65535));
  cmd->add_option("--depth", *depth, "flow-control window in batches (service.history_depth)")
      ->check(CLI::Range(1, 1024));
  cmd->add_option("--domain", *domain, "DDS domain of the bench (60-69)")
      ->check(CLI::Range(60, 69));
  cmd->callback([opts, seconds, publishers, batch, depth, domain] {
    DdqConfig cfg = Load(*opts);
    UseLocalDomain(&cfg, *domain);
    cfg.service.history_depth = *depth;
    // The real learner with learning disabled: replay never reaches learning_starts, so every
    // batch is ingested as it comes (no samples-per-insert gating) and nothing is trained.
    cfg.learner.learning_starts =
        std::max(cfg.learner.learning_starts, cfg.learner.replay_capacity + 1);
    cfg.train.episodes = 2000000000;
    cfg.train.checkpoint_replay = false;
    cfg.service.checkpoint_seconds = 0;
    cfg.service.idle_exit_seconds = 0;
    cfg.service.status_seconds = 0.05;
    const auto* signal_stop = InstallStopSignals();
    const double warmup = 0.5;
    ScratchDir scratch("ingest");
    ServiceLearner learner(cfg, scratch.path + "/learner");

    std::mutex mu;
    std::vector<StatusPoint> points;
    std::atomic<bool> stop_learner{false}, stop_publishers{false}, go{false};
    std::atomic<int> ready{0};
    std::string learner_error;
    std::thread learner_thread([&] {
      try {
        learner.Run(&stop_learner, [&](const wire::LearnerStatus& s) {
          const std::lock_guard<std::mutex> lock(mu);
          points.push_back({Clock::now(), s.transitions_inserted(), s.batches_received(),
                            s.batches_invalid(), s.batches_stale(), s.batches_lost(),
                            ThisThreadCpuSeconds()});  // the callback runs on the learner thread
        });
      } catch (const std::exception& e) {
        learner_error = e.what();
        stop_publishers = true;
      }
    });
    std::vector<PublisherResult> results(static_cast<size_t>(*publishers));
    std::vector<std::thread> threads;
    // Bounded in count too: no publisher sends more than 20 M transitions per second measured.
    const uint64_t max_batches = uint64_t((warmup + *seconds) * 2e7 / *batch) + 1;
    for (int i = 0; i < *publishers; ++i)
      threads.emplace_back(RunPublisher, std::cref(cfg), i, *batch, max_batches, &go,
                           &stop_publishers, &ready, &results[size_t(i)]);
    while (ready.load() < *publishers && !signal_stop->load())
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    go = true;
    SleepUnless(warmup, signal_stop);
    const auto measure_start = Clock::now();
    const double cpu0 = ProcessCpuSeconds();
    SleepUnless(*seconds, signal_stop);
    const auto measure_end = Clock::now();
    const double cpu1 = ProcessCpuSeconds();
    stop_publishers = true;
    for (auto& t : threads) t.join();
    stop_learner = true;
    learner_thread.join();
    if (!learner_error.empty())
      throw std::runtime_error("bench ingest: learner failed: " + learner_error);
    for (const PublisherResult& r : results)
      if (!r.error.empty()) throw std::runtime_error("bench ingest: publisher failed: " + r.error);
    if (signal_stop->load()) throw StoppedBySignal();

    // The window: the first status sample at or after the warm-up, the last before the stop.
    const StatusPoint* a = nullptr;
    const StatusPoint* b = nullptr;
    for (const StatusPoint& p : points) {
      if (!a && p.t >= measure_start) a = &p;
      if (p.t <= measure_end) b = &p;
    }
    if (!a || !b || b->t <= a->t)
      throw std::runtime_error("bench ingest: too few learner status samples");
    const double dt = Seconds(a->t, b->t);
    const double tps = double(b->inserted - a->inserted) / dt;
    const double bps = double(b->received - a->received) / dt;
    const double learner_cores = (b->learner_cpu - a->learner_cpu) / dt;

    // The per-batch cost of validation and of the replay insert alone, on one sample batch.
    const wire::TransitionBatch sample = SyntheticBatch(cfg, *batch, 0, 7);
    const int reps = std::max(50, 2000000 / *batch);
    std::string why;
    auto t0 = Clock::now();
    for (int r = 0; r < reps; ++r) why = CheckTransitionBatch(sample, cfg.arena.NumActions());
    const double check_ns = 1e9 * Seconds(t0, Clock::now()) / reps;
    if (!why.empty()) throw std::runtime_error("bench ingest: synthetic batch is invalid: " + why);
    ReplayBuffer replay(cfg.learner.replay_capacity);
    StaticRectSet rects{};
    for (int r = 0; r < kNumBoxes + kNumObstacles; ++r)
      rects[size_t(r)] = RectAt(sample.rects(), size_t(r));
    t0 = Clock::now();
    for (int r = 0; r < reps; ++r)
      for (size_t k = 0; k < sample.count(); ++k)
        replay.Add(&sample.obs()[k * kObsDim], sample.action()[k], sample.reward()[k],
                   &sample.next_obs()[k * kObsDim], false, rects);
    const double insert_ns = 1e9 * Seconds(t0, Clock::now()) / reps;

    uint64_t sent = 0, blocked = 0;
    double write_seconds = 0, write_max = 0;
    for (const PublisherResult& r : results) {
      sent += r.sent, blocked += r.blocked;
      write_seconds += r.write_seconds, write_max = std::max(write_max, r.write_max_seconds);
    }
    const StatusPoint& last = points.back();
    nlohmann::json j = {
        {"transitions_per_second", tps},
        {"batches_per_second", bps},
        {"batch", *batch},
        {"publishers", *publishers},
        {"seconds", dt},
        {"batches_sent", sent},
        {"writes_blocked", blocked},
        {"publisher_write_seconds", write_seconds},
        {"publisher_write_max_ms", 1e3 * write_max},
        {"batches_received", last.received},
        {"batches_invalid", last.invalid},
        {"batches_stale", last.stale},
        {"batches_lost", last.lost},
        {"learner_thread_cores", learner_cores},
        {"process_cores", (cpu1 - cpu0) / Seconds(measure_start, measure_end)},
        {"validate_us_per_batch", check_ns / 1e3},
        {"replay_insert_us_per_batch", insert_ns / 1e3},
        // Share of the learner thread's CPU time that validation and the insert alone take.
        {"validation_share", learner_cores > 0 ? check_ns * bps / 1e9 / learner_cores : 0.0},
        {"insert_share", learner_cores > 0 ? insert_ns * bps / 1e9 / learner_cores : 0.0},
        {"bytes_per_batch",
         sizeof(float) * (sample.obs().size() + sample.next_obs().size() + sample.reward().size() +
                          sample.rects().size() + sample.action().size()) +
             sample.terminal().size() + 2 * sample.layout().size()},
        {"domain", cfg.dds.domain},
    };
    PrintMetrics(j, opts->json);
  });
}

// --- bench broadcast ---

struct ReceiverResult {
  std::vector<double> latency_ms, load_ms;  // write -> swapped in; take -> swapped in
  std::vector<int> late_versions;           // versions that arrived more than 5 ms after write
  std::vector<std::pair<int64_t, int64_t>> spans;  // every delivery's (write, swapped-in) times, ns
  uint64_t received = 0, rejected = 0;
  std::string error;
};

void RegisterBenchBroadcast(CLI::App* bench) {
  auto* cmd = bench->add_subcommand(
      "broadcast", "weight-broadcast latency: publish -> actors validated and swapped in");
  auto opts = std::make_shared<ConfigOptions>();
  auto samples = std::make_shared<int>(200);
  auto actors = std::make_shared<int>(2);
  auto interval_ms = std::make_shared<double>(20.0);
  auto domain = std::make_shared<int>(62);
  AddConfigOptions(cmd, opts.get());
  cmd->add_option("--samples", *samples, "weight samples measured (after 5 warm-up ones)")
      ->check(CLI::Range(1, 100000));
  cmd->add_option("--actors", *actors, "receivers (threads, one participant each)")
      ->check(CLI::Range(1, 32));
  cmd->add_option("--interval-ms", *interval_ms, "milliseconds between publications")
      ->check(CLI::Range(1.0, 1000.0));
  cmd->add_option("--domain", *domain, "DDS domain of the bench (60-69)")
      ->check(CLI::Range(60, 69));
  cmd->callback([opts, samples, actors, interval_ms, domain] {
    DdqConfig cfg = Load(*opts);
    UseLocalDomain(&cfg, *domain);
    const auto* signal_stop = InstallStopSignals();
    const std::vector<int> sizes = QLayerSizes(cfg.learner, cfg.arena.NumActions());
    constexpr int kWarmup = 5;
    const int total = kWarmup + *samples;
    // Write times (steady_clock ns) by version 1..total.
    std::vector<std::atomic<int64_t>> written(size_t(total) + 1);
    for (auto& w : written) w = 0;
    std::atomic<bool> stop{false};
    std::atomic<int> ready{0};
    std::vector<ReceiverResult> results(static_cast<size_t>(*actors));
    auto receiver = [&](int id) {
      ReceiverResult& r = results[size_t(id)];
      try {
        dds::Participant p(cfg.dds, "ddq-bench-receiver-" + std::to_string(id));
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
        if (ready.load() < *actors) ready.fetch_add(1);
      }
    };
    static_assert(std::is_same_v<Clock::duration, std::chrono::nanoseconds>);
    std::vector<double> prep_us, write_ms, probe_over_ms;
    std::vector<std::pair<int64_t, int64_t>> stalls;  // (start, end) ns of the probe's late sleeps
    {
      dds::Participant p(cfg.dds, "ddq-bench-weights");
      dds::Writer<wire::Weights, wire::WeightsPubSubType> writer(p, dds::kWeightsTopic,
                                                                 dds::Channel::kWeights);
      std::vector<std::thread> threads;
      for (int i = 0; i < *actors; ++i) threads.emplace_back(receiver, i);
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
      while ((ready.load() < *actors || writer.matched() < *actors) && !signal_stop->load() &&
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
        written[size_t(v)].store(Clock::now().time_since_epoch().count(),
                                 std::memory_order_release);
        const auto w0 = Clock::now();
        writer.Write(w);
        if (v > kWarmup) write_ms.push_back(1e3 * Seconds(w0, Clock::now()));
        SleepUnless(*interval_ms / 1e3, signal_stop);
      }
      // Receivers have a second to take the last sample.
      SleepUnless(1.0, signal_stop);
      stop = true;
      for (auto& t : threads) t.join();
    }
    for (const ReceiverResult& r : results)
      if (!r.error.empty())
        throw std::runtime_error("bench broadcast: receiver failed: " + r.error);
    if (signal_stop->load()) throw StoppedBySignal();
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
    for (const auto& [v, n] : late_at) late_everywhere += n == *actors ? 1 : 0;
    size_t late = 0, late_in_stall = 0;
    std::vector<double> clear;  // latencies of deliveries no host stall overlapped
    for (const ReceiverResult& r : results)
      for (const auto& [w0, w1] : r.spans) {
        const bool in_stall = std::any_of(stalls.begin(), stalls.end(), [&](const auto& st) {
          return st.first < w1 && w0 < st.second;
        });
        const double ms = 1e-6 * double(w1 - w0);
        if (!in_stall) clear.push_back(ms);
        if (ms > 5.0) ++late, late_in_stall += in_stall ? 1 : 0;
      }
    size_t stalls_over_5ms = 0;
    for (double o : probe_over_ms) stalls_over_5ms += o > 5.0 ? 1 : 0;
    nlohmann::json j = {
        {"p50_ms", Percentile(all, 0.5)},
        {"late_versions", late_at.size()},
        {"late_at_every_receiver", late_everywhere},
        {"late_deliveries", late},
        {"late_during_host_stall", late_in_stall},
        {"p99_ms_outside_host_stalls", Percentile(clear, 0.99)},
        {"deliveries_outside_host_stalls", clear.size()},
        {"host_sleep_overshoot_p99_ms", Percentile(probe_over_ms, 0.99)},
        {"host_sleep_overshoot_max_ms",
         probe_over_ms.empty() ? 0.0
                               : *std::max_element(probe_over_ms.begin(), probe_over_ms.end())},
        {"host_stalls_over_5ms", stalls_over_5ms},
        {"p99_ms", Percentile(all, 0.99)},
        {"max_ms", all.empty() ? 0.0 : *std::max_element(all.begin(), all.end())},
        {"mean_ms",
         all.empty() ? 0.0 : std::accumulate(all.begin(), all.end(), 0.0) / double(all.size())},
        {"count", all.size()},
        {"expected", size_t(*samples) * size_t(*actors)},
        {"received_incl_warmup", received},
        {"rejected", rejected},
        {"validate_and_load_p50_ms", Percentile(load, 0.5)},
        {"publish_prep_p50_us", Percentile(prep_us, 0.5)},
        // How long write() itself took: a late delivery that starts here is the writer's.
        {"write_p99_ms", Percentile(write_ms, 0.99)},
        {"write_max_ms",
         write_ms.empty() ? 0.0 : *std::max_element(write_ms.begin(), write_ms.end())},
        {"actors", *actors},
        {"interval_ms", *interval_ms},
        {"layer_sizes", sizes},
        {"domain", cfg.dds.domain},
    };
    PrintMetrics(j, opts->json);
  });
}

// --- bench service ---

// utime + stime (seconds) and ppid of a process from /proc; false when it is gone.
bool ProcStat(pid_t pid, double* cpu, pid_t* ppid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/stat");
  std::string text;
  if (!std::getline(f, text)) return false;
  const size_t close = text.rfind(')');
  if (close == std::string::npos) return false;
  std::istringstream in(text.substr(close + 2));
  std::string state;
  long long parent = 0, skip = 0, utime = 0, stime = 0;
  in >> state >> parent;
  for (int k = 0; k < 9; ++k) in >> skip;  // pgrp .. cmajflt
  in >> utime >> stime;
  if (!in) return false;
  *cpu = double(utime + stime) / double(sysconf(_SC_CLK_TCK));
  *ppid = pid_t(parent);
  return true;
}

std::string Cmdline(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/cmdline");
  std::string s((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  std::replace(s.begin(), s.end(), '\0', ' ');
  return s;
}

// CPU seconds of the `ddq train` tree (the launcher and its children), by role.
struct TreeCpu {
  double launcher = 0, learner = 0, actors = 0;
  double total() const { return launcher + learner + actors; }
};
TreeCpu TrainTreeCpu(pid_t train) {
  TreeCpu t;
  pid_t ppid = 0;
  ProcStat(train, &t.launcher, &ppid);
  for (const auto& e : fs::directory_iterator("/proc")) {
    const std::string name = e.path().filename().string();
    if (name.empty() || !std::all_of(name.begin(), name.end(), ::isdigit)) continue;
    const pid_t pid = pid_t(std::stol(name));
    double cpu = 0;
    if (!ProcStat(pid, &cpu, &ppid) || ppid != train) continue;
    (Cmdline(pid).find(" learner ") != std::string::npos ? t.learner : t.actors) += cpu;
  }
  return t;
}

// SIGTERM, then SIGKILL after `grace` seconds; returns the wait status.
int StopChild(pid_t pid, double grace) {
  kill(pid, SIGTERM);
  const auto t0 = Clock::now();
  int st = 0;
  while (waitpid(pid, &st, WNOHANG) != pid) {
    if (Seconds(t0, Clock::now()) > grace) {
      spdlog::warn("bench service: ddq train (pid {}) did not stop in {:.0f} s; killing it", pid,
                   grace);
      kill(pid, SIGKILL);
      waitpid(pid, &st, 0);
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return st;
}

struct ServiceRun {
  double steps_per_second = 0, cores = 0, learner_cores = 0, actor_cores = 0;
  double q_updates_per_second = 0, direct_updates_per_second = 0, model_updates_per_second = 0;
  double samples_per_insert = 0, policy_lag_mean = 0, seconds = 0;
  uint64_t batches_stale = 0, batches_lost = 0, actors_seen = 0;
  // Where the CPU goes, in microseconds per environment (arena) step: the learner thread inside
  // Learn and outside it, the learner's other (DDS) threads, and the actors.
  double learn_ms_per_call = 0, learn_us_per_step = 0, learner_thread_other_us_per_step = 0;
  double learner_other_threads_us_per_step = 0, actor_us_per_step = 0;
};

// `ddq train` with `actors` actors: environment steps accepted into the learner's replay per
// second over `seconds`, after `warmup` seconds of learning.
ServiceRun MeasureService(const DdqConfig& base, int actors, int domain, double warmup,
                          double seconds, const std::atomic<bool>* stop) {
  DdqConfig cfg = base;
  UseLocalDomain(&cfg, domain);
  ScratchDir scratch("service" + std::to_string(actors));
  const std::string config = scratch.path + "/bench.yaml";
  std::ofstream(config) << ConfigToYaml(cfg);
  dds::Participant participant(cfg.dds, "ddq-bench-service");
  dds::Reader<wire::LearnerStatus, wire::LearnerStatusPubSubType> status(
      participant, dds::kStatusTopic, dds::Channel::kStatus);
  const pid_t train = SpawnSelf({"ddq", "train", "--config", config, "--out", scratch.path + "/run",
                                 "--actors", std::to_string(actors), "--fresh", "--json"},
                                scratch.path + "/train.json", scratch.path + "/train.log");
  spdlog::info("bench service: ddq train with {} actor(s) (pid {}) on DDS domain {}", actors, train,
               domain);
  ServiceRun r;
  std::string failure;
  try {
    wire::LearnerStatus last;
    bool have = false;
    auto poll = [&] {
      status.Wait(0.05);
      wire::LearnerStatus s;
      while (status.Take(&s))
        if (CheckLearnerStatus(s).empty()) last = s, have = true;
      int st = 0;
      if (waitpid(train, &st, WNOHANG) == train)
        throw std::runtime_error("ddq train ended early; see its log in " + scratch.path);
    };
    const auto t0 = Clock::now();
    // Learning has started: the learner has run its first Q updates.
    while (!stop->load() &&
           !(have && last.state() == wire::LEARNER_TRAINING && last.q_updates() > 0)) {
      poll();
      if (Seconds(t0, Clock::now()) > 60)
        throw std::runtime_error("no learning status from ddq train after 60 s");
    }
    const auto warm_end = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                             std::chrono::duration<double>(warmup));
    while (!stop->load() && Clock::now() < warm_end) poll();
    const wire::LearnerStatus a = last;
    const TreeCpu cpu_a = TrainTreeCpu(train);
    const auto ta = Clock::now();
    const auto end =
        ta + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
    while (!stop->load() && Clock::now() < end) poll();
    const wire::LearnerStatus b = last;
    const TreeCpu cpu_b = TrainTreeCpu(train);
    const double wall = Seconds(ta, Clock::now());
    const double dt = b.wall_seconds() - a.wall_seconds();
    if (!stop->load()) {
      if (dt <= 0) throw std::runtime_error("the learner's status did not advance");
      const double direct =
          double((b.q_updates() - b.planning_updates()) - (a.q_updates() - a.planning_updates()));
      const double inserted = double(b.transitions_inserted() - a.transitions_inserted());
      r.seconds = dt;
      r.steps_per_second = inserted / kNumRobots / dt;
      r.q_updates_per_second = double(b.q_updates() - a.q_updates()) / dt;
      r.direct_updates_per_second = direct / dt;
      r.model_updates_per_second = double(b.model_updates() - a.model_updates()) / dt;
      r.samples_per_insert = inserted > 0 ? direct * cfg.learner.batch_size / inserted : 0.0;
      r.policy_lag_mean = b.policy_lag_mean();
      r.batches_stale = b.batches_stale() - a.batches_stale();
      r.batches_lost = b.batches_lost() - a.batches_lost();
      r.actors_seen = b.actors_seen();
      r.cores = (cpu_b.total() - cpu_a.total()) / wall;
      r.learner_cores = (cpu_b.learner - cpu_a.learner) / wall;
      r.actor_cores = (cpu_b.actors - cpu_a.actors) / wall;
      const double steps = inserted / kNumRobots;
      const double learn = b.learn_cpu_seconds() - a.learn_cpu_seconds();
      const double thread = b.thread_cpu_seconds() - a.thread_cpu_seconds();
      if (b.learn_calls() > a.learn_calls())
        r.learn_ms_per_call = 1e3 * learn / double(b.learn_calls() - a.learn_calls());
      if (steps > 0) {
        r.learn_us_per_step = 1e6 * learn / steps;
        r.learner_thread_other_us_per_step = 1e6 * (thread - learn) / steps;
        // The process's CPU over the wall window, less its learner thread's over the status
        // window (the two windows differ by under a status period).
        r.learner_other_threads_us_per_step =
            1e6 * std::max(0.0, (cpu_b.learner - cpu_a.learner) - thread) / steps;
        r.actor_us_per_step = 1e6 * (cpu_b.actors - cpu_a.actors) / steps;
      }
    }
  } catch (const std::exception& e) {
    failure = e.what();
  }
  const int st = StopChild(train, 45.0);
  if (!failure.empty()) throw std::runtime_error("bench service: " + failure);
  // 130: stopped by our SIGTERM, as intended; anything else is a failure worth showing.
  if (!(WIFEXITED(st) && (WEXITSTATUS(st) == 130 || WEXITSTATUS(st) == 0)))
    spdlog::warn("bench service: ddq train with {} actor(s) ended oddly (status {:#x})", actors,
                 st);
  return r;
}

struct SyncRun {
  double steps_per_second = 0, cores = 0, q_updates_per_second = 0;
  // CPU per environment (arena) step inside Learn and outside it (the arenas, acting, replay).
  double learn_ms_per_call = 0, learn_us_per_step = 0, other_us_per_step = 0;
};

// The synchronous trainer, measured in windows of `seconds` on one trainer that keeps learning
// between them. The windows go between the service runs: this VM's speed drifts by up to 10%
// over a minute (docs/SCALING.md, pass 11), so a service run is set against the mean of the
// windows either side of it.
class SyncMeter {
 public:
  // Measure on the thread that runs the trainer (it reads that thread's CPU clock).
  SyncMeter(const DdqConfig& cfg, const std::atomic<bool>* stop)
      : cfg_(cfg), trainer_(cfg, ""), stop_(stop) {}
  void Warm(double seconds) { RunFor(seconds); }
  SyncRun Measure(double seconds) {
    const SyncAgentCounts a = Counts();
    const auto t0 = Clock::now();
    RunFor(seconds);
    const double dt = Seconds(t0, Clock::now());
    const SyncAgentCounts b = Counts();
    SyncRun r;
    const double steps = double(b.steps - a.steps) * cfg_.run.arenas;
    const double learn = b.learn_cpu - a.learn_cpu;
    r.steps_per_second = steps / dt;
    r.q_updates_per_second = double(b.updates - a.updates) / dt;
    r.cores = (b.cpu - a.cpu) / dt;
    if (b.learn_calls > a.learn_calls)
      r.learn_ms_per_call = 1e3 * learn / double(b.learn_calls - a.learn_calls);
    if (steps > 0) {
      r.learn_us_per_step = 1e6 * learn / steps;
      r.other_us_per_step = 1e6 * (b.cpu - a.cpu - learn) / steps;
    }
    return r;
  }

 private:
  struct SyncAgentCounts {
    uint64_t steps, updates, learn_calls;
    double learn_cpu, cpu;
  };
  SyncAgentCounts Counts() {
    return {trainer_.env_steps(), trainer_.agent().q().updates(), trainer_.agent().learn_calls(),
            trainer_.agent().learn_cpu_seconds(), ThisThreadCpuSeconds()};
  }
  // Runs the trainer (stopping at its next episode boundary) for `s` seconds, or until a signal.
  void RunFor(double s) {
    std::atomic<bool> flag{false};
    std::thread timer([&] {
      SleepUnless(s, stop_);
      flag = true;
    });
    trainer_.Run(&flag, {});
    timer.join();
  }

  DdqConfig cfg_;
  SyncTrainer trainer_;
  const std::atomic<bool>* stop_;
};

// The mean of equally long windows.
SyncRun MeanOf(const std::vector<SyncRun>& w) {
  SyncRun m;
  for (const SyncRun& r : w) {
    m.steps_per_second += r.steps_per_second / double(w.size());
    m.cores += r.cores / double(w.size());
    m.q_updates_per_second += r.q_updates_per_second / double(w.size());
    m.learn_ms_per_call += r.learn_ms_per_call / double(w.size());
    m.learn_us_per_step += r.learn_us_per_step / double(w.size());
    m.other_us_per_step += r.other_us_per_step / double(w.size());
  }
  return m;
}

// Per core, the service against the synchronous trainer: as measured, and as it would be if a
// Learn call cost the same in both (it is the same code; what differs is the machine's speed
// between the windows). The second is the service's own overhead: what it spends per step
// outside Learn (the actors, ingest, DDS threads, the launcher) against the synchronous
// trainer's stepping and acting.
struct PerCore {
  double measured = 0, same_learn_cost = 0, overhead_us_per_step = 0;
};
PerCore ComparePerCore(const ServiceRun& r, const SyncRun& s) {
  PerCore p;
  if (r.cores <= 0 || r.steps_per_second <= 0 || s.cores <= 0 || s.steps_per_second <= 0) return p;
  const double service_us = 1e6 * r.cores / r.steps_per_second,
               sync_us = 1e6 * s.cores / s.steps_per_second;
  p.measured = sync_us / service_us;
  p.overhead_us_per_step = service_us - r.learn_us_per_step;
  p.same_learn_cost = sync_us / (s.learn_us_per_step + p.overhead_us_per_step);
  return p;
}

void RegisterBenchService(CLI::App* bench) {
  auto* cmd = bench->add_subcommand(
      "service", "environment steps/s of ddq train (1 and 2 actors) vs the synchronous trainer");
  auto opts = std::make_shared<ConfigOptions>();
  auto seconds = std::make_shared<double>(10.0);
  auto warmup = std::make_shared<double>(3.0);
  auto domain = std::make_shared<int>(63);
  AddConfigOptions(cmd, opts.get());
  cmd->add_option("--seconds", *seconds, "measured seconds per configuration")
      ->check(CLI::Range(1.0, 600.0));
  cmd->add_option("--warmup", *warmup, "seconds of learning before each measurement")
      ->check(CLI::Range(0.0, 600.0));
  cmd->add_option("--domain", *domain,
                  "DDS domain of the 1-actor run (the 2-actor run uses the next; 60-68)")
      ->check(CLI::Range(60, 68));
  cmd->callback([opts, seconds, warmup, domain] {
    DdqConfig cfg = Load(*opts);
    UseLocalDomain(&cfg, *domain);
    cfg.train.episodes = 2000000000;  // never finishes inside the bench
    const auto* stop = InstallStopSignals();
    spdlog::info("bench service: synchronous trainer, {} arenas, 3 windows of {:.0f} s",
                 cfg.run.arenas, *seconds);
    SyncMeter meter(cfg, stop);
    meter.Warm(*warmup);
    std::vector<SyncRun> windows;
    auto sync_window = [&] {
      windows.push_back(meter.Measure(*seconds));
      if (stop->load()) throw StoppedBySignal();
      const SyncRun& w = windows.back();
      spdlog::info(
          "bench service: synchronous trainer: {:.0f} steps/s on {:.2f} cores; Learn {:.3f} ms a "
          "call; "
          "per step {:.1f} us learning, {:.1f} us the rest",
          w.steps_per_second, w.cores, w.learn_ms_per_call, w.learn_us_per_step,
          w.other_us_per_step);
    };
    sync_window();
    const ServiceRun one = MeasureService(cfg, 1, *domain, *warmup, *seconds, stop);
    if (stop->load()) throw StoppedBySignal();
    sync_window();
    const ServiceRun two = MeasureService(cfg, 2, *domain + 1, *warmup, *seconds, stop);
    if (stop->load()) throw StoppedBySignal();
    sync_window();
    const SyncRun sync = MeanOf(windows);
    const SyncRun sync_one = MeanOf({windows[0], windows[1]}),
                  sync_two = MeanOf({windows[1], windows[2]});
    const PerCore pc_one = ComparePerCore(one, sync_one), pc_two = ComparePerCore(two, sync_two);
    nlohmann::json window_json = nlohmann::json::array();
    for (const SyncRun& w : windows)
      window_json.push_back(
          {{"steps_per_second", w.steps_per_second}, {"learn_ms_per_call", w.learn_ms_per_call}});
    auto run_json = [](const ServiceRun& r) {
      return nlohmann::json{
          {"steps_per_second", r.steps_per_second},
          {"cores", r.cores},
          {"learner_cores", r.learner_cores},
          {"actor_cores", r.actor_cores},
          {"steps_per_core_second", r.cores > 0 ? r.steps_per_second / r.cores : 0.0},
          {"q_updates_per_second", r.q_updates_per_second},
          {"direct_updates_per_second", r.direct_updates_per_second},
          {"model_updates_per_second", r.model_updates_per_second},
          {"samples_per_insert", r.samples_per_insert},
          {"policy_lag_mean", r.policy_lag_mean},
          {"batches_stale", r.batches_stale},
          {"batches_lost", r.batches_lost},
          {"actors_seen", r.actors_seen},
          {"learn_ms_per_call", r.learn_ms_per_call},
          {"learn_us_per_step", r.learn_us_per_step},
          {"learner_thread_other_us_per_step", r.learner_thread_other_us_per_step},
          {"learner_other_threads_us_per_step", r.learner_other_threads_us_per_step},
          {"actor_us_per_step", r.actor_us_per_step},
          {"seconds", r.seconds}};
    };
    const LearnerDef& l = cfg.learner;
    nlohmann::json j = {
        {"sync_steps_per_second", sync.steps_per_second},
        {"service_steps_per_second_1_actor", one.steps_per_second},
        {"service_steps_per_second_2_actors", two.steps_per_second},
        {"ratio_1_actor", one.steps_per_second / sync_one.steps_per_second},
        {"ratio_2_actors", two.steps_per_second / sync_two.steps_per_second},
        {"per_core_ratio_1_actor", pc_one.measured},
        {"per_core_ratio_2_actors", pc_two.measured},
        {"per_core_ratio_1_actor_same_learn_cost", pc_one.same_learn_cost},
        {"per_core_ratio_2_actors_same_learn_cost", pc_two.same_learn_cost},
        {"service_overhead_us_per_step_1_actor", pc_one.overhead_us_per_step},
        {"service_overhead_us_per_step_2_actors", pc_two.overhead_us_per_step},
        {"sync_windows", window_json},
        {"sync_cores", sync.cores},
        {"cores_1_actor", one.cores},
        {"cores_2_actors", two.cores},
        {"sync_steps_per_core_second", sync.cores > 0 ? sync.steps_per_second / sync.cores : 0.0},
        {"sync_q_updates_per_second", sync.q_updates_per_second},
        {"sync_learn_ms_per_call", sync.learn_ms_per_call},
        {"sync_learn_us_per_step", sync.learn_us_per_step},
        {"sync_other_us_per_step", sync.other_us_per_step},
        {"configured_samples_per_insert",
         cfg.service.samples_per_insert > 0
             ? cfg.service.samples_per_insert
             : double(l.updates_per_step * l.batch_size) / double(kNumRobots * cfg.run.arenas)},
        {"service_1_actor", run_json(one)},
        {"service_2_actors", run_json(two)},
        {"arenas_per_actor", cfg.run.arenas},
        {"hardware_threads", std::thread::hardware_concurrency()},
        {"seconds", *seconds},
    };
    PrintMetrics(j, opts->json);
  });
}

}  // namespace

void RegisterServiceBenchCommands(CLI::App* bench) {
  RegisterBenchIngest(bench);
  RegisterBenchBroadcast(bench);
  RegisterBenchService(bench);
}

}  // namespace ddq::cli
