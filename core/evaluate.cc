#include "core/evaluate.h"

#include <fstream>
#include <stdexcept>

#include "core/rng.h"

namespace ddq {

uint64_t EvalSeed(int k) { return MixSeed(0x45564C5345454453ull /* "EVLSEEDS" */, uint64_t(k)); }

EvalMetrics Summarise(const std::vector<EpisodeStats>& eps) {
  EvalMetrics m;
  m.episodes = int(eps.size());
  if (eps.empty()) return m;
  for (const EpisodeStats& e : eps) {
    m.achievement_rate += e.achieved ? 1 : 0;
    m.agent_collisions += e.agent_collisions;
    m.object_collisions += e.object_collisions;
    m.obstacle_collisions += e.obstacle_collisions;
    m.wall_collisions += e.wall_collisions;
    m.mean_reward += e.total_reward;
    m.mean_final_distance += e.final_distance;
  }
  const double n = double(eps.size());
  m.achievement_rate /= n, m.agent_collisions /= n, m.object_collisions /= n;
  m.obstacle_collisions /= n, m.wall_collisions /= n, m.mean_reward /= n;
  m.mean_final_distance /= n;
  return m;
}

EpisodeStats PlayEpisode(Arena& arena, Controller& controller, uint64_t seed) {
  float obs[kNumRobots * kObsDim];
  int actions[kNumRobots];
  float rewards[kNumRobots];
  arena.Reset(seed);
  controller.Reset(arena);
  for (bool done = false; !done;) {
    arena.Observe(obs);
    controller.Act(arena, obs, actions);
    done = arena.Step(actions, rewards);
  }
  return arena.stats();
}

std::vector<EpisodeStats> RunEpisodes(const ArenaDef& def, Controller& controller,
                                      const std::vector<uint64_t>& seeds) {
  std::vector<EpisodeStats> out;
  Arena arena(def);
  for (uint64_t seed : seeds) out.push_back(PlayEpisode(arena, controller, seed));
  return out;
}

void WriteEpisodesCsv(const std::string& path, const std::vector<EpisodeStats>& eps) {
  std::ofstream out(path);
  out << "index,seed,achieved,total_reward,agent_collisions,object_collisions,"
         "obstacle_collisions,wall_collisions,final_distance,worst_final_distance\n";
  for (size_t k = 0; k < eps.size(); ++k) {
    const EpisodeStats& e = eps[k];
    out << k << ',' << e.seed << ',' << (e.achieved ? 1 : 0) << ',' << e.total_reward << ','
        << e.agent_collisions << ',' << e.object_collisions << ',' << e.obstacle_collisions << ','
        << e.wall_collisions << ',' << e.final_distance << ',' << e.worst_final_distance << '\n';
  }
  out.flush();
  if (!out) throw std::runtime_error("cannot write the episodes CSV " + path);
}

std::vector<EpisodeStats> EvaluationEpisodes(const ArenaDef& def, Controller& controller, int episodes) {
  std::vector<uint64_t> seeds;
  for (int k = 0; k < episodes; ++k) seeds.push_back(EvalSeed(k));
  return RunEpisodes(def, controller, seeds);
}

EvalMetrics Evaluate(const ArenaDef& def, Controller& controller, int episodes) {
  return Summarise(EvaluationEpisodes(def, controller, episodes));
}

RandomController::RandomController(uint64_t seed) {
  Rng rng(seed);
  for (auto& w : state_) w = rng.Next();
}

void RandomController::Act(const Arena& arena, const float*, int* actions) {
  Rng rng;
  rng.set_state(state_);
  for (int i = 0; i < kNumRobots; ++i) actions[i] = int(rng.Below(arena.def().NumActions()));
  for (int k = 0; k < 4; ++k) state_[k] = rng.state()[k];
}

}  // namespace ddq
