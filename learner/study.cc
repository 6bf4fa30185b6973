#include "learner/study.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

#include "core/io/snapshot_io.h"
#include "core/policy/policy.h"
#include "core/report/curves.h"
#include "core/report/plot.h"
#include "core/report/render.h"

namespace ddq {
namespace fs = std::filesystem;

namespace {
std::string Short(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}
}  // namespace

std::string StudyRunName(const std::string& algorithm, double lr, double discount) {
  return algorithm + "_lr" + Short(lr) + "_g" + Short(discount);
}

std::vector<StudyRun> PaperStudyRuns(const DdqConfig& base) {
  std::vector<StudyRun> runs;
  auto add = [&](const std::string& algo, double lr, double g) {
    const std::string name = StudyRunName(algo, lr, g);
    for (const StudyRun& r : runs)
      if (r.name == name) return;
    runs.push_back({name,
                    (algo == "ddq" ? "DDQ (" : "DQN (") + Short(lr) + ", γ " + Short(g) + ")",
                    {"learner.algorithm=" + algo, "learner.learning_rate=" + Short(lr),
                     "learner.discount=" + Short(g)}});
  };
  const double lr = base.learner.learning_rate;
  for (double g : {0.85, 0.9, 0.95}) add("ddq", lr, g);
  for (double l : {0.001, 0.01, 0.04, 0.08}) add("ddq", l, 0.9);
  add("dqn", lr, 0.9);
  return runs;
}

uint64_t EpisodesToReach(const std::vector<EpisodeRecord>& h, int window, double threshold) {
  const auto ma = MovingAverage(h, window);
  // Only full windows count, so an early lucky stretch does not.
  for (size_t k = size_t(window) - 1; k < ma.size(); ++k)
    if (ma[k] >= threshold) return h[k].episode;
  return 0;
}

std::vector<double> ClimbLevels(const std::vector<EpisodeRecord>& dqn, int window,
                                const std::vector<double>& fractions) {
  const auto ma = MovingAverage(dqn, window);
  if (window < 1 || ma.size() < size_t(window)) return {};
  const double first = ma[size_t(window) - 1];
  const double best = *std::max_element(ma.begin() + (window - 1), ma.end());
  std::vector<double> levels;
  // Measured down from the best, so that the 100% level is the best exactly: first + (best -
  // first) can round above it, and then not even DQN would reach its own best.
  for (double f : fractions) levels.push_back(best - (1.0 - f) * (best - first));
  return levels;
}

namespace {

std::string Fixed(double v, int digits) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(digits) << v;
  return os.str();
}
std::string Percent(double v) { return Fixed(100.0 * v, 0) + "%"; }

}  // namespace

EvalMetrics MeanEvaluation(const std::vector<EvalPoint>& evals, uint64_t from_episode) {
  EvalMetrics m;
  for (const EvalPoint& p : evals) {
    if (p.episode < from_episode) continue;
    ++m.episodes;
    m.achievement_rate += p.metrics.achievement_rate;
    m.agent_collisions += p.metrics.agent_collisions;
    m.object_collisions += p.metrics.object_collisions;
    m.obstacle_collisions += p.metrics.obstacle_collisions;
    m.wall_collisions += p.metrics.wall_collisions;
    m.mean_reward += p.metrics.mean_reward;
    m.mean_final_distance += p.metrics.mean_final_distance;
  }
  if (m.episodes == 0) return m;
  const double n = m.episodes;
  for (double* v :
       {&m.achievement_rate, &m.agent_collisions, &m.object_collisions, &m.obstacle_collisions,
        &m.wall_collisions, &m.mean_reward, &m.mean_final_distance})
    *v /= n;
  return m;
}

DdqConfig StudyRunConfig(const DdqConfig& base, const StudyRun& run) {
  DdqConfig cfg = base;
  ConfigSchema schema = MakeSchema(cfg);
  for (const auto& s : run.sets) schema.ApplySet(s);
  schema.Validate();
  return cfg;
}

