// ddq oracle | render | config: the arena on its own, without learning.
#include <spdlog/spdlog.h>

#include <chrono>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>

#include "cli/cli.h"
#include "core/policy/policy.h"
#include "core/report/render.h"
#include "core/sim/layout_file.h"
#include "core/sim/oracle.h"
#include "core/sim/suite.h"
#include "learner//trainer.h"

namespace ddq::cli {
namespace {

nlohmann::json EpisodeJson(const EpisodeStats& e) {
  return {{"seed", e.seed},
          {"achieved", e.achieved},
          {"total_reward", e.total_reward},
          {"agent_collisions", e.agent_collisions},
          {"object_collisions", e.object_collisions},
          {"obstacle_collisions", e.obstacle_collisions},
          {"wall_collisions", e.wall_collisions},
          {"final_distance", e.final_distance}};
}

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

void RegisterRender(CLI::App& app) {
  auto* cmd = app.add_subcommand("render", "draw one episode's layout and trajectories as PNG");
  auto opts = std::make_shared<ConfigOptions>();
  struct Args {
    uint64_t seed = 1;
    std::string policy = "oracle";
    std::string out = "episode.png";
    std::string snapshot;
    std::string layout, layout_name;
    std::string suite, family;
  };
  auto args = std::make_shared<Args>();
  AddConfigOptions(cmd, opts.get());
  cmd->add_option("--seed", args->seed, "layout seed");
  cmd->add_option("--policy", args->policy, "who drives the robots")
      ->check(CLI::IsMember({"random", "oracle"}));
  cmd->add_option("--out", args->out, "PNG file to write");
  cmd->add_option("--snapshot", args->snapshot,
                  "drive with this snapshot's greedy policy, in the arena it was trained in "
                  "(instead of --policy); `ddq eval --episodes-csv` lists evaluation seeds");
  cmd->add_option("--layout", args->layout,
                  "draw a layout from this file (configs/layouts/) instead of a seed's");
  cmd->add_option("--layout-name", args->layout_name,
                  "which layout of the file (default: the first)");
  cmd->add_option("--suite", args->suite,
                  "with --family: draw that family's first test-split episode of this suite "
                  "(configs/suite.yaml), as ddq eval --suite plays it")
      ->excludes("--layout");
  cmd->add_option("--family", args->family, "the suite's family to draw")->needs("--suite");
  cmd->get_option("--suite")->needs("--family");
  cmd->callback([opts, args] {
    DdqConfig cfg = Load(*opts);
    std::unique_ptr<Controller> ctl;
    std::optional<LoadedPolicy> policy;
    std::string label = args->policy;
    if (!args->snapshot.empty()) policy = LoadPolicyArg(args->snapshot);
    if (policy) cfg.arena = policy->config.arena;
    std::optional<SuiteFamily> family;
    if (!args->suite.empty()) {
      family = FindFamily(LoadSuite(cfg.arena, args->suite), args->family, args->suite);
      cfg.arena = family->arena;
    }
    if (policy) {
      ctl = std::make_unique<GreedyController>(policy->q);
      label = "greedy (" + std::filesystem::path(args->snapshot).filename().string() + ")";
    } else if (args->policy == "oracle") {
      ctl = std::make_unique<Oracle>(cfg.arena, cfg.oracle);
    } else {
      ctl = std::make_unique<RandomController>(args->seed);
    }
    Arena arena(cfg.arena);
    arena.set_record(true);
    std::string where = "seed " + std::to_string(args->seed);
    if (family) {
      PlaySuiteEpisode(arena, *ctl, *family, EvalSplit::kTest, 0);
      where = "family " + family->name;
    } else if (!args->layout.empty()) {
      const std::vector<NamedLayout> layouts = LoadLayouts(cfg.arena, args->layout);
      const NamedLayout* pick = &layouts.front();
      if (!args->layout_name.empty()) {
        pick = nullptr;
        std::string names;
        for (const NamedLayout& l : layouts) {
          if (l.name == args->layout_name) pick = &l;
          names += (names.empty() ? "" : ", ") + l.name;
        }
        if (!pick)
          throw ConfigError("--layout-name '" + args->layout_name + "': " + args->layout + " has " +
                            names);
      }
      PlayEpisode(arena, *ctl, pick->layout, args->seed);
      where = "layout " + pick->name;
    } else {
      PlayEpisode(arena, *ctl, args->seed);
    }
    RenderDef rd;
    rd.title = label + " policy, " + where +
               (arena.stats().achieved ? ", formation achieved" : ", formation not achieved");
    RenderEpisodePng(cfg.arena, arena.layout(), arena.trajectory(), args->out, rd);
    spdlog::info("wrote {}", args->out);
    nlohmann::json j = EpisodeJson(arena.stats());
    j["policy"] = label;
    j["out"] = args->out;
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
  RegisterRender(app);
  RegisterConfig(app);
}

}  // namespace ddq::cli
