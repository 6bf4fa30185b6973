// ddq bridge: trained policies drive the robots over ROS 2 behind the safety layer
// (docs/BRIDGE.md); the bridge itself is bridge/bridge_node.h.
#include <spdlog/spdlog.h>

#include <memory>
#include <string>
#include <vector>

#include "bridge/bridge_node.h"
#include "bridge/field_layout.h"
#include "bridge/policy_feed.h"
#include "cli/cli.h"
#include "cli/signals.h"
#include "core/dds/security_choice.h"
#include "core/sim/layout_file.h"
#include "model_server/client.h"
#include "twin/twin_node.h"

namespace ddq::cli {
namespace {

// The policy argument as a feed, and the arena it acts in (which the bridge's own checks use).
std::unique_ptr<PolicyFeed> MakeFeed(DdqConfig* cfg, const std::string& snapshot,
                                     const std::string& token_file, bool live) {
  if (live) {
    if (!snapshot.empty()) throw ConfigError("bridge: give --snapshot or --live, not both");
    dds::CheckSecurityChoice(cfg->dds, "ddq bridge --live");
    spdlog::info(
        "bridge: live weights from ddq/weights on the training domain {} (the Q-network "
        "and arena of this config)",
        cfg->dds.domain);
    return LivePolicyFeed(*cfg, cfg->dds);
  }
  if (snapshot.empty()) throw ConfigError("bridge: give --snapshot FILE|URL, or --live");
  const LoadedPolicy p = LoadPolicyArg(snapshot, token_file);
  cfg->arena = p.config.arena;
  if (IsServerUrl(snapshot))
    return std::make_unique<ServerPolicyFeed>(snapshot,
                                              token_file.empty() ? "" : ReadTokenFile(token_file),
                                              cfg->bridge.policy_poll_seconds);
  return FilePolicyFeed(snapshot);
}

void RegisterBridge(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "bridge", "drive the robots over ROS 2 with a trained policy, behind the safety layer");
  struct Args {
    ConfigOptions opts;
    int teams = 1;
    std::string snapshot, token_file, layout;
    bool live = false;
    std::vector<int> disabled;
    double seconds = 0;
  };
  auto a = std::make_shared<Args>();
  AddConfigOptions(cmd, &a->opts);
  cmd->add_option("--teams", a->teams, "3-robot teams: team t drives robot3t .. robot3t+2")
      ->check(CLI::Range(1, 1000));
  cmd->add_option("--snapshot", a->snapshot,
                  "the policy: a snapshot file, or a model server URL (SERVER for its latest, "
                  "SERVER/v1/snapshots/ID; latest and best are re-checked every "
                  "bridge.policy_poll_seconds)");
  cmd->add_option("--token-file", a->token_file, "the model server's bearer token, if needed");
  cmd->add_flag("--live", a->live,
                "follow the training run's ddq/weights on dds.domain (give the run's --config)");
  cmd->add_option("--layout", a->layout,
                  "a layout file (team t: layout t mod its count) instead of rt/team<t>/layout");
  cmd->add_option("--disable", a->disabled, "robots to start disabled (rt/robot<k>/enable)")
      ->check(CLI::Range(0, 2999));
  cmd->add_option("--seconds", a->seconds, "stop after this long (0 = until SIGINT/SIGTERM)")
      ->check(CLI::Range(0.0, 1e7));
  cmd->callback([a] {
    DdqConfig cfg = Load(a->opts);
    auto feed = MakeFeed(&cfg, a->snapshot, a->token_file, a->live);
    BridgeOptions o;
    o.teams = a->teams;
    o.disabled = a->disabled;
    if (!a->layout.empty())
      for (const NamedLayout& l : LoadLayouts(cfg.arena, a->layout))
        o.layouts.push_back(FieldLayoutOf(cfg.arena, l.layout));
    // The robots' domain with the config's transport profile (loopback by default), secured as
    // ROS 2's switches say (the enclave /ddq/bridge) or by dds.security_dir. With --live,
    // dds.security_dir is the training run's: the robots' domain follows ROS 2's switches alone.
    const DdsDef ros =
        dds::RobotsDomainDds(cfg.dds, RosDomainId(), "/ddq/bridge", "ddq bridge", !a->live);
    const auto* stop = InstallStopSignals();
    const std::string source = feed->source();
    BridgeNode node(cfg, ros, std::move(feed), o);
    spdlog::info("bridge: {} robots in {} team(s) on ROS 2 domain {}, {:.0f} Hz, policy {}",
                 node.robots(), a->teams, ros.domain, cfg.bridge.command_hz, source);
    node.Run(stop, a->seconds);  // publishes zero to every robot before it returns or throws
    const BridgeCounters k = node.counters();
    PrintMetrics({{"robots", node.robots()},
                  {"ros_domain", ros.domain},
                  {"policy_version", node.policy_version()},
                  {"ticks", k.ticks},
                  {"decisions", k.decisions},
                  {"commands", k.commands},
                  {"poses", k.poses},
                  {"poses_invalid", k.poses_invalid},
                  {"layouts", k.layouts},
                  {"layouts_invalid", k.layouts_invalid},
                  {"policies", k.policies},
                  {"policies_rejected", k.policies_rejected},
                  {"estops", k.estops},
                  {"estop_resets", k.estop_resets},
                  {"stale_stops", k.stale_stops},
                  {"faults", k.faults},
                  {"limited", k.limited},
                  {"malformed", k.malformed}},
                 a->opts.json);
    if (stop->load()) throw StoppedBySignal();
  });
}

}  // namespace

void RegisterBridgeCommands(CLI::App& app) { RegisterBridge(app); }

}  // namespace ddq::cli
