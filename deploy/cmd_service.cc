// ddq learner | actor | train: the distributed actor-learner service (docs/ARCHITECTURE.md,
// docs/SERVICE.md). `train` is the main job: it starts one learner and N actors on this machine as
// child processes of this same binary, shows one progress line, and stops them all cleanly.
#include <spdlog/spdlog.h>
#include <sys/wait.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include "actors/dds_actor.h"
#include "core/dds/dds.h"
#include "core/dds/wire_check.h"
#include "core/io/files.h"
#include "core/io/snapshot_io.h"
#include "core/metrics/metrics.h"
#include "deploy/cli.h"
#include "deploy/launcher.h"
#include "deploy/signals.h"
#include "learner/service/service.h"
#include "learner/service/status_report.h"
#include "trainingPubSubTypes.h"

namespace ddq::cli {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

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
    line +=
        fmt::format("  eval@{} {:.2f}", s.eval_episode(), StatusEvalMetric(s, "achievement_rate"));
  return line;
}

// The run's model server: a child `ddq serve` on loopback with the run's store (out/store) and a
// push token only the learner holds (out/model_server.token, mode 0600); reads need no token
// on loopback. If it dies it is started again on the same port.
struct RunModelServer {
  static constexpr const char* kName = "model server";
  static constexpr int kMaxRestarts = 20;
  std::string url, token_file;
  std::string host_port;  // of url, once it is up
  std::vector<std::string> args;
  std::string log;
  int restarts = 0;

  // False (with a warning) when it does not come up: training goes on without it.
  bool Start(Launcher& launcher, const std::string& out, const std::string& listen) {
    token_file = out + "/model_server.token";
    if (!fs::exists(token_file)) {
      std::ifstream random("/dev/urandom", std::ios::binary);
      unsigned char bytes[24];
      random.read(reinterpret_cast<char*>(bytes), sizeof(bytes));
      std::string hex;
      for (unsigned char b : bytes) hex += fmt::format("{:02x}", b);
      WriteFileAtomic(token_file, {hex + "\n"}, 0600);
    }
    const std::string address = out + "/model_server.json";
    fs::remove(address);
    log = out + "/logs/model_server.log";
    args = {"ddq",
            "serve",
            "--store",
            out + "/store",
            "--listen",
            listen,
            "--push-token-file",
            token_file,
            "--address-file",
            address};
    launcher.Start(kName, args, "", log);
    for (int k = 0; k < 200 && url.empty(); ++k) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      try {
        url = nlohmann::json::parse(ReadFileBounded(address, 4096)).at("url").get<std::string>();
      } catch (const std::exception&) {
      }
      const auto& kids = launcher.children();
      if (url.empty() && !kids.empty() && kids.back().name == kName && !kids.back().running) break;
      launcher.Reap();
    }
    if (url.empty()) {
      spdlog::warn("train: the model server did not start (see {}); training without it", log);
      return false;
    }
    // Restarts keep the port, so the learner's URL stays good.
    host_port = url.substr(url.find("://") + 3);
    args[5] = host_port;
    return true;
  }

  void Restart(Launcher& launcher, const std::string& how) {
    if (++restarts > kMaxRestarts) {
      spdlog::error("train: the model server {} ({} restarts); training goes on without it", how,
                    kMaxRestarts);
      return;
    }
    spdlog::warn("train: the model server {}; starting it again (log: {}.{})", how, log, restarts);
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    launcher.Start(kName, args, "", log + "." + std::to_string(restarts));
  }
};

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// <out>/run.json, as the learner with `pid` wrote it once it owned the domain: the run and the
// learner that `train` and its actors follow. nullopt until it is there.
struct RunFile {
  std::string run_id;
  uint64_t learner_id = 0;
};
std::optional<RunFile> ReadRunFile(const std::string& path, pid_t pid) {
  try {
    const nlohmann::json j = nlohmann::json::parse(ReadFileBounded(path, 4096));
    if (j.at("pid").get<pid_t>() != pid) return std::nullopt;
    return RunFile{j.at("run_id").get<std::string>(),
                   std::stoull(j.at("learner_id").get<std::string>(), nullptr, 16)};
  } catch (const std::exception&) {
    return std::nullopt;  // not written yet (it is written atomically), or an older run's
  }
}

