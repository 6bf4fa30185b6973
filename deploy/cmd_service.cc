// ddq learner | actor | train: the distributed actor-learner service (DESIGN §2, §6).
// `train` is the main job: it starts one learner and N actors on this machine as child
// processes of this same binary, shows one progress line, and stops them all cleanly.
#include <fcntl.h>
#include <spdlog/spdlog.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <thread>

#include "actors/dds_actor.h"
#include "core/dds/dds.h"
#include "core/dds/wire_check.h"
#include "deploy/cli.h"
#include "deploy/process.h"
#include "deploy/signals.h"
#include "learner/service/service.h"
#include "trainingPubSubTypes.h"

namespace ddq::cli {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

nlohmann::json StatusJson(const wire::LearnerStatus& s) {
  nlohmann::json j = {{"state", LearnerStateName(s.state())},
                      {"policy_version", s.policy_version()},
                      {"episodes", s.episodes()},
                      {"episode_budget", s.episode_budget()},
                      {"transitions_inserted", s.transitions_inserted()},
                      {"batches_received", s.batches_received()},
                      {"batches_invalid", s.batches_invalid()},
                      {"batches_stale", s.batches_stale()},
                      {"batches_lost", s.batches_lost()},
                      {"q_updates", s.q_updates()},
                      {"planning_updates", s.planning_updates()},
                      {"model_updates", s.model_updates()},
                      {"samples_per_insert", s.samples_per_insert()},
                      {"policy_lag_mean", s.policy_lag_mean()},
                      {"policy_lag_max", s.policy_lag_max()},
                      {"mean_reward", s.mean_reward()},
                      {"achievement_rate", s.achievement_rate()},
                      {"wall_seconds", s.wall_seconds()},
                      {"actors_seen", s.actors_seen()}};
  if (s.eval_episode() > 0)
    j["eval"] = {{"episode", s.eval_episode()},
                 {"achievement_rate", s.eval_achievement_rate()},
                 {"agent_collisions", s.eval_agent_collisions()},
                 {"object_collisions", s.eval_object_collisions()},
                 {"mean_reward", s.eval_mean_reward()}};
  return j;
}

std::string ProgressLine(const wire::LearnerStatus& s, double elapsed, uint64_t episodes_at_start) {
  const double done = double(s.episodes() - std::min(s.episodes(), episodes_at_start));
  const double left = double(s.episode_budget() - std::min(s.episode_budget(), s.episodes()));
  const double eta = done > 0 ? elapsed / done * left : 0.0;
  std::string line = fmt::format(
      "episode {}/{}  reward(ma) {:.1f}  achieved(ma) {:.2f}  {:.0f} updates/s  {:.0f} inserts/s  "
      "spi {:.2f}  lag {:.0f}  actors {}  ETA {:.0f}s",
      s.episodes(), s.episode_budget(), s.mean_reward(), s.achievement_rate(),
      s.updates_per_second(), s.inserts_per_second(), s.samples_per_insert(), s.policy_lag_mean(),
      s.actors_seen(), eta);
  if (s.eval_episode() > 0)
    line += fmt::format("  eval@{} {:.2f}", s.eval_episode(), s.eval_achievement_rate());
  return line;
}

void RegisterLearner(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "learner", "the learner: ingest transitions over DDS, train, publish weights");
  auto opts = std::make_shared<ConfigOptions>();
  auto out = std::make_shared<std::string>();
  auto resume = std::make_shared<bool>(false);
  AddConfigOptions(cmd, opts.get());
  cmd->add_option("--out", *out, "directory for checkpoints and results")->required();
  cmd->add_flag("--resume", *resume, "continue from the newest good checkpoint in --out");
  cmd->callback([opts, out, resume] {
    const DdqConfig cfg = Load(*opts);
    const auto* stop = InstallStopSignals();
    ServiceLearner learner(cfg, *out);
    if (*resume && !learner.Resume([](const std::string& m) { spdlog::info("learner: {}", m); }))
      spdlog::info("learner: no checkpoint in {}/checkpoints; starting fresh", *out);
    spdlog::info("learner: DDS domain {} ({}), {} episodes, algorithm {}", cfg.dds.domain,
                 Name(cfg.dds.profile), cfg.train.episodes, Name(cfg.learner.algorithm));
    learner.Run(stop);
    learner.WriteResults();
    nlohmann::json j = StatusJson(learner.last_status());
    j["finished"] = learner.finished();
    j["out"] = *out;
    PrintMetrics(j, opts->json);
  });
}

