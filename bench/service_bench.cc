#include "bench/service_bench.h"

#include <spdlog/spdlog.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "bench/bench_util.h"
#include "core/base/parallel.h"
#include "core/dds/dds.h"
#include "core/dds/wire_check.h"
#include "learner/service/flow_control.h"
#include "learner/trainer.h"
#include "supervisor/launcher.h"
#include "trainingPubSubTypes.h"

namespace ddq::bench {
namespace {

namespace fs = std::filesystem;
using cli::Launcher;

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
  // The bench's status reader joins without DDS Security; so does the run it measures, on its
  // loopback-only domain (ddq train would otherwise make a PKI and encrypt, since 2026-12-20, and
  // the reader would hear nothing).
  if (cfg.dds.security_dir.empty()) cfg.dds.allow_insecure = true;
  ScratchDir scratch("service" + std::to_string(actors));
  const std::string config = scratch.path + "/bench.yaml";
  std::ofstream(config) << ConfigToYaml(cfg);
  dds::Participant participant(cfg.dds, "ddq-bench-service");
  dds::Reader<wire::LearnerStatus, wire::LearnerStatusPubSubType> status(
      participant, dds::kStatusTopic, dds::Channel::kStatus);
  Launcher launcher("bench service", 45.0);  // seconds from SIGTERM to SIGKILL
  const pid_t train =
      launcher.Start("ddq train",
                     {"ddq", "train", "--config", config, "--out", scratch.path + "/run",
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
      if (launcher.Reap())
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
  launcher.Stop();
  const int st = launcher.children().front().status;
  if (!failure.empty()) throw std::runtime_error("bench service: " + failure);
  // 143: stopped by our SIGTERM, as intended; anything else is a failure worth showing.
  if (!(WIFEXITED(st) && (WEXITSTATUS(st) == 143 || WEXITSTATUS(st) == 0)))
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
  // Measure on the thread that runs the trainer (it reads that thread's CPU clock, plus the
  // learner's planning thread's).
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
            trainer_.agent().learn_cpu_seconds(),
            ThisThreadCpuSeconds() + trainer_.agent().planning_thread_cpu_seconds()};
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

// How many actor cores one learner core keeps busy at the run's samples-per-insert ratio: the
// CPU an actor needs to produce an environment step over the CPU the learner (all of its
// threads: Learn, ingest, DDS) spends on consuming one. The actor's side is the synchronous
// trainer's work outside Learn (stepping the arenas, acting), measured in the same run: an
// actor in the service, throttled by the learner, also burns CPU in DDS resends while it waits,
// which is not what producing a step costs, so its measured CPU would overstate the figure.
double ActorCoresPerLearnerCore(const ServiceRun& r, const SyncRun& s) {
  if (r.learner_cores <= 0 || r.steps_per_second <= 0) return 0.0;
  const double learner_us_per_step = 1e6 * r.learner_cores / r.steps_per_second;
  return s.other_us_per_step / learner_us_per_step;
}

}  // namespace

std::optional<nlohmann::json> RunServiceBench(DdqConfig cfg, const ServiceBenchOptions& opts,
                                              const std::atomic<bool>* stop) {
  UseLocalDomain(&cfg, opts.domain);
  cfg.train.episodes = 2000000000;  // never finishes inside the bench
  spdlog::info("bench service: synchronous trainer, {} arenas, 3 windows of {:.0f} s",
               cfg.run.arenas, opts.seconds);
  SyncMeter meter(cfg, stop);
  meter.Warm(opts.warmup);
  std::vector<SyncRun> windows;
  // False when a signal cut the window short.
  auto sync_window = [&] {
    windows.push_back(meter.Measure(opts.seconds));
    if (stop->load()) return false;
    const SyncRun& w = windows.back();
    spdlog::info(
        "bench service: synchronous trainer: {:.0f} steps/s on {:.2f} cores; Learn {:.3f} ms a "
        "call; "
        "per step {:.1f} us learning, {:.1f} us the rest",
        w.steps_per_second, w.cores, w.learn_ms_per_call, w.learn_us_per_step, w.other_us_per_step);
    return true;
  };
  if (!sync_window()) return std::nullopt;
  const ServiceRun one = MeasureService(cfg, 1, opts.domain, opts.warmup, opts.seconds, stop);
  if (stop->load()) return std::nullopt;
  if (!sync_window()) return std::nullopt;
  const ServiceRun two = MeasureService(cfg, 2, opts.domain + 1, opts.warmup, opts.seconds, stop);
  if (stop->load()) return std::nullopt;
  if (!sync_window()) return std::nullopt;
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
  return nlohmann::json{
      {"actor_cores_per_learner_core", ActorCoresPerLearnerCore(one, sync_one)},
      {"actor_cores_per_learner_core_2_actors", ActorCoresPerLearnerCore(two, sync_two)},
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
      {"configured_samples_per_insert", FlowControl(cfg).target_samples_per_insert()},
      {"service_1_actor", run_json(one)},
      {"service_2_actors", run_json(two)},
      {"arenas_per_actor", cfg.run.arenas},
      {"hardware_threads", std::thread::hardware_concurrency()},
      {"seconds", opts.seconds},
  };
}

}  // namespace ddq::bench
