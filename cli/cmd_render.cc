// ddq render: one episode's layout and trajectories as a PNG (core/report/render.h), driven by the
// oracle, random actions or a snapshot's greedy policy, on a seed, a layout file or a suite family.
#include <spdlog/spdlog.h>

#include <filesystem>
#include <memory>
#include <optional>

#include "cli/cli.h"
#include "core/policy/policy.h"
#include "core/report/render.h"
#include "core/sim/greedy_controller.h"
#include "core/sim/layout_file.h"
#include "core/sim/oracle.h"
#include "core/sim/suite.h"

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
      const NamedLayout* pick = &FindLayout(layouts, args->layout_name, args->layout);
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

}  // namespace

void RegisterRenderCommands(CLI::App& app) { RegisterRender(app); }

}  // namespace ddq::cli