void RegisterLearner(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "learner", "the learner: ingest transitions over DDS, train, publish weights");
  auto opts = std::make_shared<ConfigOptions>();
  auto out = std::make_shared<std::string>();
  auto resume = std::make_shared<bool>(false);
  AddConfigOptions(cmd, opts.get());
  cmd->add_option("--out", *out, "directory for checkpoints and results")->required();
  auto fresh = std::make_shared<bool>(false);
  auto* resume_flag =
      cmd->add_flag("--resume", *resume, "continue from the newest good checkpoint in --out");
  cmd->add_flag("--fresh", *fresh,
                "start a new run in an --out that holds checkpoints (deletes them)")
      ->excludes(resume_flag);
  auto server = std::make_shared<std::string>();
  auto server_token = std::make_shared<std::string>();
  cmd->add_option("--model-server", *server,
                  "push every snapshot to this model server (http://HOST:PORT)");
  cmd->add_option("--model-server-token-file", *server_token, "the server's push token");
  auto server_ca = std::make_shared<std::string>();
  cmd->add_option("--model-server-ca-cert", *server_ca, "for https: the CA to trust (PEM)");
  cmd->callback([opts, out, resume, fresh, server, server_token, server_ca] {
    const DdqConfig cfg = Load(*opts);
    const auto* stop = InstallStopSignals();
    ServiceLearner learner(cfg, *out);  // holds --out's lock from here on
    // A new run beside an old run's checkpoints would lose its own to pruning (the old ones
    // have the higher episode numbers), and a later --resume would pick the old run.
    const std::string checkpoints = *out + "/checkpoints";
    if (!*resume && !ListCheckpoints(checkpoints).empty()) {
      if (!*fresh)
        throw ConfigError("--out " + *out + " holds an earlier run's checkpoints (newest: " +
                          ListCheckpoints(checkpoints).front() +
                          "): continue it with --resume, or start over with --fresh (deletes "
                          "them)");
      fs::remove_all(checkpoints);
      spdlog::info("learner: --fresh: deleted the earlier run's checkpoints in {}", checkpoints);
    }
    if (!server->empty())
      learner.PublishTo(*server, server_token->empty() ? "" : ReadTokenFile(*server_token),
                        *server_ca);
    if (*resume && !learner.Resume([](const std::string& m) { spdlog::info("learner: {}", m); }))
      spdlog::info("learner: no checkpoint in {}/checkpoints; starting fresh", *out);
    spdlog::info("learner: DDS domain {} ({}), {} episodes, algorithm {}", cfg.dds.domain,
                 Name(cfg.dds.profile), cfg.train.episodes, Name(cfg.learner.algorithm));
    learner.Run(stop);
    learner.WriteResults();
    nlohmann::json j = LearnerStatusJson(learner.last_status());
    j["finished"] = learner.finished();
    j["out"] = *out;
    PrintMetrics(j, opts->json);
    // Stopped before the budget: a scheduler must not read that as done.
    if (stop->load() && !learner.finished()) throw StoppedBySignal();
  });
}

