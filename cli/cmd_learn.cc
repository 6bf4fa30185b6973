// ddq study | train-sync: the learning core in one process (learner/study.h, learner/trainer.h).
#include <spdlog/spdlog.h>

#include <chrono>

#include "cli/cli.h"
#include "cli/signals.h"
#include "learner/study.h"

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

}  // namespace

void RegisterLearnCommands(CLI::App& app) {
  RegisterStudy(app);
  RegisterTrainSync(app);
}

}  // namespace ddq::cli