StudyResult TrainOne(const DdqConfig& base, const StudyRun& run, const StudyOptions& opt,
                     const std::atomic<bool>* stop) {
  StudyResult r;
  r.run = run;
  r.config = StudyRunConfig(base, run);
  const std::string dir = opt.out_dir + "/" + run.name;
  SyncTrainer trainer(r.config, dir + "/checkpoints", SnapshotFiles{dir + "/best.ddq", ""});
  if (!opt.resume) fs::remove(dir + "/best.ddq");  // a fresh run's best is its own
  if (opt.resume)
    trainer.Resume([&](const std::string& m) { spdlog::info("{}: {}", run.name, m); });
  // Written once the run is known to be this config's (a refused resume leaves the old file).
  fs::create_directories(dir);
  std::ofstream(dir + "/config.yaml") << ConfigToYaml(r.config, true);
  trainer.Run(stop, [&](const Progress& p) {
    spdlog::info(
        "{}: episode {}/{}  reward(ma) {:.1f}  achieved(ma) {:.2f}  eps {:.3f}  "
        "{:.0f} steps/s  ETA {:.0f}s",
        run.name, p.episode, p.budget, p.mean_reward, p.achievement_rate, p.epsilon,
        p.steps_per_second, p.eta_seconds);
  });
  r.history = trainer.history();
  r.evals = trainer.evals();
  r.completed = trainer.episodes() >= uint64_t(r.config.train.episodes) || trainer.stopped_early();
  // Reported figures come from the test layouts, which nothing in training or tuning sees.
  const int n = opt.test_episodes;
  r.final_eval = trainer.Evaluate(n, EvalSplit::kTest);
  if (fs::exists(dir + "/best.ddq")) {
    const LoadedPolicy best = LoadPolicy(dir + "/best.ddq");
    r.best_eval =
        EvaluateGreedyFor(r.config.arena, EvalSuiteOf(r.config.arena, r.config.train.eval_suite),
                          best.q, n, EvalSplit::kTest);
    r.best_episode = best.snapshot.episodes();
    r.has_best = true;
  }
  spdlog::info("{}: test layouts ({}): final {:.0f}% achievement, best (episode {}) {:.0f}%",
               run.name, n, 100 * r.final_eval.achievement_rate, r.best_episode,
               100 * r.best_eval.achievement_rate);
  r.wall_seconds = trainer.wall_seconds();
  WriteSnapshot(dir + "/final.ddq", trainer.MakeSnapshot());
  RenderPolicyTrajectory(r.config, trainer.agent().q().q(), run.label,
                         opt.out_dir + "/trajectory_" + run.name + ".png");
  return r;
}

