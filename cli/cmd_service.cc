// ddq learner | actor | train: the distributed actor-learner service (docs/ARCHITECTURE.md,
// docs/SERVICE.md). `train` is the main job: one learner and N actors on this machine as child
// processes of this same binary, supervised by SuperviseTrain (train_supervisor.h).
#include <spdlog/spdlog.h>
#include <sys/wait.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include "actors/dds_actor.h"
#include "cli/cli.h"
#include "cli/signals.h"
#include "core/dds/dds.h"
#include "core/dds/wire_check.h"
#include "core/io/files.h"
#include "core/io/snapshot_io.h"
#include "core/metrics/metrics.h"
#include "learner/service/service.h"
#include "learner/service/status_report.h"
#include "supervisor/train_supervisor.h"
#include "trainingPubSubTypes.h"

namespace ddq::cli {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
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
    TrainPlan plan;
    plan.cfg = Load(*opts);
    int n = *actors > 0 ? *actors : plan.cfg.service.actors;
    if (n <= 0) n = int(std::max(1u, std::thread::hardware_concurrency()));
    plan.cfg.service.actors = n;
    plan.out = *out;
    plan.fresh = *fresh;
    plan.model_server = !*no_server;
    plan.model_server_listen = *server_listen;
    const auto* stop = InstallStopSignals();
    const TrainOutcome r = SuperviseTrain(plan, stop);
    PrintMetrics(r.summary, opts->json);
    if (!r.failure.empty())
      throw std::runtime_error("train: " + r.failure + "; the run was stopped (checkpoints in " +
                               *out + "/checkpoints)");
    if (r.stopped) {
      spdlog::info("train: stopped; resume with the same command (checkpoints in {}/checkpoints)",
                   *out);
      throw StoppedBySignal();
    }
    spdlog::info("train: done in {:.0f} s; results in {}", r.summary["wall_seconds"].get<double>(),
                 *out);
  });
}

}  // namespace

void RegisterServiceCommands(CLI::App& app) {
  RegisterLearner(app);
  RegisterActor(app);
  RegisterTrain(app);
}

}  // namespace ddq::cli
