#include "bench/ingest_bench.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "bench/bench_util.h"
#include "core/base/parallel.h"
#include "core/base/rng.h"
#include "core/dds/dds.h"
#include "core/dds/wire_check.h"
#include "core/sim/layout.h"
#include "learner/replay.h"
#include "learner/service/service.h"
#include "trainingPubSubTypes.h"

namespace ddq::bench {
namespace {

// A valid batch of `n` transitions shaped like an actor's: one layout per arena-step (3
// transitions), real generated layouts, observations and rewards in their usual ranges.
wire::TransitionBatch SyntheticBatch(const DdqConfig& cfg, int n, uint32_t actor, uint64_t seed) {
  Rng rng(seed);
  wire::TransitionBatch b;
  b.actor_id(actor);
  b.count(uint32_t(n));
  const int layouts = (n + kNumRobots - 1) / kNumRobots;
  std::vector<std::array<Obb, kNumBoxes + kMaxObstacles>> pool;
  for (int k = 0; k < 8; ++k)
    pool.push_back(StaticRects(GenerateLayout(cfg.arena, MixSeed(seed, 0xB47Cu, uint64_t(k)))));
  for (int l = 0; l < layouts; ++l)
    AppendRects(pool[size_t(l) % pool.size()].data(), kNumBoxes + kMaxObstacles, &b.rects());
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
    dds::Participant p(AsRole(cfg.dds, "actor"), "ddq-bench-publisher-" + std::to_string(id));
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
    batch.run_id(w.run_id());  // the learner takes batches of its own run only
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
  uint64_t inserted = 0, received = 0, invalid = 0, stale = 0, lost = 0, foreign = 0;
  double learner_cpu = 0;  // CPU seconds of the learner's thread
};

}  // namespace

std::optional<nlohmann::json> RunIngestBench(DdqConfig cfg, const IngestBenchOptions& opts,
                                             const std::atomic<bool>* signal_stop) {
  UseLocalDomain(&cfg, opts.domain);
  cfg.service.history_depth = opts.depth;
  // The real learner with learning disabled: replay never reaches learning_starts, so every
  // batch is ingested as it comes (no samples-per-insert gating) and nothing is trained.
  cfg.learner.learning_starts =
      std::max(cfg.learner.learning_starts, cfg.learner.replay_capacity + 1);
  cfg.train.episodes = 2000000000;
  cfg.train.checkpoint_replay = false;
  cfg.service.checkpoint_seconds = 0;
  cfg.service.idle_exit_seconds = 0;
  cfg.service.status_seconds = 0.05;
  const double warmup = 0.5;
  ScratchDir scratch("ingest");
  UseSecurity(&cfg, opts.security, scratch.path + "/pki");
  DdqConfig learner_cfg = cfg;
  learner_cfg.dds = AsRole(cfg.dds, "learner");
  ServiceLearner learner(learner_cfg, scratch.path + "/learner");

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
                          s.batches_foreign(),
                          ThisThreadCpuSeconds()});  // the callback runs on the learner thread
      });
    } catch (const std::exception& e) {
      learner_error = e.what();
      stop_publishers = true;
    }
  });
  std::vector<PublisherResult> results(static_cast<size_t>(opts.publishers));
  std::vector<std::thread> threads;
  // Bounded in count too: no publisher sends more than 20 M transitions per second measured.
  const uint64_t max_batches = uint64_t((warmup + opts.seconds) * 2e7 / opts.batch) + 1;
  for (int i = 0; i < opts.publishers; ++i)
    threads.emplace_back(RunPublisher, std::cref(cfg), i, opts.batch, max_batches, &go,
                         &stop_publishers, &ready, &results[size_t(i)]);
  while (ready.load() < opts.publishers && !signal_stop->load())
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  go = true;
  SleepUnless(warmup, signal_stop);
  const auto measure_start = Clock::now();
  const double cpu0 = ProcessCpuSeconds();
  SleepUnless(opts.seconds, signal_stop);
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
  if (signal_stop->load()) return std::nullopt;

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
  // A bench that measured nothing says so, with the learner's reasons, rather than print 0/s.
  if (b->inserted == a->inserted)
    throw std::runtime_error(fmt::format(
        "bench ingest: the learner accepted no transition in {:.1f} s ({} batches received: {} "
        "invalid, {} stale, {} lost, {} foreign)",
        dt, b->received, b->invalid, b->stale, b->lost, b->foreign));
  const double bps = double(b->received - a->received) / dt;
  const double learner_cores = (b->learner_cpu - a->learner_cpu) / dt;

  // The per-batch cost of validation and of the replay insert alone, on one sample batch.
  const wire::TransitionBatch sample = SyntheticBatch(cfg, opts.batch, 0, 7);
  const int reps = std::max(50, 2000000 / opts.batch);
  std::string why;
  auto t0 = Clock::now();
  for (int r = 0; r < reps; ++r) why = CheckTransitionBatch(sample, cfg.arena.NumActions());
  const double check_ns = 1e9 * Seconds(t0, Clock::now()) / reps;
  if (!why.empty()) throw std::runtime_error("bench ingest: synthetic batch is invalid: " + why);
  ReplayBuffer replay(cfg.learner.replay_capacity);
  StaticRectSet rects{};
  for (int r = 0; r < kNumBoxes + kMaxObstacles; ++r)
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
  return nlohmann::json{
      {"transitions_per_second", tps},
      {"batches_per_second", bps},
      {"batch", opts.batch},
      {"publishers", opts.publishers},
      {"seconds", dt},
      {"batches_sent", sent},
      {"writes_blocked", blocked},
      {"publisher_write_seconds", write_seconds},
      {"publisher_write_max_ms", 1e3 * write_max},
      {"batches_received", last.received},
      {"batches_invalid", last.invalid},
      {"batches_stale", last.stale},
      {"batches_lost", last.lost},
      {"batches_foreign", last.foreign},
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
      {"security", SecurityName(cfg.dds)},
  };
}

}  // namespace ddq::bench