std::vector<StudyResult> RunStudy(const DdqConfig& base, const StudyOptions& opt,
                                  const std::atomic<bool>* stop) {
  std::vector<StudyRun> runs;
  const std::vector<StudyRun> all = PaperStudyRuns(base);
  for (const StudyRun& r : all)
    if (opt.only.empty() || std::find(opt.only.begin(), opt.only.end(), r.name) != opt.only.end())
      runs.push_back(r);
  for (const std::string& name : opt.only) {
    bool known = false;
    std::string names;
    for (const StudyRun& r : all) known = known || r.name == name, names += " " + r.name;
    if (!known)
      throw ConfigError("study run '" + name + "' is not one of this config's runs:" + names);
  }
  // A run that cannot resume is refused now, before any run trains, not minutes later.
  if (opt.resume) {
    std::string refused;
    for (const StudyRun& r : runs) {
      try {
        CheckResumable(StudyRunConfig(base, r), opt.out_dir + "/" + r.name + "/checkpoints");
      } catch (const std::exception& e) {
        refused += "\n  " + r.name + ": " + e.what();
      }
    }
    if (!refused.empty())
      throw ConfigError("cannot resume the study in " + opt.out_dir +
                        " (start it with --fresh, "
                        "another --out, or the config the runs were trained with):" +
                        refused);
  }
  fs::create_directories(opt.out_dir);
  std::ofstream(opt.out_dir + "/config.yaml") << ConfigToYaml(base, true);
  std::vector<StudyResult> results(runs.size());
  std::atomic<size_t> next{0};
  std::mutex error_mu;
  std::string error;
  auto worker = [&] {
    for (size_t k = next++; k < runs.size(); k = next++) {
      if (stop && stop->load()) return;
      try {
        results[k] = TrainOne(base, runs[k], opt, stop);
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(error_mu);
        error = runs[k].name + ": " + e.what();
      }
    }
  };
  std::vector<std::thread> threads;
  for (int t = 0; t < std::max(1, opt.parallel); ++t) threads.emplace_back(worker);
  for (auto& t : threads) t.join();
  if (!error.empty()) throw std::runtime_error("study run failed: " + error);
  std::vector<StudyResult> done;
  for (auto& r : results)
    if (!r.run.name.empty()) done.push_back(std::move(r));
  WriteStudyReport(done, opt.out_dir, base);
  return done;
}

