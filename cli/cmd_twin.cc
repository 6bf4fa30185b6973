// ddq twin: simulated robots on the real robots' ROS 2 topics, cmd_vel in and pose out
// (docs/TWIN.md, twin/twin_node.h).
#include <spdlog/spdlog.h>

#include "cli/cli.h"
#include "cli/signals.h"
#include "core/dds/security_choice.h"
#include "core/sim/layout_file.h"
#include "twin/twin_node.h"

namespace ddq::cli {
namespace {

void RegisterTwin(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "twin", "simulated robots on the real robots' ROS 2 topics (cmd_vel in, pose out)");
  struct Args {
    ConfigOptions opts;
    int teams = 1;
    std::string control = "mec", layout;
    uint64_t plant_seed = 1;
    double seconds = 0;
  };
  auto a = std::make_shared<Args>();
  AddConfigOptions(cmd, &a->opts);
  cmd->add_option("--teams", a->teams, "independent 3-robot fields (robots robot0, robot1, ...)")
      ->check(CLI::Range(1, 100));
  cmd->add_option("--control", a->control, "the wheel controller: mec (default) or pid")
      ->check(CLI::IsMember({"mec", "pid"}));
  cmd->add_option(
      "--layout", a->layout,
      "a layout file; team t gets layout t mod its count (default: evaluation layouts)");
  cmd->add_option("--plant-seed", a->plant_seed, "draws robot k's wheel errors: MixSeed(seed, k)");
  cmd->add_option("--seconds", a->seconds, "stop after this long (0 = until SIGINT/SIGTERM)")
      ->check(CLI::Range(0.0, 1e7));
  cmd->callback([a] {
    const DdqConfig cfg = Load(a->opts);
    TwinNodeOptions o;
    o.teams = a->teams;
    o.control = a->control == "pid" ? WheelControl::kFactoryPid : WheelControl::kMec;
    o.plant_seed = a->plant_seed;
    if (!a->layout.empty())
      for (const NamedLayout& l : LoadLayouts(cfg.arena, a->layout)) o.layouts.push_back(l.layout);
    // The robots' domain, with the training profile's transport limits (loopback by default),
    // secured as ROS 2's switches say (the enclave /ddq/robots) or by dds.security_dir.
    const DdsDef ros = dds::RobotsDomainDds(cfg.dds, RosDomainId(), "/ddq/robots", "ddq twin");
    const auto* stop = InstallStopSignals();
    TwinNode node(cfg, ros, o);
    spdlog::info(
        "twin: {} robots in {} team(s) on ROS 2 domain {}, {} at {:.0f} Hz, poses at {:.0f} Hz",
        node.robots(), a->teams, ros.domain, Name(o.control), cfg.twin.control_hz,
        cfg.twin.pose_hz);
    node.Run(stop, a->seconds);
    const TwinCounters& k = node.counters();
    // 0 means no robot was driven (the security test's check that no intruder moved one).
    const double travel = node.MaxTravel();
    PrintMetrics({{"robots", node.robots()},
                  {"max_travel_m", travel},
                  {"ros_domain", ros.domain},
                  {"ticks", k.ticks},
                  {"commands", k.commands},
                  {"commands_invalid", k.commands_invalid},
                  {"poses", k.poses},
                  {"timeouts", k.timeouts}},
                 a->opts.json);
    if (stop->load()) throw StoppedBySignal();
  });
}

}  // namespace

void RegisterTwinCommands(CLI::App& app) { RegisterTwin(app); }

}  // namespace ddq::cli
