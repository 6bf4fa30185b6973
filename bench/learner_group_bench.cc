#include "bench/learner_group_bench.h"

#include <algorithm>
#include <chrono>
#include <thread>

#include "bench/learner_bench.h"
#include "core/group/mpi_group.h"
#include "learner/dyna_q.h"

namespace ddq::bench {
namespace {

using Clock = std::chrono::steady_clock;

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// A fresh agent on 20,000 transitions of random play, past the model's warm-up.
std::unique_ptr<DynaQAgent> Agent(const DdqConfig& cfg, uint64_t seed) {
  auto a = std::make_unique<DynaQAgent>(cfg.arena, cfg.learner, seed);
  FillReplay(cfg.arena, *a, 20000, seed);
  if (a->model()) a->model()->set_updates(uint64_t(cfg.learner.model_warmup_updates));
  return a;
}

// `calls` Learn calls; seconds taken.
double Time(DynaQAgent& a, int64_t calls) {
  const auto t0 = Clock::now();
  for (int64_t k = 0; k < calls; ++k) a.LearnAfter(100000);
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

}  // namespace

nlohmann::json RunLearnerGroupBench(DdqConfig cfg, const LearnerGroupBenchOptions& opts,
                                    const std::atomic<bool>* stop) {
  MpiGroup group(stop, 600.0);
  const int p = group.size(), rank = group.rank();
  if (p < 2) throw std::runtime_error("ddq bench learner-group needs 2 or more MPI ranks");
  cfg.learner.planning_thread = false;  // a group refuses it (its collectives would interleave)
  const uint64_t seed = cfg.run.seed + uint64_t(rank);
  DdqConfig half = cfg;
  half.learner.batch_size /= p;
  half.learner.model_batch_size /= p;
  // Rank 0's single-learner figures; the others wait for it in a sleeping barrier.
  std::vector<double> p1, halves, pp;
  std::vector<int64_t> calls = {0};
  std::unique_ptr<DynaQAgent> solo, member;
  if (rank == 0) {
    solo = Agent(cfg, seed);
    auto small = Agent(half, seed);
    // The number of calls that takes about `seconds` alone, for every timed run.
    const auto t0 = Clock::now();
    int64_t n = 0;
    while (std::chrono::duration<double>(Clock::now() - t0).count() < 0.3) {
      solo->LearnAfter(100000);
      ++n;
    }
    calls[0] = std::max<int64_t>(16, int64_t(double(n) / 0.3 * opts.seconds));
    for (int r = 0; r < opts.repeats; ++r) {
      p1.push_back(double(calls[0]) / Time(*solo, calls[0]));
      halves.push_back(double(calls[0]) / Time(*small, calls[0]));
    }
  }
  group.Max(calls);
  member = Agent(cfg, seed);
  member->set_group(&group);
  const uint64_t collectives0 = group.collectives();
  const double waited0 = group.collective_seconds();
  for (int r = 0; r < opts.repeats; ++r) {
    group.Barrier();
    const auto t0 = Clock::now();
    for (int64_t k = 0; k < calls[0]; ++k) member->LearnAfter(100000);
    group.Barrier();
    pp.push_back(double(calls[0]) / std::chrono::duration<double>(Clock::now() - t0).count());
  }
  // Collectives of the timed calls only: every Learn call's updates, none of the barriers.
  const uint64_t made = group.collectives() - collectives0 - uint64_t(2 * opts.repeats);
  const double in_collectives = group.collective_seconds() - waited0;
  if (rank != 0) return nullptr;
  const double rate1 = Median(p1), rate_half = Median(halves), rate_p = Median(pp);
  const double total_calls = double(calls[0] * opts.repeats);
  std::string rate_key = "learn_calls_per_second_p", runs_key = "p";
  rate_key += std::to_string(p);
  runs_key += std::to_string(p);
  runs_key += "_runs";
  return {{"ranks", p},
          {"learn_calls_per_run", calls[0]},
          {"repeats", opts.repeats},
          {"batch_size", cfg.learner.batch_size},
          {"model_batch_size", cfg.learner.model_batch_size},
          {"planning_steps", cfg.learner.planning_steps},
          {"learn_calls_per_second_p1", rate1},
          {"learn_calls_per_second_half_batch", rate_half},
          {rate_key, rate_p},
          {"p1_runs", p1},
          {runs_key, pp},
          {"speedup", rate_p / rate1},
          {"ideal_speedup", rate_half / rate1},
          {"target_speedup", 1.7},
          {"collectives_per_learn_call", double(made) / total_calls},
          {"collective_us_mean", 1e6 * in_collectives / std::max<double>(1.0, double(made))},
          {"collective_share_of_call", in_collectives / (total_calls / rate_p)},
          {"hardware_threads", int(std::thread::hardware_concurrency())}};
}

}  // namespace ddq::bench