void WriteStudyReport(const std::vector<StudyResult>& results, const std::string& out,
                      const DdqConfig& base) {
  const int window = base.train.moving_average;
  const double lr = base.learner.learning_rate;
  std::map<std::string, const StudyResult*> by_name;
  for (const auto& r : results) by_name[r.run.name] = &r;
  for (const auto& r : results) WriteRunCurves(r.history, r.evals, window, out + "/" + r.run.name);
  auto cell = [&](const std::string& name, int row) -> std::string {
    auto it = by_name.find(name);
    if (it == by_name.end()) return "–";
    const EvalMetrics& m = it->second->final_eval;
    switch (row) {
      case 0:
        return Percent(m.achievement_rate);
      case 1:
        return Fixed(m.agent_collisions, 2);
      case 2:
        return Fixed(m.object_collisions, 2);
      default:
        return Fixed(m.mean_reward, 1);
    }
  };
  const char* rows[4] = {"Formation change achievement rate", "Collisions among agents",
                         "Collisions between agents and transport objects", "Mean total reward"};
  {
    std::ofstream t(out + "/table1.md");
    t << "# Table 1: DDQ (lr " << Short(lr) << ") at three discount rates, the final greedy "
      << "policy on the test layouts (the paper's runs used lr 0.01)\n\n| Evaluation | γ 0.85 | γ "
         "0.9 "
         "| γ 0.95 | paper 0.85 | paper 0.9 | "
         "paper 0.95 |\n"
      << "|---|---|---|---|---|---|---|\n";
    const char* paper[4][3] = {
        {"100%", "100%", "100%"}, {"0", "0", "0"}, {"1.35", "1.01", "1.23"}, {"–", "–", "–"}};
    for (int row = 0; row < 4; ++row) {
      t << "| " << rows[row];
      for (double g : {0.85, 0.9, 0.95}) t << " | " << cell(StudyRunName("ddq", lr, g), row);
      for (int c = 0; c < 3; ++c) t << " | " << paper[row][c];
      t << " |\n";
    }
  }
  {
    std::ofstream t(out + "/table2.md");
    t << "# Table 2: DDQ at four learning rates and DQN (lr " << Short(lr)
      << "), γ 0.9, the final greedy policy on the test layouts\n\n"
      << "| Evaluation | DDQ (0.001) | DDQ (0.01) | DDQ (0.04) | DDQ (0.08) | DQN "
         "|\n|---|---|---|---|---|---|\n";
    const std::string names[5] = {"ddq_lr0.001_g0.9", "ddq_lr0.01_g0.9", "ddq_lr0.04_g0.9",
                                  "ddq_lr0.08_g0.9", StudyRunName("dqn", lr, 0.9)};
    const char* paper[3][5] = {{"94%", "100%", "72%", "10%", "91%"},
                               {"0", "0", "0.76", "0.92", "0.06"},
                               {"2.15", "1.01", "1.75", "3.01", "3.69"}};
    for (int row = 0; row < 4; ++row) {
      t << "| " << rows[row];
      for (const std::string& n : names) t << " | " << cell(n, row);
      t << " |\n";
    }
    for (int row = 0; row < 3; ++row) {
      t << "| paper: " << rows[row];
      for (int c = 0; c < 5; ++c) t << " | " << paper[row][c];
      t << " |\n";
    }
  }
  // Fig. 13 and the summary.
  const std::string dqn_name = StudyRunName("dqn", lr, 0.9);
  const StudyResult* dqn = by_name.count(dqn_name) ? by_name[dqn_name] : nullptr;
  double dqn_best = -1e300;
  uint64_t dqn_reach = 0;
  if (dqn && !dqn->history.empty()) {
    const auto ma = MovingAverage(dqn->history, window);
    for (size_t k = size_t(window) - 1; k < ma.size(); ++k) dqn_best = std::max(dqn_best, ma[k]);
    dqn_reach = EpisodesToReach(dqn->history, window, dqn_best);
  }
  std::vector<Series> series;
  const std::string curves[5] = {dqn_name, "ddq_lr0.001_g0.9", "ddq_lr0.01_g0.9", "ddq_lr0.04_g0.9",
                                 "ddq_lr0.08_g0.9"};
  for (const std::string& n : curves) {
    auto it = by_name.find(n);
    if (it == by_name.end() || it->second->history.empty()) continue;
    Series s;
    s.label = it->second->run.label;
    const auto ma = MovingAverage(it->second->history, window);
    const size_t stride = std::max<size_t>(1, ma.size() / 2000);
    for (size_t k = 0; k < ma.size(); k += stride) {
      s.x.push_back(double(it->second->history[k].episode));
      s.y.push_back(ma[k]);
    }
    series.push_back(std::move(s));
  }
  if (!series.empty()) {
    PlotDef pd;
    pd.title =
        "Total reward per episode (moving average over " + std::to_string(window) + " episodes)";
    pd.x_label = "episode";
    pd.y_label = "total reward (3 robots x 35 steps)";
    if (dqn_best > -1e300) pd.hlines.push_back({"DQN best " + Fixed(dqn_best, 1), dqn_best});
    WriteLinePlotPng(out + "/fig13.png", series, pd);
  }
  std::ofstream s(out + "/summary.md");
  s << "# Study summary\n\nMoving-average window: " << window << " episodes.\n\n";
  if (dqn_best > -1e300)
    s << "DQN's best moving-average reward: **" << Fixed(dqn_best, 1)
      << "**, first reached at episode " << dqn_reach << ".\n\n";
  s << "| run | episodes | first reaches DQN's best at | ratio to DQN | best moving average | "
       "final achievement (test) | wall time (s) |\n|---|---|---|---|---|---|---|\n";
  for (const auto& r : results) {
    double best = -1e300;
    const auto ma = MovingAverage(r.history, window);
    for (size_t k = size_t(window) - 1; k < ma.size(); ++k) best = std::max(best, ma[k]);
    const uint64_t reach = dqn_best > -1e300 ? EpisodesToReach(r.history, window, dqn_best) : 0;
    s << "| " << r.run.name << " | " << r.history.size() << (r.completed ? "" : " (stopped)")
      << " | " << (reach ? std::to_string(reach) : "never") << " | "
      << (reach && dqn_reach ? Fixed(double(reach) / double(dqn_reach), 2) : "–") << " | "
      << (best > -1e300 ? Fixed(best, 1) : "–") << " | " << Percent(r.final_eval.achievement_rate)
      << " | " << Fixed(r.wall_seconds, 0) << " |\n";
  }
  // The held-out figures: best.ddq is chosen on the validation layouts, and both it and the
  // final policy are then measured on the test layouts, which nothing was chosen or tuned on.
  s << "\nThe final policy and best.ddq (the best of the evaluations on the validation layouts, "
       "taken while training) on the "
    << (results.empty() ? 0 : results.front().final_eval.episodes)
    << " test layouts (achievement, agent-agent / agent-box contacts, mean reward):\n\n"
    << "| run | final (test) | best.ddq from episode | best.ddq (validation) | best.ddq (test) "
       "|\n|---|---|---|---|---|\n";
  auto brief = [](const EvalMetrics& m) {
    return Percent(m.achievement_rate) + ", " + Fixed(m.agent_collisions, 2) + " / " +
           Fixed(m.object_collisions, 2) + ", " + Fixed(m.mean_reward, 1);
  };
  for (const auto& r : results) {
    s << "| " << r.run.name << " | " << brief(r.final_eval) << " | ";
    const int b = BestEvalIndex(r.evals);
    if (r.has_best && b >= 0)
      s << r.best_episode << " | " << brief(r.evals[size_t(b)].metrics) << " | "
        << brief(r.best_eval) << " |\n";
    else
      s << "– | – | – |\n";
  }
  // One evaluation is 100 episodes, about +-3 points of achievement; the second half's evaluations
  // together say more about where a run settled.
  s << "\nGreedy evaluations in the second half of the budget, averaged (each is "
    << base.train.eval_episodes << " episodes on the validation layouts):\n\n"
    << "| run | evaluations from episode | evaluations | achievement | agent-agent | agent-box | "
       "mean reward |\n|---|---|---|---|---|---|---|\n";
  for (const auto& r : results) {
    const uint64_t from = uint64_t(r.config.train.episodes) / 2;
    const EvalMetrics m = MeanEvaluation(r.evals, from);
    s << "| " << r.run.name << " | " << from << " | " << m.episodes << " | "
      << (m.episodes ? Percent(m.achievement_rate) : "–") << " | "
      << (m.episodes ? Fixed(m.agent_collisions, 2) : "–") << " | "
      << (m.episodes ? Fixed(m.object_collisions, 2) : "–") << " | "
      << (m.episodes ? Fixed(m.mean_reward, 1) : "–") << " |\n";
  }
  if (!dqn) return;
  // The top of the climb: the lower part is the exploration schedule, the same for every run.
  const std::vector<double> fractions = {0.9, 0.95, 0.975, 0.99, 1.0};
  const std::vector<double> levels = ClimbLevels(dqn->history, window, fractions);
  if (levels.empty()) return;
  s << "\nEpisodes to first reach a fraction of DQN's climb (its moving average from the first "
       "full window to its best), and the ratio to DQN's own:\n\n| run |";
  for (size_t k = 0; k < levels.size(); ++k)
    s << " "
      << Fixed(100 * fractions[k], std::floor(100 * fractions[k]) == 100 * fractions[k] ? 0 : 1)
      << "% (" << Fixed(levels[k], 1) << ") |";
  s << "\n|---|";
  for (size_t k = 0; k < levels.size(); ++k) s << "---|";
  s << "\n";
  std::vector<uint64_t> dqn_at;
  for (double l : levels) dqn_at.push_back(EpisodesToReach(dqn->history, window, l));
  for (const auto& r : results) {
    s << "| " << r.run.name << " |";
    for (size_t k = 0; k < levels.size(); ++k) {
      const uint64_t at = EpisodesToReach(r.history, window, levels[k]);
      s << " " << (at ? std::to_string(at) : "never");
      if (at && dqn_at[k]) s << " (" << Fixed(double(at) / double(dqn_at[k]), 2) << ")";
      s << " |";
    }
    s << "\n";
  }
}

}  // namespace ddq
