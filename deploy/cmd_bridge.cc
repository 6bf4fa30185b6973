// ddq bridge: trained policies drive the robots over ROS 2 behind the safety layer; ddq fleet:
// the bridge and the twin together on the robots' domain, measured over evaluation layouts;
// ddq bench bridge: the bridge's pose -> Twist latency and how many robots one core holds
// (docs/BRIDGE.md).
#include <spdlog/spdlog.h>

#include <algorithm>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <random>
#include <thread>

#include "BoolPubSubTypes.h"
#include "PoseStampedPubSubTypes.h"
#include "TwistPubSubTypes.h"
#include "bridge/bridge_node.h"
#include "bridge/field_layout.h"
#include "core/base/clock.h"
#include "core/dds/dds.h"
#include "core/io/sha256.h"
#include "core/policy/q_policy.h"
#include "core/sim/greedy_controller.h"
#include "core/sim/layout_file.h"
#include "deploy/bench/bench_util.h"
#include "deploy/cli.h"
#include "deploy/signals.h"
#include "model_server/client.h"
#include "twin/twin_node.h"

namespace ddq::cli {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// The robots' domain (ROS_DOMAIN_ID) with the config's transport profile (loopback by default).
DdsDef RosDds(const DdqConfig& cfg) {
  DdsDef ros = cfg.dds;
  ros.domain = RosDomainId();
  return ros;
}

// The policy argument as a feed, and the arena it acts in (which the bridge's own checks use).
std::unique_ptr<PolicyFeed> MakeFeed(DdqConfig* cfg, const std::string& snapshot,
                                     const std::string& token_file, bool live) {
  if (live) {
    if (!snapshot.empty()) throw ConfigError("bridge: give --snapshot or --live, not both");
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
    const DdsDef ros = RosDds(cfg);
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

// --- ddq fleet --------------------------------------------------------------------------------

struct EpisodeResult {
  bool achieved = false, finished = false;
  int agent_collisions = 0, object_collisions = 0, obstacle_collisions = 0;
  double time_to_formation = -1;  // seconds from the first decision; -1: never in formation
};

nlohmann::json Summary(const std::vector<EpisodeResult>& eps) {
  double ach = 0, agent = 0, object = 0, obstacle = 0, ttf = 0;
  int formed = 0, unfinished = 0;
  for (const EpisodeResult& e : eps) {
    ach += e.achieved, agent += e.agent_collisions, object += e.object_collisions;
    obstacle += e.obstacle_collisions;
    if (e.time_to_formation >= 0) ttf += e.time_to_formation, ++formed;
    unfinished += !e.finished;
  }
  const double n = std::max<size_t>(1, eps.size());
  return {{"episodes", eps.size()},
          {"achievement_rate", ach / n},
          {"agent_collisions", agent / n},
          {"object_collisions", object / n},
          {"obstacle_collisions", obstacle / n},
          {"time_to_formation_s", formed ? ttf / formed : -1.0},
          {"formed_at_some_point", formed / n},
          {"unfinished", unfinished}};
}

nlohmann::json EpisodeJson(uint64_t seed, const EpisodeResult& e) {
  return {{"seed", seed},
          {"achieved", e.achieved},
          {"agent_collisions", e.agent_collisions},
          {"object_collisions", e.object_collisions},
          {"obstacle_collisions", e.obstacle_collisions},
          {"time_to_formation_s", e.time_to_formation},
          {"finished", e.finished}};
}

// The arena's own greedy episodes on the same layouts, with the first step in formation.
std::vector<EpisodeResult> ArenaEpisodes(const DdqConfig& cfg, const nn::Mlp& q,
                                         const std::vector<uint64_t>& seeds) {
  std::vector<EpisodeResult> out;
  Arena arena(cfg.arena);
  GreedyController greedy(q);
  for (uint64_t seed : seeds) {
    int first = -1;
    const EpisodeStats s = PlayEpisode(arena, greedy, seed, [&first](int, const Arena& a) {
      if (first < 0 && a.Achieved()) first = a.step();
    });
    EpisodeResult e;
    e.achieved = s.achieved;
    e.finished = true;
    e.agent_collisions = s.agent_collisions;
    e.object_collisions = s.object_collisions;
    e.obstacle_collisions = s.obstacle_collisions;
    e.time_to_formation = first >= 0 ? first * cfg.arena.decision_dt : -1;
    out.push_back(e);
  }
  return out;
}

// One controller's closed loop: the twin and the bridge on the robots' domain, `teams` layouts
// at a time, an episode (arena.episode_steps decisions) each.
std::vector<EpisodeResult> FleetEpisodes(DdqConfig cfg, const LoadedPolicy& policy,
                                         const std::string& snapshot, WheelControl control,
                                         int teams, uint64_t plant_seed,
                                         const std::vector<uint64_t>& seeds,
                                         const std::atomic<bool>* stop) {
  cfg.bridge.max_decisions = cfg.arena.episode_steps;
  const DdsDef ros = RosDds(cfg);
  auto layouts_of = [&](size_t first) {
    std::vector<Layout> ls;
    for (int t = 0; t < teams; ++t)
      ls.push_back(GenerateLayout(cfg.arena, seeds[std::min(seeds.size() - 1, first + size_t(t))]));
    return ls;
  };
  TwinNodeOptions to;
  to.teams = teams;
  to.control = control;
  to.plant_seed = plant_seed;
  to.layouts = layouts_of(0);
  TwinNode twin(cfg, ros, to);
  BridgeOptions bo;
  bo.teams = teams;
  for (int k = 0; k < teams * kNumRobots; ++k) bo.disabled.push_back(k);
  const std::string sha = ToHex(Sha256(PolicySnapshotBytes(policy.config, policy.q, 0)));
  BridgeNode bridge(cfg, ros, std::make_unique<FixedPolicyFeed>(ToUpdate(policy, sha), snapshot),
                    bo);
  std::atomic<bool> done{false};
  std::exception_ptr failure;
  std::thread twin_thread([&] {
    try {
      twin.Run(&done);
    } catch (...) {
      failure = std::current_exception();
      done = true;
    }
  });
  std::thread bridge_thread([&] {
    try {
      bridge.Run(&done);
    } catch (...) {
      failure = std::current_exception();
      done = true;
    }
  });
  auto wait_until = [&](double seconds, const std::function<bool()>& ok) {
    const auto end = Clock::now() + std::chrono::duration<double>(seconds);
    while (Clock::now() < end && !done && !stop->load()) {
      if (ok()) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return ok();
  };
  std::vector<EpisodeResult> out;
  std::vector<uint64_t> generation(size_t(teams), 0);
  const double episode_s = cfg.arena.episode_steps * cfg.arena.decision_dt;
  for (size_t first = 0; first < seeds.size() && !stop->load() && !done; first += size_t(teams)) {
    if (first > 0) twin.ResetTeams(layouts_of(first));
    // The bridge has every team's new layout, and poses of the robots where they now stand.
    const bool ready = wait_until(20, [&] {
      for (int t = 0; t < teams; ++t)
        if (bridge.progress(t).layout_generation <= generation[size_t(t)]) return false;
      return true;
    });
    if (!ready)
      throw std::runtime_error("fleet: the bridge did not get the twin's layouts in 20 s");
    for (int t = 0; t < teams; ++t) generation[size_t(t)] = bridge.progress(t).layout_generation;
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    for (int k = 0; k < teams * kNumRobots; ++k) bridge.SetEnabled(k, true);
    std::vector<EpisodeResult> round(static_cast<size_t>(teams));
    std::vector<bool> read(size_t(teams), false);
    wait_until(episode_s + 15, [&] {
      bool all = true;
      for (int t = 0; t < teams; ++t) {
        if (read[size_t(t)]) continue;
        const TeamProgress p = bridge.progress(t);
        if (!p.finished) {
          all = false;
          continue;
        }
        const TwinTeamTruth truth = twin.Truth(t);
        EpisodeResult& e = round[size_t(t)];
        e.finished = true;
        e.achieved = truth.achieved;
        e.agent_collisions = truth.agent_collisions;
        e.object_collisions = truth.object_collisions;
        e.obstacle_collisions = truth.obstacle_collisions;
        if (truth.ever_achieved)
          e.time_to_formation = std::max(
              0.0, std::chrono::duration<double>(truth.first_achieved - p.first_decision).count());
        read[size_t(t)] = true;
      }
      return all;
    });
    for (int k = 0; k < teams * kNumRobots; ++k) bridge.SetEnabled(k, false);
    for (int t = 0; t < teams && first + size_t(t) < seeds.size(); ++t) {
      if (!round[size_t(t)].finished)
        spdlog::warn("fleet: team {} did not finish its episode (seed {})", t, seeds[first + t]);
      out.push_back(round[size_t(t)]);
    }
    spdlog::info("fleet ({}): {}/{} episodes", Name(control), out.size(), seeds.size());
  }
  done = true;
  twin_thread.join();
  bridge_thread.join();
  if (failure) std::rethrow_exception(failure);
  return out;
}

void RegisterFleet(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "fleet",
      "the closed loop: the twin's robots and the bridge on the ROS 2 domain, over evaluation "
      "layouts, against the arena");
  struct Args {
    ConfigOptions opts;
    std::string snapshot, token_file, control = "both", out;
    int teams = 10, episodes = 100, first = 0;
    uint64_t plant_seed = 1;
    std::string split, suite, family;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("--set", a->opts.sets,
                  "override a key of the snapshot's config, e.g. --set bridge.command_hz=30")
      ->take_all();
  cmd->add_flag("--json", a->opts.json, "print one JSON object on stdout");
  cmd->add_option("--snapshot", a->snapshot, "the policy: a snapshot file or a model server URL")
      ->required();
  cmd->add_option("--token-file", a->token_file, "the model server's bearer token, if needed");
  cmd->add_option("--teams", a->teams, "teams driven at once (each on its own layout)")
      ->check(CLI::Range(1, 100));
  cmd->add_option("--episodes", a->episodes,
                  "layouts: the split's seeds first .. first + episodes - 1")
      ->check(CLI::Range(1, 100000));
  cmd->add_option("--first", a->first, "the first layout's index on the split")
      ->check(CLI::Range(0, 1000000));
  AddSplitOption(cmd, &a->split);
  cmd->add_option("--suite", a->suite,
                  "with --family: that family's world and seeds (configs/suite.yaml) instead of "
                  "the snapshot's world");
  cmd->add_option("--family", a->family, "the suite's family (a generated one)")->needs("--suite");
  cmd->get_option("--suite")->needs("--family");
  cmd->add_option("--control", a->control, "the twin's wheel controller: mec, pid or both")
      ->check(CLI::IsMember({"mec", "pid", "both"}));
  cmd->add_option("--plant-seed", a->plant_seed, "draws robot k's wheel errors: MixSeed(seed, k)");
  cmd->add_option("--out", a->out, "directory for fleet.json (every episode)");
  cmd->callback([a] {
    const LoadedPolicy p = LoadPolicyArg(a->snapshot, a->token_file);
    DdqConfig cfg = LoadConfigText(ConfigToYaml(p.config), a->snapshot, a->opts.sets);
    // The twin's plants are the robots' errors: the arena beside them runs perfect robots.
    cfg.arena = PerfectRobots(cfg.arena);
    const EvalSplit split = ParseEvalSplit(a->split);
    std::vector<uint64_t> seeds;
    if (!a->suite.empty()) {
      const Suite suite = LoadSuite(cfg.arena, a->suite);
      const SuiteFamily* f = &FindFamily(suite, a->family, a->suite);
      if (!f->layouts.empty())
        throw ConfigError("--family '" + a->family +
                          "' is a family of file layouts; ddq fleet draws generated families");
      cfg.arena = f->arena;
      for (int k = 0; k < a->episodes; ++k)
        seeds.push_back(SuiteSeed(f->name, split, a->first + k));
    } else {
      for (int k = 0; k < a->episodes; ++k) seeds.push_back(SplitSeed(split, a->first + k));
    }
    const auto* stop = InstallStopSignals();
    nlohmann::json j = {
        {"snapshot", a->snapshot},
        {"episodes", a->episodes},
        {"first_layout", a->first},
        {"split", EvalSplitName(split)},
        {"family", a->family},
        {"teams", a->teams},
        {"ros_domain", RosDomainId()},
        {"plant_seed", a->plant_seed},
        {"set", a->opts.sets},  // the overrides, so that a result says how it was made
        {"interpolation",
         cfg.bridge.interpolation == CommandInterpolation::kLowpass ? "lowpass" : "hold"}};
    nlohmann::json all = j;
    const auto arena = ArenaEpisodes(cfg, p.q, seeds);
    j["arena"] = Summary(arena);
    std::vector<std::pair<std::string, WheelControl>> controls;
    if (a->control != "pid") controls.emplace_back("mec", WheelControl::kMec);
    if (a->control != "mec") controls.emplace_back("pid", WheelControl::kFactoryPid);
    for (const auto& [name, control] : controls) {
      const auto eps =
          FleetEpisodes(cfg, p, a->snapshot, control, a->teams, a->plant_seed, seeds, stop);
      j[name] = Summary(eps);
      nlohmann::json list = nlohmann::json::array();
      for (size_t k = 0; k < eps.size(); ++k) list.push_back(EpisodeJson(seeds[k], eps[k]));
      all[name + "_episodes"] = list;
      if (stop->load()) break;
    }
    nlohmann::json arena_list = nlohmann::json::array();
    for (size_t k = 0; k < arena.size(); ++k) arena_list.push_back(EpisodeJson(seeds[k], arena[k]));
    all["arena_episodes"] = arena_list;
    for (const char* key : {"arena", "mec", "pid"})
      if (j.contains(key)) all[key] = j[key];
    if (!a->out.empty()) {
      fs::create_directories(a->out);
      std::ofstream(a->out + "/fleet.json") << all.dump(1) << "\n";
    }
    PrintMetrics(j, a->opts.json);
    if (stop->load()) throw StoppedBySignal();
  });
}

// --- ddq bench bridge ---------------------------------------------------------------------

// The camera's side of the benchmark: every robot's pose at `hz`, and every cmd_vel drained.
class BenchCamera {
 public:
  BenchCamera(const DdsDef& ros, const std::vector<Layout>& layouts, int robots)
      : participant_(ros, "ddq-bench-camera"), layouts_(layouts) {
    for (int k = 0; k < robots; ++k) {
      const std::string name = "robot" + std::to_string(k);
      poses_.push_back(std::make_unique<dds::Writer<geometry_msgs::msg::PoseStamped,
                                                    geometry_msgs::msg::PoseStampedPubSubType>>(
          participant_, "rt/" + name + "/pose", dds::Channel::kRos2, 10));
      cmds_.push_back(std::make_unique<
                      dds::Reader<geometry_msgs::msg::Twist, geometry_msgs::msg::TwistPubSubType>>(
          participant_, "rt/" + name + "/cmd_vel", dds::Channel::kRos2, 10));
    }
  }
  // Until the bridge's endpoints are matched (true), or `seconds`.
  bool WaitMatched(double seconds) {
    const auto end = Clock::now() + std::chrono::duration<double>(seconds);
    while (Clock::now() < end) {
      bool all = true;
      for (size_t k = 0; k < poses_.size() && all; ++k)
        all = poses_[k]->matched() > 0 && cmds_[k]->matched() > 0;
      if (all) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return false;
  }
  void Run(double hz, const std::atomic<bool>* stop) {
    const auto period =
        std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / hz));
    auto next = Clock::now();
    std::mt19937 rng(1);
    std::uniform_real_distribution<float> jitter(-0.003f, 0.003f);
    geometry_msgs::msg::PoseStamped p;
    geometry_msgs::msg::Twist t;
    while (!stop->load()) {
      for (size_t k = 0; k < poses_.size(); ++k) {
        const Layout& l = layouts_[(k / kNumRobots) % layouts_.size()];
        const Vec2 s = l.starts[k % kNumRobots];
        p.pose().position().x(s.x + jitter(rng));
        p.pose().position().y(s.y + jitter(rng));
        p.pose().orientation().w(1);
        poses_[k]->Write(p);
      }
      for (auto& c : cmds_)
        while (c->Take(&t)) ++commands_;
      next += period;
      std::this_thread::sleep_until(next);
    }
  }
  uint64_t commands() const { return commands_; }

 private:
  dds::Participant participant_;
  std::vector<Layout> layouts_;
  std::vector<std::unique_ptr<
      dds::Writer<geometry_msgs::msg::PoseStamped, geometry_msgs::msg::PoseStampedPubSubType>>>
      poses_;
  std::vector<
      std::unique_ptr<dds::Reader<geometry_msgs::msg::Twist, geometry_msgs::msg::TwistPubSubType>>>
      cmds_;
  uint64_t commands_ = 0;
};

double ThreadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

// One fleet size: the bridge ticking at bridge.command_hz in its own thread for `seconds`.
nlohmann::json BridgeBenchPoint(const DdqConfig& cfg, const nn::Mlp& q, int teams, double seconds,
                                const std::atomic<bool>* stop) {
  DdsDef ros = cfg.dds;
  std::vector<Layout> layouts;
  BridgeOptions o;
  o.teams = teams;
  o.record_latency = true;
  for (int t = 0; t < teams; ++t) {
    layouts.push_back(GenerateLayout(cfg.arena, EvalSeed(t)));
    o.layouts.push_back(FieldLayoutOf(cfg.arena, layouts.back()));
  }
  PolicyUpdate u{std::make_shared<const nn::Mlp>(q), cfg.arena, 1, ""};
  BridgeNode bridge(cfg, ros, std::make_unique<FixedPolicyFeed>(u, "bench"), o);
  BenchCamera camera(ros, layouts, teams * kNumRobots);
  if (!camera.WaitMatched(30)) throw std::runtime_error("bench bridge: endpoints did not match");
  std::atomic<bool> done{false};
  std::thread cam([&] { camera.Run(cfg.bridge.command_hz, &done); });
  double cpu = 0;
  uint64_t ticks = 0;
  double measured = seconds;
  std::thread run([&] {
    bridge.Run(stop, 0.5);  // warm-up: discovery settles, every team decides
    bridge.TakeLatenciesMs();
    const uint64_t t0 = bridge.counters().ticks;
    const double c0 = ThreadCpuSeconds(), w0 = MonotonicSeconds();
    bridge.Run(stop, seconds);  // a signal ends the point early; the figures say how long it ran
    cpu = ThreadCpuSeconds() - c0;
    measured = std::max(1e-3, MonotonicSeconds() - w0);
    ticks = bridge.counters().ticks - t0;
  });
  run.join();
  done = true;
  cam.join();
  seconds = measured;
  std::vector<double> lat = bridge.TakeLatenciesMs();
  const double expected = seconds * cfg.bridge.command_hz;
  return {{"robots", teams * kNumRobots},
          {"p50_ms", bench::Percentile(lat, 0.5)},
          {"p99_ms", bench::Percentile(lat, 0.99)},
          {"max_ms", lat.empty() ? 0.0 : *std::max_element(lat.begin(), lat.end())},
          {"samples", lat.size()},
          {"ticks_per_s", ticks / seconds},
          {"tick_rate_held", ticks >= 0.95 * expected},
          {"bridge_thread_cpu", cpu / seconds}};
}

void RegisterBenchBridge(CLI::App* bench) {
  auto* cmd = bench->add_subcommand(
      "bridge", "the bridge's pose -> Twist latency, and the robots one bridge core holds");
  struct Args {
    ConfigOptions opts;
    int domain = 67;
    double seconds = 3;
    std::vector<int> robots = {3, 30, 150, 300, 450, 600};
  };
  auto a = std::make_shared<Args>();
  AddConfigOptions(cmd, &a->opts);
  cmd->add_option("--domain", a->domain, "DDS domain of the bench (60-69)");
  cmd->add_option("--seconds", a->seconds, "seconds per fleet size")->check(CLI::Range(0.5, 600.0));
  cmd->add_option("--robots", a->robots, "fleet sizes to measure (multiples of 3)")
      ->check(CLI::Range(3, 3000));
  cmd->callback([a] {
    DdqConfig cfg = Load(a->opts);
    bench::UseLocalDomain(&cfg, a->domain);
    ::setenv("ROS_DOMAIN_ID", std::to_string(a->domain).c_str(), 1);
    Rng rng(1);
    const nn::Mlp q(QLayerSizes(cfg.learner, cfg.arena.NumActions()), rng);
    const auto* stop = InstallStopSignals();
    nlohmann::json sweep = nlohmann::json::array();
    int max_robots = 0;
    double projected = 0;
    nlohmann::json first;
    for (int n : a->robots) {
      if (stop->load()) break;
      const nlohmann::json point =
          BridgeBenchPoint(cfg, q, std::max(1, n / kNumRobots), a->seconds, stop);
      spdlog::info("bench bridge: {} robots: p50 {:.3f} ms, p99 {:.3f} ms, {:.1f} ticks/s",
                   point["robots"].get<int>(), point["p50_ms"].get<double>(),
                   point["p99_ms"].get<double>(), point["ticks_per_s"].get<double>());
      if (first.is_null()) first = point;
      if (point["p99_ms"].get<double>() <= 10 && point["tick_rate_held"].get<bool>()) {
        max_robots = std::max(max_robots, point["robots"].get<int>());
        // A whole core at the largest held size's cost per robot.
        const double cpu = point["bridge_thread_cpu"].get<double>();
        if (cpu > 0) projected = point["robots"].get<int>() / cpu;
      }
      sweep.push_back(point);
    }
    PrintMetrics({{"robots", first.value("robots", 0)},
                  {"p50_ms", first.value("p50_ms", 0.0)},
                  {"p99_ms", first.value("p99_ms", 0.0)},
                  {"command_hz", cfg.bridge.command_hz},
                  {"max_robots_per_core", max_robots},
                  {"robots_per_core_projected", int(projected)},
                  {"max_robots_measured",
                   a->robots.empty() ? 0 : *std::max_element(a->robots.begin(), a->robots.end())},
                  {"sweep", sweep}},
                 a->opts.json);
    if (stop->load()) throw StoppedBySignal();
  });
}

}  // namespace

void RegisterBridgeCommands(CLI::App& app) {
  RegisterBridge(app);
  RegisterFleet(app);
}

void RegisterBridgeBenchCommands(CLI::App* bench) { RegisterBenchBridge(bench); }

}  // namespace ddq::cli
