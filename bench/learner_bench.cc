#include "bench/learner_bench.h"

#include <chrono>

#include "core/base/rng.h"
#include "core/nn/gemm.h"
#include "core/observation/observation.h"
#include "core/sim/vec_arena.h"
#include "learner/dyna_q.h"

namespace ddq::bench {
namespace {

using Clock = std::chrono::steady_clock;

template <class Fn>
double Rate(double seconds, Fn&& fn) {
  int64_t n = 0;
  const auto t0 = Clock::now();
  double elapsed = 0;
  while (elapsed < seconds) {
    for (int k = 0; k < 16; ++k) fn();
    n += 16;
    elapsed = std::chrono::duration<double>(Clock::now() - t0).count();
  }
  return double(n) / elapsed;
}

}  // namespace

void FillReplay(const ArenaDef& d, DynaQAgent& agent, int n, uint64_t seed) {
  VecArena vec(d, 8, seed, 1);
  Rng rng(seed);
  std::vector<int> act(8 * kNumRobots);
  VecStep out;
  while (agent.replay().size() < n) {
    const std::vector<float> obs = vec.observations();
    std::vector<StaticRectSet> rects(8);
    for (int i = 0; i < 8; ++i) rects[i] = StaticRects(vec.arena(i).layout());
    for (int& a : act) a = int(rng.Below(d.NumActions()));
    vec.Step(act.data(), &out);
    for (int k = 0; k < 8 * kNumRobots; ++k)
      agent.Remember(&obs[size_t(k) * kObsDim], act[k], out.reward[k],
                     &out.next_obs[size_t(k) * kObsDim], false, rects[k / kNumRobots]);
  }
}

nlohmann::json RunLearnerBench(DdqConfig cfg, const LearnerBenchOptions& opts) {
  cfg.learner.algorithm = Algorithm::kDdq;
  DynaQAgent agent(cfg.arena, cfg.learner, cfg.run.seed);
  FillReplay(cfg.arena, agent, 20000, cfg.run.seed);
  Rng rng(3);
  Batch b64, b256, mb;
  // Q updates: sample excluded, so the figure is the update itself (the configured Q-network,
  // target network, double DQN, Huber, clip, Adam). The reference update is
  // 30 -> 64 -> 9: --set learner.q_layers=1 arena.action_magnitudes=1.
  agent.replay().Sample(64, rng, &b64);
  agent.replay().Sample(256, rng, &b256);
  agent.replay().Sample(cfg.learner.model_batch_size, rng, &mb);
  const double q64 = Rate(opts.seconds, [&] { agent.q().Update(b64); });
  const double q256 = Rate(opts.seconds, [&] { agent.q().Update(b256); });
  const double model = Rate(opts.seconds, [&] { agent.model()->Update(mb); });
  // Imagined transitions: policy action + world-model step (incl. the lidar recompute).
  std::vector<float> starts, next(size_t(64) * kObsDim), rew(64);
  std::vector<StaticRectSet> rects;
  std::vector<int> act(64);
  agent.replay().SampleStates(64, rng, &starts, &rects);
  const double imagine = 64 * Rate(opts.seconds, [&] {
                           agent.q().EpsilonGreedy(starts.data(), 64, 0.1, rng, act.data());
                           agent.model()->Predict(starts.data(), act.data(), rects.data(), 64, rng,
                                                  next.data(), rew.data());
                         });
  // The same for 256 states at once: what batched planning imagines per step at the default
  // (K = 4 batches of 64 imagined states).
  std::vector<float> starts256, next256(size_t(256) * kObsDim), rew256(256);
  std::vector<StaticRectSet> rects256;
  std::vector<int> act256(256);
  agent.replay().SampleStates(256, rng, &starts256, &rects256);
  const double imagine256 =
      256 * Rate(opts.seconds, [&] {
        agent.q().EpsilonGreedy(starts256.data(), 256, 0.1, rng, act256.data());
        agent.model()->Predict(starts256.data(), act256.data(), rects256.data(), 256, rng,
                               next256.data(), rew256.data());
      });
  // The lidar alone, as Predict recomputes it for an imagined state.
  const double lidar = 64 * Rate(opts.seconds, [&] {
                         float out[kNumLidarRays];
                         for (int j = 0; j < 64; ++j)
                           LidarScan(cfg.arena, rects[j], {1.0f + 0.01f * float(j), 1.5f}, out);
                       });
  // Whole Learn calls at the configured ratios (direct, model and K planning updates), past the
  // model's warm-up: the planning batches imagined together and one by one, and with the
  // planning thread. The CPU time per call counts both threads.
  struct LearnRate {
    double per_second, cpu_us_per_call;
  };
  auto learn_calls = [&](bool batched, bool threaded) {
    DdqConfig c = cfg;
    c.learner.batched_planning = batched;
    c.learner.planning_thread = threaded;
    DynaQAgent a(c.arena, c.learner, c.run.seed);
    FillReplay(c.arena, a, 20000, c.run.seed);
    if (a.model()) a.model()->set_updates(uint64_t(c.learner.model_warmup_updates));
    const double rate = Rate(opts.seconds, [&] { a.LearnAfter(100000); });
    return LearnRate{rate, 1e6 * a.learn_cpu_seconds() / double(a.learn_calls())};
  };
  const LearnRate batched = learn_calls(true, false), sequential = learn_calls(false, false),
                  threaded = learn_calls(cfg.learner.batched_planning, true);
  const LearnRate& configured = cfg.learner.planning_thread    ? threaded
                                : cfg.learner.batched_planning ? batched
                                                               : sequential;
  const double gflops = MeasureGemmGflops(256, opts.seconds);
  // One Q update at batch 64 does about 6 multiply-adds per weight per sample: forward of
  // online and target (and online for double DQN) on s', forward on s, backward (2x).
  const double q_params = double(agent.q().q().NumParams());
  const double q_gflops = q64 * 64.0 * q_params * 2.0 * 5.0 / 1e9;
  return {{"q_updates_per_second_b64", q64},
          {"q_updates_per_second_b256", q256},
          {"model_updates_per_second", model},
          {"imagined_per_second", imagine},
          {"imagined_per_second_256", imagine256},
          {"lidar_scans_per_second", lidar},
          {"learn_calls_per_second", configured.per_second},
          {"learn_cpu_us_per_call", configured.cpu_us_per_call},
          {"learn_calls_per_second_batched_planning", batched.per_second},
          {"learn_calls_per_second_sequential_planning", sequential.per_second},
          {"learn_calls_per_second_planning_thread", threaded.per_second},
          {"learn_cpu_us_per_call_planning_thread", threaded.cpu_us_per_call},
          {"learn_cpu_us_per_call_one_thread",
           (cfg.learner.batched_planning ? batched : sequential).cpu_us_per_call},
          {"batch_size", cfg.learner.batch_size},
          {"planning_steps", cfg.learner.planning_steps},
          {"gemm_gflops", gflops},
          {"q_update_gflops_b64", q_gflops},
          {"q_update_fraction_of_gemm", q_gflops / gflops},
          {"q_layer_sizes", agent.q().q().sizes()},
          {"model_batch_size", cfg.learner.model_batch_size},
          {"model", cfg.learner.model}};
}

}  // namespace ddq::bench
