// ddq oracle | config: the arena on its own, without learning (core/sim/oracle.h), and the
// resolved config.
#include <spdlog/spdlog.h>

#include <chrono>
#include <iostream>
#include <memory>

#include "cli/cli.h"
#include "core/sim/oracle.h"

namespace ddq::cli {
namespace {

void RegisterOracle(CLI::App& app) {
  auto* cmd = app.add_subcommand("oracle", "run the scripted oracle on the held-out test layouts");
  auto opts = std::make_shared<ConfigOptions>();
  auto episodes = std::make_shared<int>(100);
  auto layout = std::make_shared<std::string>();
  AddConfigOptions(cmd, opts.get());
  cmd->add_option("--episodes", *episodes,
                  "episodes on the held-out layouts (per layout with --layout)")
      ->check(CLI::Range(1, 1000000));
  cmd->add_option("--layout", *layout, "a layout file (configs/layouts/) instead of the seeds");
  auto split = std::make_shared<std::string>();
  AddSplitOption(cmd, split.get());
  cmd->callback([opts, episodes, layout, split] {
    const DdqConfig cfg = Load(*opts);
    Oracle oracle(cfg.arena, cfg.oracle);
    if (!layout->empty()) {
      PrintMetrics(EvaluateOnLayouts(cfg.arena, oracle, *layout, *episodes), opts->json);
      return;
    }
    const auto t0 = std::chrono::steady_clock::now();
    const EvalSplit which = ParseEvalSplit(*split);
    const EvalMetrics m = Evaluate(cfg.arena, oracle, *episodes, which);
    const double secs =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    spdlog::info("oracle: {} episodes on the {} layouts in {:.2f} s", m.episodes,
                 EvalSplitName(which), secs);
    nlohmann::json j = ToJson(m);
    j["split"] = EvalSplitName(which);
    PrintMetrics(j, opts->json);
  });
}

void RegisterConfig(CLI::App& app) {
  auto* cmd = app.add_subcommand("config", "print the resolved config, or every key's docs");
  auto opts = std::make_shared<ConfigOptions>();
  auto doc = std::make_shared<bool>(false);
  cmd->add_option("--config", opts->config_file, "YAML config file (see configs/)");
  cmd->add_option("--set", opts->sets, "override one key, e.g. --set arena.max_speed=0.25")
      ->take_all();
  cmd->add_flag("--doc", *doc, "describe every key: type, range, default and meaning");
  cmd->callback([opts, doc] {
    DdqConfig cfg = Load(*opts);
    std::cout << (*doc ? MakeSchema(cfg).Describe() : ConfigToYaml(cfg, true));
  });
}

}  // namespace

void RegisterArenaCommands(CLI::App& app) {
  RegisterOracle(app);
  RegisterConfig(app);
}

}  // namespace ddq::cli
