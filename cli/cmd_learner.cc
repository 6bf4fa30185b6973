// ddq learner: the distributed learner's node (learner/service/service.h, docs/SERVICE.md).
#include <spdlog/spdlog.h>

#include "cli/cli.h"
#include "cli/signals.h"
#include "core/dds/security_choice.h"
#include "core/group/launch.h"
#include "core/group/mpi_group.h"
#include "learner/service/service.h"
#include "learner/service/status_report.h"

namespace ddq::cli {
namespace {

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
  auto group_size = std::make_shared<int>(1);
  cmd->add_option("--group-size", *group_size,
                  "learners in a data-parallel group (docs/SCALING.md): started under mpirun or "
                  "srun --mpi=pmix with this many ranks, or it starts mpirun on this host itself")
      ->check(CLI::Range(1, 1024));
  cmd->callback([opts, out, resume, fresh, server, server_token, server_ca, group_size] {
    const DdqConfig cfg = Load(*opts);
    dds::CheckSecurityChoice(cfg.dds, "ddq learner");
    if (*group_size > 1 && !LaunchedByMpi()) ReexecUnderMpirun(*group_size);
    const auto* stop = InstallStopSignals();
    std::unique_ptr<MpiGroup> group;
    if (*group_size > 1) {
      group = std::make_unique<MpiGroup>(stop);
      if (group->size() != *group_size)
        throw ConfigError("--group-size " + std::to_string(*group_size) + ", but the MPI job has " +
                          std::to_string(group->size()) + " ranks");
    }
    ServiceLearner learner(cfg, *out, group.get());  // holds --out's lock from here on
    learner.Begin(*resume  ? LearnerStart::kResume
                  : *fresh ? LearnerStart::kFresh
                           : LearnerStart::kNew,
                  [](const std::string& m) { spdlog::info("learner: {}", m); });
    if (!server->empty())
      learner.PublishTo(*server, server_token->empty() ? "" : ReadTokenFile(*server_token),
                        *server_ca);
    spdlog::info("learner: DDS domain {} ({}), {} episodes, algorithm {}", cfg.dds.domain,
                 Name(cfg.dds.profile), cfg.train.episodes, Name(cfg.learner.algorithm));
    learner.Run(stop);
    learner.WriteResults();
    if (!learner.leader()) return;  // member 0 reports for the group
    nlohmann::json j = LearnerStatusJson(learner.last_status());
    j["finished"] = learner.finished();
    j["out"] = *out;
    PrintMetrics(j, opts->json);
    // Stopped before the budget: a scheduler must not read that as done.
    if (stop->load() && !learner.finished()) throw StoppedBySignal();
  });
}

}  // namespace

void RegisterLearnerCommands(CLI::App& app) { RegisterLearner(app); }

}  // namespace ddq::cli