// An actor's Prometheus page (ddq_actor_*); the endpoints file's labels say which actor.
std::string ActorMetricsPage(const ActorCounters& k, double steps_per_second) {
  metrics::MetricsText m;
  const std::pair<const char*, const char*> counters[] = {
      {"ddq_actor_steps_total", "Decision steps of all this actor's arenas."},
      {"ddq_actor_episodes_total", "Episodes played."},
      {"ddq_actor_transitions_total", "Transitions sent to the learner."},
      {"ddq_actor_batches_sent_total", "Transition batches sent."},
      {"ddq_actor_batches_dropped_total",
       "Transition batches dropped: no learner matched, or it stayed full."},
      {"ddq_actor_weights_received_total", "Weight versions received and loaded."},
      {"ddq_actor_weights_rejected_total", "Weight samples that failed validation."},
      {"ddq_actor_samples_foreign_total", "Weights and statuses of another run or learner."}};
  const uint64_t values[] = {
      k.steps,           k.episodes,         k.transitions,      k.batches_sent,
      k.batches_dropped, k.weights_received, k.weights_rejected, k.samples_foreign};
  for (size_t i = 0; i < std::size(counters); ++i)
    m.Counter(counters[i].first, counters[i].second, double(values[i]));
  m.Gauge("ddq_actor_steps_per_second", "Decision steps per second, all arenas.", steps_per_second);
  m.Gauge("ddq_actor_policy_version", "Weights version acting now.", double(k.policy_version));
  m.Gauge("ddq_actor_epsilon", "Exploration rate now.", k.epsilon);
  m.Gauge("ddq_actor_learner_finished", "1 once the learner has said the run is finished.",
          k.learner_finished ? 1 : 0);
  return m.str();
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
  auto endpoints = std::make_shared<std::string>();
  cmd->add_option("--endpoints", *endpoints,
                  "list this actor's metrics address in this endpoints.json (the run folder's)");
  cmd->callback([opts, id, num, steps, endpoints] {
    if (*id >= *num)
      throw ConfigError("--id " + std::to_string(*id) + " must be below --actors " +
                        std::to_string(*num));
    const DdqConfig cfg = Load(*opts);
    const ServiceDef& sv = cfg.service;
    const int metrics_port =
        sv.actor_metrics_port > 0 ? sv.actor_metrics_port + *id * sv.actor_metrics_port_stride : 0;
    if (metrics_port > 65535)
      throw ConfigError("service.actor_metrics_port " + std::to_string(sv.actor_metrics_port) +
                        " + --id " + std::to_string(*id) + " x service.actor_metrics_port_stride " +
                        std::to_string(sv.actor_metrics_port_stride) + " is past port 65535");
    const auto* stop = InstallStopSignals();
    DdsActor actor(cfg, *id, *num);
    std::unique_ptr<metrics::ListedServer> page;
    if (!sv.metrics_host.empty())
      page = std::make_unique<metrics::ListedServer>(sv.metrics_host, metrics_port, *endpoints,
                                                     "actor-" + std::to_string(*id), "actor");
    auto last_log = Clock::now(), last_page = Clock::now();
    uint64_t steps_at_page = 0;
    actor.Run(stop, *steps, [&](const ActorCounters& k) {
      const auto now = Clock::now();
      if (page) {
        const double dt = std::max(1e-9, Seconds(last_page, now));
        page->server().Set(ActorMetricsPage(k, double(k.steps - steps_at_page) / dt));
        last_page = now, steps_at_page = k.steps;
      }
      if (Seconds(last_log, now) >= cfg.train.progress_seconds) {
        last_log = now;
        spdlog::info("actor {}: {} steps, {} episodes, version {}", *id, k.steps, k.episodes,
                     k.policy_version);
      }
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
                  {"samples_foreign", k.samples_foreign},
                  {"policy_version", k.policy_version},
                  {"learner_finished", k.learner_finished}},
                 opts->json);
    if (stop->load() && !k.learner_finished) throw StoppedBySignal();
  });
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
  auto no_server = std::make_shared<bool>(false);
  auto server_listen = std::make_shared<std::string>("127.0.0.1:0");
  cmd->add_flag("--no-model-server", *no_server,
                "do not start a model server for the run's snapshots");
  cmd->add_option("--model-server-listen", *server_listen,
                  "where the run's model server listens (default 127.0.0.1:0, any free port)");
  cmd->callback([opts, out, actors, episodes, fresh, no_server, server_listen] {
    if (*episodes > 0) opts->sets.push_back("train.episodes=" + std::to_string(*episodes));
    DdqConfig cfg = Load(*opts);
    int n = *actors > 0 ? *actors : cfg.service.actors;
    if (n <= 0) n = int(std::max(1u, std::thread::hardware_concurrency()));
    cfg.service.actors = n;
    const auto* stop = InstallStopSignals();
    fs::create_directories(*out);
    // The children read exactly this resolved config.
    const std::string launch = *out + "/launch.yaml";
    std::ofstream(launch) << ConfigToYaml(cfg);
    fs::create_directories(*out + "/logs");
    // Every process of this run lists its metrics here (a Prometheus file_sd list); an earlier
    // run's entries would name processes that are gone.
    const std::string endpoints = *out + "/endpoints.json";
    fs::remove(endpoints);
    Launcher launcher("train", 30.0);  // seconds from SIGTERM to SIGKILL
    RunModelServer server;
    // --fresh is the learner's to carry out: it deletes the old checkpoints under --out's lock.
    std::vector<std::string> learner_args = {
        "ddq",   "learner", "--config", launch, "--out", *out, *fresh ? "--fresh" : "--resume",
        "--json"};
    // With DDS Security each child speaks as its own role (docs/SECURITY.md).
    const bool secure = !cfg.dds.security_dir.empty();
    if (secure) learner_args.insert(learner_args.end(), {"--set", "dds.security_role=learner"});
    if (!*no_server && server.Start(launcher, *out, *server_listen)) {
      learner_args.insert(learner_args.end(), {"--model-server", server.url,
                                               "--model-server-token-file", server.token_file});
      metrics::RegisterEndpoint(endpoints, "model-server", "model_server", server.host_port);
    }
    const std::string run_file = *out + "/run.json";
    fs::remove(run_file);
    const pid_t learner_pid = launcher.Start("learner", learner_args, *out + "/logs/learner.json",
                                             "", *out + "/logs/learner.log");
    if (!server.url.empty())
      spdlog::info("train: snapshots at {}/v1/snapshots while it trains (store in {}/store)",
                   server.url, *out);
    const double stall = cfg.service.stall_seconds;
    std::string failure;
    bool learner_done = false;
    // A child that ended: the model server is started again (the learner goes on without it,
    // and its publisher pushes what it missed); an actor that ended cleanly heard that the
    // learner has finished (which is then writing its results). True when the run must end.
    int actors_running = 0;
    const auto ended = [&](const Launcher::Child& c) {
      if (c.name == RunModelServer::kName) {
        server.Restart(launcher, DescribeExit(c.status));
        return false;
      }
      const bool clean = WIFEXITED(c.status) && WEXITSTATUS(c.status) == 0;
      if (clean && c.name != "learner") {
        --actors_running;
        return false;
      }
      if (clean)
        learner_done = true;
      else
        failure = c.name + " (pid " + std::to_string(c.pid) + ") " + DescribeExit(c.status);
      return true;
    };
    // The learner names the run once it owns the domain (after its resume and its probe for
    // another learner). The actors are started on that run, and follow only that learner.
    std::optional<RunFile> run;
    const auto t_learner = Clock::now();
    while (!run && !stop->load() && failure.empty() && !learner_done) {
      run = ReadRunFile(run_file, learner_pid);
      if (const Launcher::Child* c = launcher.Reap()) ended(*c);
      if (!run && stall > 0 && Seconds(t_learner, Clock::now()) > stall)
        failure = fmt::format(
            "the learner (pid {}) has not started the run in {:.0f} s (service.stall_seconds)",
            learner_pid, stall);
      if (!run) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    if (run) {
      for (int i = 0; i < n; ++i, ++actors_running) {
        std::vector<std::string> args = {
            "ddq",      "actor",
            "--config", launch,
            "--set",    "service.run_id=" + run->run_id,
            "--set",    fmt::format("service.learner_id={:016x}", run->learner_id),
            "--id",     std::to_string(i),
            "--actors", std::to_string(n),
            "--json"};
        args.insert(args.end(), {"--endpoints", endpoints});
        if (secure) args.insert(args.end(), {"--set", "dds.security_role=actor"});
        const std::string stem = *out + "/logs/actor-" + std::to_string(i);
        launcher.Start("actor " + std::to_string(i), args, stem + ".json", "", stem + ".log");
      }
      spdlog::info(
          "train: run '{}': learner (pid {}) and {} actors on DDS domain {} ({}); results in {}",
          run->run_id, learner_pid, n, cfg.dds.domain, Name(cfg.dds.profile), *out);
    }
    DdsDef own = cfg.dds;
    if (secure) own.security_role = "launcher";
    dds::Participant participant(own, "ddq-train");
    dds::Reader<wire::LearnerStatus, wire::LearnerStatusPubSubType> status(
        participant, dds::kStatusTopic, dds::Channel::kStatus);
    wire::LearnerStatus last;
    bool have_status = false;
    const auto t0 = Clock::now();
    auto last_line = t0, last_progress = t0;
    // When the last actor ended (actors_gone_at is good while actors_gone).
    bool actors_gone = false;
    Clock::time_point actors_gone_at = t0;
    uint64_t episodes_at_start = 0;
    // Keeps the newest valid status of this run's learner (no other's); the first one sets the
    // progress line's baseline. Any change in episodes, inserts or updates is progress.
    const auto take_statuses = [&] {
      wire::LearnerStatus s;
      while (status.Take(&s)) {
        if (!CheckLearnerStatus(s).empty() || !run || s.run_id().to_string() != run->run_id ||
            s.learner_id() != run->learner_id)
          continue;
        if (!have_status) episodes_at_start = s.episodes();
        if (!have_status || s.episodes() != last.episodes() ||
            s.transitions_inserted() != last.transitions_inserted() ||
            s.q_updates() != last.q_updates())
          last_progress = Clock::now();
        last = s, have_status = true;
      }
    };
    while (run && failure.empty() && !learner_done) {
      if (stop->load()) break;
      if (status.Wait(0.1)) take_statuses();
      if (const Launcher::Child* c = launcher.Reap()) {
        if (ended(*c)) break;
        continue;
      }
      const auto now = Clock::now();
      // A run that goes nowhere says why and ends, rather than printing the same line for ever.
      const bool learner_finished = have_status && last.state() == wire::LEARNER_FINISHED;
      if (actors_running > 0 || learner_finished) {
        actors_gone = false;
      } else if (!actors_gone) {
        actors_gone = true, actors_gone_at = now;
      } else if (Seconds(actors_gone_at, now) > 10) {
        failure = fmt::format("all {} actors have ended and the learner has not finished", n);
        break;
      }
      if (stall > 0 && Seconds(last_progress, now) > stall && !learner_finished) {
        failure =
            have_status
                ? fmt::format(
                      "no progress for {:.0f} s (service.stall_seconds): episode {}, {} "
                      "transitions inserted and {} Q updates, unchanged; {} of {} actors "
                      "running",
                      stall, last.episodes(), last.transitions_inserted(), last.q_updates(),
                      actors_running, n)
                : fmt::format("no status from the learner for {:.0f} s (service.stall_seconds)",
                              stall);
        break;
      }
      if (have_status && Seconds(last_line, now) >= cfg.train.progress_seconds) {
        last_line = now;
        spdlog::info("train: {}", ProgressLine(last, Seconds(t0, now), episodes_at_start));
      }
    }
    // The last progress line, however short the run.
    if (have_status)
      spdlog::info("train: {}",
                   ProgressLine(last, std::chrono::duration<double>(Clock::now() - t0).count(),
                                episodes_at_start));
    // The learner writes its final checkpoint when it gets SIGTERM; actors just stop.
    launcher.Stop();
    if (!server.url.empty()) metrics::UnregisterEndpoint(endpoints, "model-server");
    // The learner's last words (finished or stopping, with its final counts) arrive while it
    // shuts down; the summary reports them rather than the last status before the stop.
    take_statuses();
    for (const Launcher::Child& c : launcher.children())
      if (failure.empty() && c.name == "learner" && !learner_done && !stop->load() &&
          !(WIFEXITED(c.status) && WEXITSTATUS(c.status) == 0))
        failure = "learner (pid " + std::to_string(c.pid) + ") " + DescribeExit(c.status);
    nlohmann::json j = have_status ? LearnerStatusJson(last) : nlohmann::json::object();
    j["out"] = *out;
    j["actors"] = n;
    j["wall_seconds"] = std::chrono::duration<double>(Clock::now() - t0).count();
    j["stopped"] = stop->load();
    if (!server.url.empty()) j["model_server"] = server.url;
    if (!failure.empty()) {
      j["failed"] = failure;
      PrintMetrics(j, opts->json);
      throw std::runtime_error("train: " + failure + "; the run was stopped (checkpoints in " +
                               *out + "/checkpoints)");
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
