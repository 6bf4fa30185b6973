// The paper's study (docs/LEARNING.md, paper §4): DDQ at three discount rates and four learning
// rates, and DQN, on one config; tables 1 and 2, the Fig. 13 curves, trajectory pictures and the
// "episodes to reach DQN's best reward" summary.
#pragma once

#include <atomic>
#include <string>
#include <vector>

#include "core/config/run_config.h"
#include "core/report/curves.h"
#include "learner/trainer.h"

namespace ddq {

struct StudyRun {
  std::string name;               // e.g. "ddq_lr0.01_g0.9"
  std::string label;              // e.g. "DDQ (0.01)"
  std::vector<std::string> sets;  // overrides on top of the study config
};

// The paper's runs: DDQ at gamma 0.85/0.9/0.95 (Table 1, at the base config's learning rate;
// the paper used 0.01, its best), DDQ at lr 0.001/0.01/0.04/0.08 with gamma 0.9 (Table 2), and
// DQN at the base learning rate and gamma 0.9. Duplicates are listed once.
std::vector<StudyRun> PaperStudyRuns(const DdqConfig& base);
// "ddq_lr0.001_g0.9"-style names.
std::string StudyRunName(const std::string& algorithm, double learning_rate, double discount);

struct StudyResult {
  StudyRun run;
  DdqConfig config;
  std::vector<EpisodeRecord> history;
  std::vector<EvalPoint> evals;  // on the validation layouts, while training
  // The final policy and best.ddq (the best validation evaluation, taken at best_episode) on
  // StudyOptions::test_episodes test layouts: the figures the report gives. has_best is
  // false when the run has no best.ddq (it stopped before its first evaluation).
  EvalMetrics final_eval;
  EvalMetrics best_eval;
  bool has_best = false;
  uint64_t best_episode = 0;
  double wall_seconds = 0;
  bool completed = false;  // false when stopped early
};

struct StudyOptions {
  std::string out_dir;
  std::vector<std::string> only;  // run names to include (empty = all)
  int parallel = 2;               // runs trained at once (one thread each)
  bool resume = true;             // continue runs from their checkpoints
  // Test layouts the final policy and best.ddq are measured on (one 100-episode evaluation
  // carries about +-3 points of achievement; 1,000 about +-1, for about a second each).
  int test_episodes = 1000;
};

// base with run.sets applied and validated: the config run `run` trains with.
DdqConfig StudyRunConfig(const DdqConfig& base, const StudyRun& run);

// Trains one run (base + run.sets) into out_dir/run.name: config.yaml, checkpoints/, final.ddq,
// best.ddq (the best validation evaluation's policy) and out_dir/trajectory_<name>.png, then
// evaluates final.ddq and best.ddq on the test layouts. Resumes from its checkpoints when
// options.resume is set.
StudyResult TrainOne(const DdqConfig& base, const StudyRun& run, const StudyOptions& options,
                     const std::atomic<bool>* stop);

// Trains every selected run and writes the report into out_dir. Returns the results.
std::vector<StudyResult> RunStudy(const DdqConfig& base, const StudyOptions& options,
                                  const std::atomic<bool>* stop);

// Moving average of the total episode reward over `window` episodes (shorter at the start).
// First episode at which the moving average reaches `threshold`, or 0 if never.
uint64_t EpisodesToReach(const std::vector<EpisodeRecord>& history, int window, double threshold);
// Reward levels a fraction f of the way up DQN's curve, best - (1 - f) * (best - first) (so
// f = 1 is `best` exactly), where `first` is its moving average at the first full window and
// `best` its best full-window moving average. The study's summary gives the episodes every run
// needs for each level, a check on "first reaches DQN's best" that one stretch of easy layouts near
// the end cannot decide on its own. Empty when the history is shorter than the window.
std::vector<double> ClimbLevels(const std::vector<EpisodeRecord>& dqn, int window,
                                const std::vector<double>& fractions);

// The mean of the evaluation points at episode >= from_episode (each point is 100 evaluation
// episodes), so that the study can set a run's late policies against one another with less
// noise than its one final evaluation carries. `episodes` of the result is the number of
// points averaged (0 when none qualifies).
EvalMetrics MeanEvaluation(const std::vector<EvalPoint>& evals, uint64_t from_episode);

// Writes table1.md, table2.md, fig13.png, summary.md, curve CSVs and trajectory pictures.
void WriteStudyReport(const std::vector<StudyResult>& results, const std::string& out_dir,
                      const DdqConfig& base);

}  // namespace ddq
