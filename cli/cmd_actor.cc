// ddq actor: one actor process (actors/actor_node.h, docs/SERVICE.md).
#include "actors/actor_node.h"
#include "cli/cli.h"
#include "cli/signals.h"
#include "core/dds/security_choice.h"

namespace ddq::cli {
namespace {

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
  auto learners = std::make_shared<int>(1);
  cmd->add_option("--learners", *learners,
                  "the learner group's size: this actor feeds member --id mod --learners (sets "
                  "service.group_member)")
      ->check(CLI::Range(1, 1024));
  cmd->callback([opts, id, num, steps, endpoints, learners] {
    if (*learners > 1)
      opts->sets.push_back("service.group_member=" + std::to_string(*id % *learners));
    const DdqConfig cfg = Load(*opts);
    dds::CheckSecurityChoice(cfg.dds, "ddq actor");
    const auto* stop = InstallStopSignals();
    const ActorCounters k = RunActorNode(cfg, {*id, *num, *steps, *endpoints}, stop);
    PrintMetrics({{"actor", *id},
                  {"steps", k.steps},
                  {"episodes", k.episodes},
                  {"transitions", k.transitions},
                  {"batches_sent", k.batches_sent},
                  {"batches_dropped", k.batches_dropped},
                  {"learner_wait_seconds", k.learner_wait_seconds},
                  {"weights_received", k.weights_received},
                  {"weights_rejected", k.weights_rejected},
                  {"samples_foreign", k.samples_foreign},
                  {"policy_version", k.policy_version},
                  {"learner_finished", k.learner_finished}},
                 opts->json);
    if (stop->load() && !k.learner_finished) throw StoppedBySignal();
  });
}

}  // namespace

void RegisterActorCommands(CLI::App& app) { RegisterActor(app); }

}  // namespace ddq::cli
