#include "core/sim/evaluate.h"

#include <fstream>
#include <limits>
#include <stdexcept>

#include "core/base/rng.h"
#include "core/config/config.h"
#include "core/sim/layout_file.h"

namespace ddq {

uint64_t EvalSeed(int k) { return MixSeed(0x45564C5345454453ull /* "EVLSEEDS" */, uint64_t(k)); }
uint64_t TestSeed(int k) { return MixSeed(0x5445535453454544ull /* "TESTSEED" */, uint64_t(k)); }
uint64_t SplitSeed(EvalSplit split, int k) {
  return split == EvalSplit::kTest ? TestSeed(k) : EvalSeed(k);
}

const char* EvalSplitName(EvalSplit split) {
  return split == EvalSplit::kTest ? "test" : "validation";
}

EvalSplit ParseEvalSplit(const std::string& name) {
  if (name == "test") return EvalSplit::kTest;
  if (name == "validation") return EvalSplit::kValidation;
  throw ConfigError("evaluation split '" + name + "' is not one of: validation, test");
}

EvalMetrics Summarise(const std::vector<EpisodeStats>& eps) {
  EvalMetrics m;
  m.episodes = int(eps.size());
  if (eps.empty()) return m;
  const double n = double(eps.size());
  for (const EvalMetricField& f : EvalMetricFields()) {
    double sum = 0;
    for (const EpisodeStats& e : eps) sum += f.of_episode(e);
    m.*f.field = sum / n;
  }
  return m;
}

int BestEvalIndex(const std::vector<EvalPoint>& evals) {
  int best = -1;
  for (size_t k = 0; k < evals.size(); ++k)
    if (best < 0 || BetterEval(evals[k].metrics, evals[size_t(best)].metrics)) best = int(k);
  return best;
}

bool EarlyStopReached(const std::vector<EvalPoint>& evals, int patience) {
  if (patience <= 0 || evals.empty()) return false;
  return int(evals.size()) - 1 - BestEvalIndex(evals) >= patience;
}

EpisodeStats PlayEpisode(Arena& arena, Controller& controller, uint64_t seed,
                         const StepObserver& observer, int episode) {
  return PlayEpisode(arena, controller, GenerateLayout(arena.def(), seed), seed, observer, episode);
}

std::vector<EpisodeStats> LayoutEpisodes(const ArenaDef& def, Controller& controller,
                                         const Layout& layout, int episodes,
                                         const StepObserver& observer) {
  std::vector<EpisodeStats> out;
  Arena arena(def);
  for (int k = 0; k < episodes; ++k)
    out.push_back(PlayEpisode(arena, controller, JitterStarts(def, layout, EvalSeed(k)),
                              EvalSeed(k), observer, k));
  return out;
}

EpisodeStats PlayEpisode(Arena& arena, Controller& controller, const Layout& layout, uint64_t seed,
                         const StepObserver& observer, int episode) {
  float obs[kNumRobots * kObsDim];
  int actions[kNumRobots];
  float rewards[kNumRobots];
  arena.Reset(layout, seed);
  controller.Reset(arena);
  for (bool done = false; !done;) {
    arena.Observe(obs);
    controller.Act(arena, obs, actions);
    done = arena.Step(actions, rewards);
    if (observer) observer(episode, arena);
  }
  return arena.stats();
}

std::vector<EpisodeStats> RunEpisodes(const ArenaDef& def, Controller& controller,
                                      const std::vector<uint64_t>& seeds,
                                      const StepObserver& observer) {
  std::vector<EpisodeStats> out;
  Arena arena(def);
  for (uint64_t seed : seeds)
    out.push_back(PlayEpisode(arena, controller, seed, observer, int(out.size())));
  return out;
}

StepObserver AgentContactLog::Observer() {
  return [this](int episode, const Arena& arena) {
    if (arena.step() == 1) seen_ = 0;
    const int now = arena.stats().agent_collisions;
    if (now <= seen_) return;
    AgentContact c;
    c.episode = episode;
    c.seed = arena.stats().seed;
    c.step = arena.step();
    c.centre_distance = std::numeric_limits<float>::max();
    for (int i = 0; i < kNumRobots; ++i)
      for (int j = i + 1; j < kNumRobots; ++j) {
        const float d = Distance(arena.position(i), arena.position(j));
        if (d < c.centre_distance) c.centre_distance = d, c.robot_a = i, c.robot_b = j;
      }
    const Assignment as = arena.CurrentAssignment();
    c.target_distance_a = as.distance[c.robot_a], c.target_distance_b = as.distance[c.robot_b];
    c.speed_a = Length(arena.velocity(c.robot_a)), c.speed_b = Length(arena.velocity(c.robot_b));
    for (; seen_ < now; ++seen_) contacts_.push_back(c);
  };
}

void AgentContactLog::WriteCsv(const std::string& path) const {
  std::ofstream out(path);
  out << "episode,seed,step,robot_a,robot_b,centre_distance,target_distance_a,"
         "target_distance_b,speed_a,speed_b\n";
  for (const AgentContact& c : contacts_)
    out << c.episode << ',' << c.seed << ',' << c.step << ',' << c.robot_a << ',' << c.robot_b
        << ',' << c.centre_distance << ',' << c.target_distance_a << ',' << c.target_distance_b
        << ',' << c.speed_a << ',' << c.speed_b << '\n';
  out.flush();
  if (!out) throw std::runtime_error("cannot write the contacts CSV " + path);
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

std::vector<EpisodeStats> EvaluationEpisodes(const ArenaDef& def, Controller& controller,
                                             int episodes, const StepObserver& observer,
                                             EvalSplit split) {
  std::vector<uint64_t> seeds;
  for (int k = 0; k < episodes; ++k) seeds.push_back(SplitSeed(split, k));
  return RunEpisodes(def, controller, seeds, observer);
}

EvalMetrics Evaluate(const ArenaDef& def, Controller& controller, int episodes, EvalSplit split) {
  return Summarise(EvaluationEpisodes(def, controller, episodes, {}, split));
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
