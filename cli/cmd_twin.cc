// ddq twin-study: the paper's simulation-versus-robot comparison (Figs 25-29) on the digital twin
// (docs/TWIN.md): the policy drives the arena, and the same velocities drive twin robots open
// loop with the MEC and with the factory PID.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <filesystem>

#include "cli/cli.h"
#include "cli/signals.h"
#include "core/report/render.h"
#include "core/sim/evaluate.h"
#include "core/sim/layout_file.h"
#include "twin/twin_node.h"
#include "twin/twin_study.h"

namespace ddq::cli {
namespace {

namespace fs = std::filesystem;

double Mean(const std::array<double, kNumRobots>& v) {
  return (v[0] + v[1] + v[2]) / double(kNumRobots);
}
double Max(const std::array<double, kNumRobots>& v) {
  return *std::max_element(v.begin(), v.end());
}

nlohmann::json EpisodeJson(const std::string& name, const TwinComparison& c) {
  auto per_robot = [](const std::array<double, kNumRobots>& v) {
    return nlohmann::json::array({v[0], v[1], v[2]});
  };
  return {{"layout", name},
          {"seed", c.seed},
          {"rms_error_mec_m", per_robot(c.rms_mec)},
          {"rms_error_pid_m", per_robot(c.rms_pid)},
          {"max_error_mec_m", per_robot(c.max_mec)},
          {"max_error_pid_m", per_robot(c.max_pid)},
          {"achieved_sim", c.sim.achieved},
          {"achieved_mec", c.mec.achieved},
          {"achieved_pid", c.pid.achieved},
          {"final_heading_mec_rad", per_robot(c.mec.heading)},
          {"final_heading_pid_rad", per_robot(c.pid.heading)}};
}

void RegisterTwinStudy(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "twin-study",
      "the paper's Figs 25-29 on the twin: simulated vs MEC vs factory-PID trajectories");
  struct Args {
    ConfigOptions opts;
    std::string snapshot, token_file, layout, out;
    int episodes = 0;
    uint64_t plant_seed = 1;
    int figures = 3;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("--set", a->opts.sets,
                  "override a key of the snapshot's config, e.g. --set twin.gain=0.9")
      ->take_all();
  cmd->add_flag("--json", a->opts.json, "print one JSON object on stdout");
  cmd->add_option("--snapshot", a->snapshot, "the policy: a snapshot file or a model server URL")
      ->required();
  cmd->add_option("--token-file", a->token_file, "the model server's bearer token, if needed");
  cmd->add_option("--layout", a->layout,
                  "a layout file (configs/layouts/): one episode per layout instead of the "
                  "evaluation layouts");
  cmd->add_option("--episodes", a->episodes,
                  "episodes: per layout with --layout (default 1), else evaluation layouts "
                  "(default 100)")
      ->check(CLI::Range(1, 100000));
  cmd->add_option("--plant-seed", a->plant_seed,
                  "draws the twin robots' wheel errors (robot i: MixSeed(seed, i))");
  cmd->add_option("--out", a->out, "directory for the figures (twin_<layout>.png) and the JSON");
  cmd->add_option("--figures", a->figures, "figures to draw without --layout (default 3)")
      ->check(CLI::Range(0, 1000));
  cmd->callback([a] {
    const LoadedPolicy p = LoadPolicyArg(a->snapshot, a->token_file);
    const DdqConfig cfg = LoadConfigText(ConfigToYaml(p.config), a->snapshot, a->opts.sets);
    struct Job {
      std::string name;
      Layout layout;
      uint64_t seed;
    };
    std::vector<Job> jobs;
    if (!a->layout.empty()) {
      const int n = a->episodes > 0 ? a->episodes : 1;
      for (const NamedLayout& l : LoadLayouts(cfg.arena, a->layout))
        for (int k = 0; k < n; ++k) {
          // Episode 0 starts exactly where the file says; later ones jitter the starts.
          const Layout layout = k == 0 ? l.layout : JitterStarts(cfg.arena, l.layout, EvalSeed(k));
          jobs.push_back({n == 1 ? l.name : l.name + "-" + std::to_string(k), layout, EvalSeed(k)});
        }
    } else {
      const int n = a->episodes > 0 ? a->episodes : 100;
      for (int k = 0; k < n; ++k)
        jobs.push_back(
            {"eval-" + std::to_string(k), GenerateLayout(cfg.arena, EvalSeed(k)), EvalSeed(k)});
    }
    if (!a->out.empty()) fs::create_directories(a->out);
    nlohmann::json episodes = nlohmann::json::array();
    double rms_mec = 0, rms_pid = 0, max_mec = 0, max_pid = 0;
    int sim = 0, mec = 0, pid = 0, mec_of_sim = 0, pid_of_sim = 0, drawn = 0;
    for (size_t k = 0; k < jobs.size(); ++k) {
      const Job& j = jobs[k];
      const TwinComparison c = CompareOnTwin(cfg, p.q, j.layout, j.seed, a->plant_seed);
      episodes.push_back(EpisodeJson(j.name, c));
      rms_mec += Mean(c.rms_mec), rms_pid += Mean(c.rms_pid);
      max_mec = std::max(max_mec, Max(c.max_mec)), max_pid = std::max(max_pid, Max(c.max_pid));
      sim += c.sim.achieved, mec += c.mec.achieved, pid += c.pid.achieved;
      mec_of_sim += c.sim.achieved && c.mec.achieved;
      pid_of_sim += c.sim.achieved && c.pid.achieved;
      if (!a->out.empty() && (!a->layout.empty() || drawn < a->figures)) {
        RenderRunsPng(cfg.arena, j.layout,
                      {{"simulation", c.sim.path},
                       {"twin + MEC", c.mec.path},
                       {"twin + factory PID", c.pid.path}},
                      a->out + "/twin_" + j.name + ".png");
        ++drawn;
      }
      if ((k + 1) % 10 == 0 || k + 1 == jobs.size())
        spdlog::info("twin-study: {}/{} episodes", k + 1, jobs.size());
    }
    const double n = double(jobs.size());
    nlohmann::json j = {
        {"episodes", jobs.size()},
        {"snapshot", a->snapshot},
        {"plant_seed", a->plant_seed},
        {"rms_error_mec_m", rms_mec / n},
        {"rms_error_pid_m", rms_pid / n},
        {"max_error_mec_m", max_mec},
        {"max_error_pid_m", max_pid},
        {"achievement_sim", sim / n},
        {"achievement_mec", mec / n},
        {"achievement_pid", pid / n},
        {"mec_reached_of_sim", sim > 0 ? double(mec_of_sim) / sim : 0.0},
        {"pid_reached_of_sim", sim > 0 ? double(pid_of_sim) / sim : 0.0},
    };
    if (!a->out.empty()) {
      nlohmann::json all = j;
      all["per_episode"] = episodes;
      std::ofstream(a->out + "/twin_study.json") << all.dump(1) << "\n";
    }
    if (!a->layout.empty()) j["per_episode"] = episodes;
    PrintMetrics(j, a->opts.json);
  });
}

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
    // The robots' domain, with the training profile's transport limits (loopback by default).
    DdsDef ros = cfg.dds;
    ros.domain = RosDomainId();
    const auto* stop = InstallStopSignals();
    TwinNode node(cfg, ros, o);
    spdlog::info(
        "twin: {} robots in {} team(s) on ROS 2 domain {}, {} at {:.0f} Hz, poses at {:.0f} Hz",
        node.robots(), a->teams, ros.domain, Name(o.control), cfg.twin.control_hz,
        cfg.twin.pose_hz);
    node.Run(stop, a->seconds);
    const TwinCounters& k = node.counters();
    // How far the robot that moved most is from where its layout started it: 0 means no
    // robot was driven (the security test's check that no intruder moved one).
    double travel = 0;
    for (int t = 0; t < a->teams; ++t) {
      const TwinTeamTruth truth = node.Truth(t);
      for (int r = 0; r < kNumRobots; ++r)
        travel = std::max(travel, double(Distance(truth.positions[r], truth.layout.starts[r])));
    }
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

void RegisterTwinCommands(CLI::App& app) {
  RegisterTwinStudy(app);
  RegisterTwin(app);
}

}  // namespace ddq::cli
