#include "core/report/curves.h"

#include <filesystem>
#include <fstream>

#include "core/report/plot.h"
#include "core/report/render.h"
#include "core/sim/greedy_controller.h"

namespace ddq {
namespace fs = std::filesystem;

std::vector<double> MovingAverage(const std::vector<EpisodeRecord>& h, int window) {
  std::vector<double> out(h.size());
  double sum = 0;
  for (size_t k = 0; k < h.size(); ++k) {
    sum += h[k].total_reward;
    if (k >= size_t(window)) sum -= h[k - window].total_reward;
    out[k] = sum / double(std::min(k + 1, size_t(window)));
  }
  return out;
}

void WriteTrainingCurvePng(const std::vector<EpisodeRecord>& history,
                           const std::vector<EvalPoint>& evals, int window,
                           const std::string& path) {
  if (history.empty() && evals.empty()) return;
  std::vector<double> x, achieved;
  const std::vector<double> reward = MovingAverage(history, window);
  double sum = 0;
  for (size_t k = 0; k < history.size(); ++k) {
    x.push_back(double(history[k].episode));
    sum += history[k].achieved ? 1 : 0;
    if (k >= size_t(window)) sum -= history[k - window].achieved ? 1 : 0;
    achieved.push_back(sum / double(std::min(k + 1, size_t(window))));
  }
  std::vector<double> ex, er, ea;
  for (const EvalPoint& e : evals) {
    ex.push_back(double(e.episode));
    er.push_back(e.metrics.mean_reward);
    ea.push_back(e.metrics.achievement_rate);
  }
  const std::string ma = "training, moving average of " + std::to_string(window);
  Panel top{{{ma, x, reward}, {"evaluation", ex, er}}, {}};
  top.def.title = "Training curve";
  top.def.y_label = "reward per episode";
  top.def.height = 420;
  Panel bottom{{{ma, x, achieved}, {"evaluation", ex, ea}}, {}};
  bottom.def.x_label = "episode";
  bottom.def.y_label = "formation achieved";
  bottom.def.height = 380;
  // A reader (a person refreshing the picture) never sees half a file.
  const std::string tmp = path + ".tmp.png";
  WriteStackedPlotsPng(tmp, {top, bottom});
  fs::rename(tmp, path);
}

void RenderPolicyTrajectory(const DdqConfig& cfg, const nn::Mlp& q, const std::string& label,
                            const std::string& path) {
  GreedyController greedy(q);
  Arena arena(cfg.arena);
  arena.set_record(true);
  PlayEpisode(arena, greedy, EvalSeed(0));
  RenderDef rd;
  rd.title = label + (arena.stats().achieved ? ": formation achieved" : ": not achieved");
  RenderEpisodePng(cfg.arena, arena.layout(), arena.trajectory(), path, rd);
}

void WriteRunCurves(const std::vector<EpisodeRecord>& history, const std::vector<EvalPoint>& evals,
                    int window, const std::string& dir) {
  fs::create_directories(dir);
  std::ofstream csv(dir + "/curve.csv");
  csv << "episode,total_reward,moving_average,achieved,agent_collisions,object_collisions\n";
  const auto ma = MovingAverage(history, window);
  for (size_t k = 0; k < history.size(); ++k) {
    const EpisodeRecord& h = history[k];
    csv << h.episode << "," << h.total_reward << "," << ma[k] << "," << (h.achieved ? 1 : 0) << ","
        << h.agent_collisions << "," << h.object_collisions << "\n";
  }
  std::ofstream ev(dir + "/eval.csv");
  ev << "episode,achievement_rate,agent_collisions,object_collisions,mean_reward,wall_seconds\n";
  for (const EvalPoint& e : evals)
    ev << e.episode << "," << e.metrics.achievement_rate << "," << e.metrics.agent_collisions << ","
       << e.metrics.object_collisions << "," << e.metrics.mean_reward << "," << e.wall_seconds
       << "\n";
}

}  // namespace ddq
