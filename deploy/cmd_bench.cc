// ddq bench arena | learner: the single-core figures (docs/BENCHMARKS.md); the measurements are
// in deploy/bench/.
#include <memory>

#include "deploy/bench/arena_bench.h"
#include "deploy/bench/learner_bench.h"
#include "deploy/cli.h"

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

}  // namespace

void RegisterBenchCommands(CLI::App& app) {
  auto* bench =
      app.add_subcommand("bench", "benchmarks (each prints figures; --json for one object)");
  bench->require_subcommand(1);
  RegisterBenchArena(bench);
  RegisterBenchLearner(bench);
  RegisterServiceBenchCommands(bench);  // deploy/cmd_bench_service.cc
  RegisterBridgeBenchCommands(bench);   // deploy/cmd_bridge.cc
}

}  // namespace ddq::cli
