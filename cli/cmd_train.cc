// ddq train: the main job, one learner and N actors on this machine as child processes of this
// same binary, supervised by SuperviseTrain (supervisor/train_supervisor.h, docs/SERVICE.md).
#include <spdlog/spdlog.h>

#include <thread>

#include "cli/cli.h"
#include "cli/signals.h"
#include "supervisor/train_supervisor.h"

namespace ddq::cli {
namespace {

void RegisterTrain(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "train", "the main job: one learner and N actors on this machine, over DDS (local profile)");
  auto opts = std::make_shared<ConfigOptions>();
  auto out = std::make_shared<std::string>("runs/train");
  auto actors = std::make_shared<int>(0);
  auto episodes = std::make_shared<int>(0);
  auto fresh = std::make_shared<bool>(false);
  auto cores = std::make_shared<int>(0);
  auto learners = std::make_shared<int>(0);
  AddConfigOptions(cmd, opts.get());
  cmd->add_option("--cores", *cores,
                  "cores the run may use (default all): learners and actors are chosen from them "
                  "(docs/SCALING.md), unless --learners or --actors say")
      ->check(CLI::Range(1, 100000));
  cmd->add_option("--learners", *learners,
                  "learners in a data-parallel group (started with mpirun; default: from --cores)")
      ->check(CLI::Range(1, 1024));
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
  cmd->callback([opts, out, actors, episodes, fresh, no_server, server_listen, cores, learners] {
    if (*episodes > 0) opts->sets.push_back("train.episodes=" + std::to_string(*episodes));
    TrainPlan plan;
    plan.cfg = Load(*opts);
    const int have = *cores > 0 ? *cores : int(std::max(1u, std::thread::hardware_concurrency()));
    const CoreSplit split = SplitCores(have);
    const bool asked = *learners > 0 || *actors > 0 || plan.cfg.service.actors > 0;
    plan.learners = *learners > 0 ? *learners : split.learners;
    int n = *actors > 0 ? *actors : plan.cfg.service.actors;
    if (n <= 0) n = std::max(plan.learners, *learners > 0 ? have - plan.learners : split.actors);
    plan.cfg.service.actors = n;
    spdlog::info("train: {} cores: {} learner{} and {} actor{}{}", have, plan.learners,
                 plan.learners > 1 ? "s (a group, over Open MPI)" : "", n, n > 1 ? "s" : "",
                 asked ? " (as asked)" : " (the rule in docs/SCALING.md)");
    plan.out = *out;
    plan.fresh = *fresh;
    plan.model_server = !*no_server;
    plan.model_server_listen = *server_listen;
    const auto* stop = InstallStopSignals();
    const TrainOutcome r = SuperviseTrain(plan, stop);
    PrintMetrics(r.summary, opts->json);
    if (!r.failure.empty())
      throw std::runtime_error("train: " + r.failure + "; the run was stopped (" +
                               CheckpointNote(*out) + ")" +
                               (r.failure_detail.empty() ? "" : "\n" + r.failure_detail));
    if (r.stopped) {
      spdlog::info("train: stopped; resume with the same command ({})", CheckpointNote(*out));
      throw StoppedBySignal();
    }
    spdlog::info("train: done in {:.0f} s; results in {}", r.summary["wall_seconds"].get<double>(),
                 *out);
  });
}

}  // namespace

void RegisterTrainCommands(CLI::App& app) { RegisterTrain(app); }

}  // namespace ddq::cli
