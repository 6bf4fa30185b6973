// ddq bench arena | learner | bridge: the single-core figures and the bridge's latency
// (docs/BENCHMARKS.md, docs/BRIDGE.md); the measurements are in bench/.
#include <cstdlib>
#include <memory>
#include <string>

#include "bench/arena_bench.h"
#include "bench/bench_util.h"
#include "bench/bridge_bench.h"
#include "bench/learner_bench.h"
#include "bench/learner_group_bench.h"
#include "cli/cli.h"
#include "cli/signals.h"
#include "core/group/launch.h"
#include "core/group/mpi_group.h"

namespace ddq::cli {
namespace {

void RegisterBenchArena(CLI::App* parent) {
  auto* cmd =
      parent->add_subcommand("arena", "arena decision steps/s on one core vs a raw Box2D loop");
  auto opts = std::make_shared<ConfigOptions>();
  auto b = std::make_shared<bench::ArenaBenchOptions>();
  AddConfigOptions(cmd, opts.get());
  cmd->add_option("--arenas", b->arenas, "arenas in the one thread")->check(CLI::Range(1, 4096));
  cmd->add_option("--decisions", b->decisions, "decision steps per measurement")
      ->check(CLI::Range(1000, 100000000));
  cmd->callback([opts, b] { PrintMetrics(bench::RunArenaBench(Load(*opts), *b), opts->json); });
}

void RegisterBenchLearner(CLI::App* parent) {
  auto* cmd = parent->add_subcommand(
      "learner", "learner update rates on one thread, and this core's GEMM limit");
  auto opts = std::make_shared<ConfigOptions>();
  auto b = std::make_shared<bench::LearnerBenchOptions>();
  AddConfigOptions(cmd, opts.get());
  cmd->add_option("--seconds", b->seconds, "seconds per measurement")
      ->check(CLI::Range(0.05, 600.0));
  cmd->callback([opts, b] { PrintMetrics(bench::RunLearnerBench(Load(*opts), *b), opts->json); });
}

void RegisterBenchLearnerGroup(CLI::App* parent) {
  auto* cmd = parent->add_subcommand(
      "learner-group",
      "Learn calls/s of a learner group of P ranks against one learner, and the speedup");
  struct Args {
    ConfigOptions opts;
    int ranks = 2;
    bench::LearnerGroupBenchOptions bench;
  };
  auto a = std::make_shared<Args>();
  AddConfigOptions(cmd, &a->opts);
  cmd->add_option("--ranks", a->ranks, "group members (MPI ranks) when started without mpirun")
      ->check(CLI::Range(2, 1024));
  cmd->add_option("--seconds", a->bench.seconds, "seconds per measurement")
      ->check(CLI::Range(0.1, 600.0));
  cmd->add_option("--repeats", a->bench.repeats, "runs of each measurement (medians reported)")
      ->check(CLI::Range(1, 100));
  cmd->callback([a] {
    DdqConfig cfg = Load(a->opts);  // a bad flag or config fails here, before mpirun starts
    if (!LaunchedByMpi()) ReexecUnderMpirun(a->ranks);
    const auto* stop = InstallStopSignals();
    const nlohmann::json j = bench::RunLearnerGroupBench(cfg, a->bench, stop);
    if (!j.is_null()) PrintMetrics(j, a->opts.json);
  });
}

void RegisterBenchBridge(CLI::App* parent) {
  auto* cmd = parent->add_subcommand(
      "bridge", "the bridge's pose -> Twist latency, and the robots one bridge core holds");
  struct Args {
    ConfigOptions opts;
    int domain = 67;
    bench::BridgeBenchOptions bench;
  };
  auto a = std::make_shared<Args>();
  AddConfigOptions(cmd, &a->opts);
  cmd->add_option("--domain", a->domain, "DDS domain of the bench (60-69)");
  cmd->add_option("--seconds", a->bench.seconds, "seconds per fleet size")
      ->check(CLI::Range(0.5, 600.0));
  cmd->add_option("--robots", a->bench.robots, "fleet sizes to measure (multiples of 3)")
      ->check(CLI::Range(3, 3000));
  cmd->callback([a] {
    DdqConfig cfg = Load(a->opts);
    bench::UseLocalDomain(&cfg, a->domain);
    ::setenv("ROS_DOMAIN_ID", std::to_string(a->domain).c_str(), 1);
    const auto* stop = InstallStopSignals();
    PrintMetrics(bench::RunBridgeBench(cfg, a->bench, stop), a->opts.json);
    if (stop->load()) throw StoppedBySignal();
  });
}

}  // namespace

void RegisterBenchCommands(CLI::App& app) {
  auto* bench =
      app.add_subcommand("bench", "benchmarks (each prints figures; --json for one object)");
  bench->require_subcommand(1);
  RegisterBenchArena(bench);
  RegisterBenchLearner(bench);
  RegisterBenchLearnerGroup(bench);
  RegisterServiceBenchCommands(bench);  // cli/cmd_bench_service.cc
  RegisterBenchBridge(bench);
}

}  // namespace ddq::cli
