// ddq eval: a snapshot's greedy policy on the held-out layouts, a layout file or a generalisation
// suite (core/sim/evaluate.h, core/sim/suite.h); this file parses, calls and prints.
#include <spdlog/spdlog.h>

#include <iostream>

#include "cli/cli.h"
#include "core/io/snapshot_io.h"
#include "core/policy/policy.h"
#include "core/sim/greedy_controller.h"
#include "core/sim/suite.h"

namespace ddq::cli {
namespace {

// ddq eval --suite's JSON: each family's metrics with the oracle's beside them, and the pool.
nlohmann::json SuiteJson(const SuiteReport& r, const std::string& path, EvalSplit split) {
  nlohmann::json families = nlohmann::json::object();
  for (const SuiteFamilyReport& f : r.families) {
    nlohmann::json fj = {{"policy", ToJson(f.policy)}};
    if (f.oracle) {
      fj["oracle"] = ToJson(*f.oracle);
      fj["below_oracle"] = f.oracle->achievement_rate - f.policy.achievement_rate;
    }
    spdlog::info("suite family {}: achievement {:.3f} over {} episodes", f.name,
                 f.policy.achievement_rate, f.policy.episodes);
    families[f.name] = fj;
  }
  nlohmann::json j;
  j["suite"] = path;
  j["split"] = EvalSplitName(split);
  j["episodes_per_family"] = r.episodes_per_family;
  j["families"] = families;
  j["overall"] = {{"policy", ToJson(r.policy)}};
  if (r.oracle) j["overall"]["oracle"] = ToJson(*r.oracle);
  j["worst_family"] = r.worst_family;
  j["worst_family_achievement_rate"] = r.worst_achievement_rate;
  return j;
}

// The suite's report for a person: one row a family, the oracle beside it, then the pool.
void PrintSuiteTable(const nlohmann::json& j) {
  auto row = [](const std::string& name, const nlohmann::json& f) {
    const auto& p = f["policy"];
    std::string line = fmt::format(
        "{:<16} {:>6.1f}%  {:>5.2f} / {:<5.2f}", name, 100 * p["achievement_rate"].get<double>(),
        p["agent_collisions"].get<double>(), p["object_collisions"].get<double>());
    if (f.contains("oracle"))
      line += fmt::format("  {:>6.1f}%", 100 * f["oracle"]["achievement_rate"].get<double>());
    std::cout << line << "\n";
  };
  std::cout << fmt::format("suite {} ({} split, {} episodes a family), {} (version {})\n",
                           j["suite"].get<std::string>(), j["split"].get<std::string>(),
                           j["episodes_per_family"].get<int>(), j["snapshot"].get<std::string>(),
                           j["policy_version"].get<uint64_t>());
  std::cout << "family           achieved  agent / box   oracle\n";
  for (const auto& [name, f] : j["families"].items()) row(name, f);
  row("overall", j["overall"]);
  std::cout << "worst family: " << j["worst_family"].get<std::string>() << std::endl;
}

void RegisterEval(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "eval", "evaluate a snapshot's greedy policy on the held-out test layouts");
  auto snapshot = std::make_shared<std::string>();
  auto episodes = std::make_shared<int>(100);
  auto json = std::make_shared<bool>(false);
  auto csv = std::make_shared<std::string>();
  auto contacts_csv = std::make_shared<std::string>();
  auto token_file = std::make_shared<std::string>();
  cmd->add_option("--snapshot", *snapshot,
                  "snapshot file (.ddq), or a model server URL: http://HOST:PORT (its latest) or "
                  "http://HOST:PORT/v1/snapshots/ID")
      ->required();
  cmd->add_option("--token-file", *token_file, "the model server's bearer token, if it needs one");
  auto layout = std::make_shared<std::string>();
  cmd->add_option("--layout", *layout,
                  "a layout file (configs/layouts/): --episodes per layout, metrics per layout "
                  "and overall, instead of the evaluation layouts");
  cmd->add_option("--episodes", *episodes, "evaluation episodes")->check(CLI::Range(1, 1000000));
  auto suite = std::make_shared<std::string>();
  auto no_oracle = std::make_shared<bool>(false);
  cmd->add_option("--suite", *suite,
                  "a generalisation suite (configs/suite.yaml): every family's own layouts on "
                  "the split, metrics per family and overall, the oracle beside each")
      ->excludes("--layout");
  cmd->add_flag("--no-oracle", *no_oracle, "with --suite: leave out the oracle's episodes");
  auto papers_world = std::make_shared<bool>(false);
  cmd->add_flag("--papers-world", *papers_world,
                "play the paper's world (its layouts and perfect robots: the study's held-out "
                "layouts) instead of the world the snapshot trained in")
      ->excludes("--suite");
  auto split = std::make_shared<std::string>();
  AddSplitOption(cmd, split.get());
  cmd->add_flag("--json", *json, "print one JSON object on stdout");
  cmd->add_option("--episodes-csv", *csv,
                  "also write one row per evaluation episode (index, seed, achieved, reward, "
                  "collisions, final distances) to this CSV file");
  cmd->add_option(
      "--contacts-csv", *contacts_csv,
      "also write one row per robot-robot contact (episode, seed, step, the pair, their "
      "distances to their targets and speeds) to this CSV file");
  cmd->callback([cmd, snapshot, episodes, json, csv, contacts_csv, token_file, layout, split, suite,
                 no_oracle, papers_world] {
    LoadedPolicy p = LoadPolicyArg(*snapshot, *token_file);
    if (*papers_world) p.config.arena = PapersWorld(p.config.arena);
    GreedyController greedy(p.q);
    if (!suite->empty()) {
      if (!csv->empty() || !contacts_csv->empty())
        throw ConfigError("--episodes-csv and --contacts-csv do not go with --suite");
      // The suite file's episodes per family, unless --episodes says otherwise.
      const int n = cmd->count("--episodes") > 0 ? *episodes : 0;
      const EvalSplit which = ParseEvalSplit(*split);
      const SuiteReport r = CompareOnSuite(LoadSuite(p.config.arena, *suite), greedy,
                                           *no_oracle ? nullptr : &p.config.oracle, n, which);
      nlohmann::json j = SuiteJson(r, *suite, which);
      j["snapshot"] = *snapshot;
      j["algorithm"] = p.snapshot.algorithm();
      j["policy_version"] = p.snapshot.version();
      if (*json) {
        PrintMetrics(j, true);
      } else {
        PrintSuiteTable(j);
      }
      return;
    }
    if (!layout->empty()) {
      if (!contacts_csv->empty()) throw ConfigError("--contacts-csv does not go with --layout");
      std::vector<EpisodeStats> eps;
      nlohmann::json j = EvaluateOnLayouts(p.config.arena, greedy, *layout, *episodes, &eps);
      if (!csv->empty()) WriteEpisodesCsv(*csv, eps);
      j["snapshot"] = *snapshot;
      j["algorithm"] = p.snapshot.algorithm();
      j["policy_version"] = p.snapshot.version();
      PrintMetrics(j, *json);
      return;
    }
    AgentContactLog contacts;
    const EvalSplit which = ParseEvalSplit(*split);
    const std::vector<EpisodeStats> eps =
        EvaluationEpisodes(p.config.arena, greedy, *episodes,
                           contacts_csv->empty() ? StepObserver{} : contacts.Observer(), which);
    if (!csv->empty()) WriteEpisodesCsv(*csv, eps);
    if (!contacts_csv->empty()) contacts.WriteCsv(*contacts_csv);
    const EvalMetrics m = Summarise(eps);
    nlohmann::json j = ToJson(m);
    j["split"] = EvalSplitName(which);
    j["world"] = *papers_world ? "paper" : "snapshot";
    j["snapshot"] = *snapshot;
    j["algorithm"] = p.snapshot.algorithm();
    j["policy_version"] = p.snapshot.version();
    PrintMetrics(j, *json);
  });
}

}  // namespace

void RegisterEvalCommands(CLI::App& app) { RegisterEval(app); }

}  // namespace ddq::cli