void RegisterActor(CLI::App& app) {
  auto* cmd =
      app.add_subcommand("actor", "an actor: play M arenas with the learner's policy over DDS");
  auto opts = std::make_shared<ConfigOptions>();
  auto id = std::make_shared<int>(0);
  auto num = std::make_shared<int>(1);
  auto steps = std::make_shared<uint64_t>(0);
  AddConfigOptions(cmd, opts.get());
  cmd->add_option("--id", *id, "this actor's index (its seeds and exploration rate)")
      ->check(CLI::Range(0, 1023));
  cmd->add_option("--actors", *num, "how many actors the run has (the exploration spread)")
      ->check(CLI::Range(1, 1024));
  cmd->add_option("--steps", *steps, "stop after this many decision steps (0 = run until stopped)");
  cmd->callback([opts, id, num, steps] {
    if (*id >= *num)
      throw ConfigError("--id " + std::to_string(*id) + " must be below --actors " +
                        std::to_string(*num));
    const DdqConfig cfg = Load(*opts);
    const auto* stop = InstallStopSignals();
    DdsActor actor(cfg, *id, *num);
    actor.Run(stop, *steps, [&](const ActorCounters& k) {
      spdlog::debug("actor {}: {} steps, {} episodes, version {}", *id, k.steps, k.episodes,
                    k.policy_version);
    });
    const ActorCounters& k = actor.counters();
    PrintMetrics({{"actor", *id},
                  {"steps", k.steps},
                  {"episodes", k.episodes},
                  {"transitions", k.transitions},
                  {"batches_sent", k.batches_sent},
                  {"batches_dropped", k.batches_dropped},
                  {"weights_received", k.weights_received},
                  {"weights_rejected", k.weights_rejected},
                  {"policy_version", k.policy_version},
                  {"learner_finished", k.learner_finished}},
                 opts->json);
  });
}

// --- the launcher ---

struct Child {
  std::string name;
  pid_t pid = -1;
  bool running = false;
  int status = 0;
};

std::string Describe(int status) {
  if (WIFEXITED(status)) return "exited with code " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status))
    return std::string("was killed by signal ") + strsignal(WTERMSIG(status));
  return "ended";
}

// Reaps children that ended; returns the first newly ended one, or nullptr.
Child* Reap(std::vector<Child>& children) {
  for (Child& c : children) {
    if (!c.running) continue;
    int st = 0;
    if (waitpid(c.pid, &st, WNOHANG) == c.pid) {
      c.running = false;
      c.status = st;
      return &c;
    }
  }
  return nullptr;
}

