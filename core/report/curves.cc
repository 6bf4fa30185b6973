#include "core/report/curves.h"

#include <filesystem>
#include <fstream>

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
