// ddq study | eval | bench learner: the learning core in one process.
#include <spdlog/spdlog.h>

#include <chrono>
#include <iostream>

#include "cli/cli.h"
#include "cli/signals.h"
#include "core/io/snapshot_io.h"
#include "core/nn/gemm.h"
#include "core/policy/policy.h"
#include "core/sim/oracle.h"
#include "core/sim/suite.h"
#include "learner//study.h"
#include "learner/trainer.h"

namespace ddq::cli {
namespace {

void RegisterStudy(CLI::App& app) {
  auto* cmd =
      app.add_subcommand("study", "run the paper's study (Tables 1-2, Fig. 13) in one process");
  auto opts = std::make_shared<ConfigOptions>();
  auto sopt = std::make_shared<StudyOptions>();
  auto episodes = std::make_shared<int>(0);
  auto fresh = std::make_shared<bool>(false);
  AddConfigOptions(cmd, opts.get());
  cmd->add_option("--out", sopt->out_dir, "directory for the results")->required();
  cmd->add_option("--runs", sopt->only, "subset of runs by name (default: all seven)")->take_all();
  cmd->add_option("--episodes", *episodes, "episode budget per run (overrides train.episodes)")
      ->check(CLI::Range(1, 2000000000));
  cmd->add_option("--parallel", sopt->parallel, "runs trained at once, one thread each")
      ->check(CLI::Range(1, 64));
  cmd->add_flag("--fresh", *fresh, "ignore existing checkpoints in --out");
  cmd->add_option("--test-episodes", sopt->test_episodes,
                  "held-out test layouts the final and best policies are measured on")
      ->check(CLI::Range(1, 1000000));
  cmd->callback([opts, sopt, episodes, fresh] {
    if (*episodes > 0) opts->sets.push_back("train.episodes=" + std::to_string(*episodes));
    const DdqConfig cfg = Load(*opts);
    sopt->resume = !*fresh;
    const auto* stop = InstallStopSignals();
    const auto t0 = std::chrono::steady_clock::now();
    const auto results = RunStudy(cfg, *sopt, stop);
    const double secs =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    spdlog::info("study: {} runs in {:.0f} s; report in {}", results.size(), secs, sopt->out_dir);
    nlohmann::json j;
    j["out"] = sopt->out_dir;
    j["wall_seconds"] = secs;
    j["stopped"] = stop->load();
    for (const auto& r : results) {
      nlohmann::json run = ToJson(r.final_eval);  // the test layouts
      if (r.has_best) {
        run["best"] = ToJson(r.best_eval);
        run["best"]["episode"] = r.best_episode;
      }
      run["wall_seconds"] = r.wall_seconds;
      run["episodes_trained"] = r.history.size();
      run["completed"] = r.completed;
      j["runs"][r.run.name] = run;
    }
    PrintMetrics(j, opts->json);
    if (stop->load()) throw StoppedBySignal();
  });
}

void RegisterTrainSync(CLI::App& app) {
  auto* cmd = app.add_subcommand("train-sync",
                                 "train one config in this process (deterministic; resumable)");
  auto opts = std::make_shared<ConfigOptions>();
  auto out = std::make_shared<std::string>();
  auto fresh = std::make_shared<bool>(false);
  AddConfigOptions(cmd, opts.get());
  cmd->add_option("--out", *out, "directory for the results")->required();
  cmd->add_flag("--fresh", *fresh, "ignore existing checkpoints in --out");
  cmd->callback([opts, out, fresh] {
    const DdqConfig cfg = Load(*opts);
    StudyOptions so;
    so.out_dir = *out;
    so.resume = !*fresh;
    const StudyRun run{"train", cfg.learner.algorithm == Algorithm::kDdq ? "DDQ" : "DQN", {}};
    const auto* stop = InstallStopSignals();
    StudyResult r = TrainOne(cfg, run, so, stop);
    WriteStudyReport({r}, *out, cfg);
    nlohmann::json j = ToJson(r.final_eval);  // the test layouts
    j["split"] = "test";
    if (r.has_best) {
      j["best"] = ToJson(r.best_eval);
      j["best"]["episode"] = r.best_episode;
      j["best_snapshot"] = *out + "/train/best.ddq";
    }
    j["episodes_trained"] = r.history.size();
    j["completed"] = r.completed;
    j["wall_seconds"] = r.wall_seconds;
    j["snapshot"] = *out + "/train/final.ddq";
    PrintMetrics(j, opts->json);
    if (stop->load() && !r.completed) throw StoppedBySignal();
  });
}

// ddq eval --suite: each family's episodes with the policy and with the oracle beside it, and
// the families pooled (each family the same number of episodes, so the pool weighs them alike).
nlohmann::json EvaluateSuite(const LoadedPolicy& p, const std::string& path, int episodes,
                             EvalSplit split, bool with_oracle) {
  const Suite suite = LoadSuite(p.config.arena, path);
  if (episodes <= 0) episodes = suite.episodes;
  GreedyController greedy(p.q);
  std::vector<EpisodeStats> all, all_oracle;
  nlohmann::json families = nlohmann::json::object();
  std::string worst;
  double worst_rate = 2;
  for (const SuiteFamily& f : suite.families) {
    const auto eps = SuiteEpisodes(f, greedy, episodes, split);
    const EvalMetrics pm = Summarise(eps);
    nlohmann::json fj = {{"policy", ToJson(pm)}};
    all.insert(all.end(), eps.begin(), eps.end());
    const double rate = pm.achievement_rate;
    if (with_oracle) {
      Oracle oracle(f.arena, p.config.oracle);
      const auto oeps = SuiteEpisodes(f, oracle, episodes, split);
      const EvalMetrics om = Summarise(oeps);
      fj["oracle"] = ToJson(om);
      fj["below_oracle"] = om.achievement_rate - rate;
      all_oracle.insert(all_oracle.end(), oeps.begin(), oeps.end());
    }
    if (rate < worst_rate) worst_rate = rate, worst = f.name;
    spdlog::info("suite family {}: achievement {:.3f} over {} episodes", f.name, rate, eps.size());
    families[f.name] = fj;
  }
  nlohmann::json j;
  j["suite"] = path;
  j["split"] = EvalSplitName(split);
  j["episodes_per_family"] = episodes;
  j["families"] = families;
  j["overall"] = {{"policy", ToJson(Summarise(all))}};
  if (with_oracle) j["overall"]["oracle"] = ToJson(Summarise(all_oracle));
  j["worst_family"] = worst;
  j["worst_family_achievement_rate"] = worst_rate;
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
      nlohmann::json j = EvaluateSuite(p, *suite, n, ParseEvalSplit(*split), !*no_oracle);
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

void RegisterLearnCommands(CLI::App& app) {
  RegisterStudy(app);
  RegisterTrainSync(app);
  RegisterEval(app);
}

}  // namespace ddq::cli