// SIGTERM to every running child, SIGKILL after `grace` seconds.
void StopAll(std::vector<Child>& children, double grace) {
  for (Child& c : children)
    if (c.running) kill(c.pid, SIGTERM);
  const auto t0 = Clock::now();
  while (std::any_of(children.begin(), children.end(), [](const Child& c) { return c.running; })) {
    if (std::chrono::duration<double>(Clock::now() - t0).count() > grace) {
      for (Child& c : children)
        if (c.running) {
          spdlog::warn("train: {} did not stop in {:.0f} s; killing it", c.name, grace);
          kill(c.pid, SIGKILL);
        }
    }
    if (!Reap(children)) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

void RegisterTrain(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "train", "the main job: one learner and N actors on this machine, over DDS (local profile)");
  auto opts = std::make_shared<ConfigOptions>();
  auto out = std::make_shared<std::string>("runs/train");
  auto actors = std::make_shared<int>(0);
  auto episodes = std::make_shared<int>(0);
  auto fresh = std::make_shared<bool>(false);
  AddConfigOptions(cmd, opts.get());
  cmd->add_option("--out", *out, "directory for checkpoints and results (default runs/train)");
  cmd->add_option("--actors", *actors,
                  "actor processes (default: service.actors, 0 = one per core)")
      ->check(CLI::Range(0, 1024));
  cmd->add_option("--episodes", *episodes, "episode budget (overrides train.episodes)")
      ->check(CLI::Range(1, 2000000000));
  cmd->add_flag("--fresh", *fresh, "start over: ignore (and delete) checkpoints in --out");
  cmd->callback([opts, out, actors, episodes, fresh] {
    if (*episodes > 0) opts->sets.push_back("train.episodes=" + std::to_string(*episodes));
    DdqConfig cfg = Load(*opts);
    int n = *actors > 0 ? *actors : cfg.service.actors;
    if (n <= 0) n = int(std::max(1u, std::thread::hardware_concurrency()));
    cfg.service.actors = n;
    const auto* stop = InstallStopSignals();
    if (*fresh) fs::remove_all(*out + "/checkpoints");
    fs::create_directories(*out);
    // The children read exactly this resolved config.
    const std::string launch = *out + "/launch.yaml";
    std::ofstream(launch) << ConfigToYaml(cfg);
    fs::create_directories(*out + "/logs");
    std::vector<Child> children;
    children.push_back(
        {"learner",
         SpawnSelf({"ddq", "learner", "--config", launch, "--out", *out, "--resume", "--json"},
                   *out + "/logs/learner.json"),
         true});
    for (int i = 0; i < n; ++i)
      children.push_back({"actor " + std::to_string(i),
                          SpawnSelf({"ddq", "actor", "--config", launch, "--id", std::to_string(i),
                                     "--actors", std::to_string(n), "--json"},
                                    *out + "/logs/actor" + std::to_string(i) + ".json"),
                          true});
    spdlog::info("train: learner (pid {}) and {} actors on DDS domain {} ({}); results in {}",
                 children[0].pid, n, cfg.dds.domain, Name(cfg.dds.profile), *out);
    dds::Participant participant(cfg.dds, "ddq-train");
    dds::Reader<wire::LearnerStatus, wire::LearnerStatusPubSubType> status(
        participant, dds::kStatusTopic, dds::Channel::kStatus);
    wire::LearnerStatus last;
    bool have_status = false;
    const auto t0 = Clock::now();
    auto last_line = t0;
    uint64_t episodes_at_start = 0;
    // Keeps the newest valid status sample; the first one sets the progress line's baseline.
    const auto take_statuses = [&] {
      wire::LearnerStatus s;
      while (status.Take(&s))
        if (CheckLearnerStatus(s).empty()) {
          if (!have_status) episodes_at_start = s.episodes();
          last = s, have_status = true;
        }
    };
    std::string failure;
    bool learner_done = false;
    while (true) {
      if (stop->load()) break;
      if (status.Wait(0.1)) take_statuses();
      if (Child* c = Reap(children)) {
        const bool clean = WIFEXITED(c->status) && WEXITSTATUS(c->status) == 0;
        // An actor ends cleanly when it hears that the learner has finished; the learner is
        // still writing its results then.
        if (clean && c->name != "learner") continue;
        if (clean) {
          learner_done = true;
        } else {
          failure = c->name + " (pid " + std::to_string(c->pid) + ") " + Describe(c->status);
        }
        break;
      }
      const auto now = Clock::now();
      if (have_status &&
          std::chrono::duration<double>(now - last_line).count() >= cfg.train.progress_seconds) {
        last_line = now;
        spdlog::info(
            "train: {}",
            ProgressLine(last, std::chrono::duration<double>(now - t0).count(), episodes_at_start));
      }
    }
    // The last progress line, however short the run.
    if (have_status)
      spdlog::info("train: {}",
                   ProgressLine(last, std::chrono::duration<double>(Clock::now() - t0).count(),
                                episodes_at_start));
    // The learner writes its final checkpoint when it gets SIGTERM; actors just stop.
    StopAll(children, 30.0);
    // The learner's last words (finished or stopping, with its final counts) arrive while it
    // shuts down; the summary reports them rather than the last status before the stop.
    take_statuses();
    for (const Child& c : children)
      if (failure.empty() && c.name == "learner" && !learner_done && !stop->load() &&
          !(WIFEXITED(c.status) && WEXITSTATUS(c.status) == 0))
        failure = "learner (pid " + std::to_string(c.pid) + ") " + Describe(c.status);
    nlohmann::json j = have_status ? StatusJson(last) : nlohmann::json::object();
    j["out"] = *out;
    j["actors"] = n;
    j["wall_seconds"] = std::chrono::duration<double>(Clock::now() - t0).count();
    j["stopped"] = stop->load();
    if (!failure.empty()) {
      j["failed"] = failure;
      PrintMetrics(j, opts->json);
      throw std::runtime_error("train: " + failure + "; the others were stopped");
    }
    PrintMetrics(j, opts->json);
    if (stop->load()) {
      spdlog::info("train: stopped; resume with the same command (checkpoints in {}/checkpoints)",
                   *out);
      throw StoppedBySignal();
    }
    spdlog::info("train: done in {:.0f} s; results in {}", j["wall_seconds"].get<double>(), *out);
  });
}

}  // namespace

void RegisterServiceCommands(CLI::App& app) {
  RegisterLearner(app);
  RegisterActor(app);
  RegisterTrain(app);
}

}  // namespace ddq::cli
