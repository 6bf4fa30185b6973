// Running whole episodes with a controller and summarising them as the paper does
// (docs/LEARNING.md): achievement rate, mean agent-agent and agent-box collisions, mean total
// reward.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/sim/arena.h"
#include "core/task/metrics.h"

namespace ddq {

// Anything that picks the three robots' actions from an arena's state.
class Controller {
 public:
  virtual ~Controller() = default;
  // Called once at the start of each episode.
  virtual void Reset(const Arena& /*arena*/) {}
  // obs: kNumRobots x kObsDim for the arena's current state; writes kNumRobots actions.
  virtual void Act(const Arena& arena, const float* obs, int* actions) = 0;
};

// One episode of a training curve, as a trainer records it.
struct EpisodeRecord {
  uint64_t episode = 0;
  double total_reward = 0;
  bool achieved = false;
  int agent_collisions = 0;
  int object_collisions = 0;
};

struct EvalPoint {
  uint64_t episode = 0;
  EvalMetrics metrics;
  double wall_seconds = 0;
};

// The held-out layouts, in two disjoint sets. Training seeds come from MixSeed(run.seed, arena,
// episode); these come from two other domain constants, so training never draws them and the
// two sets never share a layout (core/sim/eval_split_test.cc checks both).
//   validation: what the trainers evaluate on while they train; it picks best.ddq and decides
//     early stopping, and every default in the tree was tuned on it. EvalSeed(k) is its k-th.
//   test: touched by nothing that trains or tunes; every reported figure comes from it, and
//     `ddq eval` uses it unless told otherwise.
enum class EvalSplit { kValidation, kTest };
uint64_t EvalSeed(int k);
uint64_t TestSeed(int k);
uint64_t SplitSeed(EvalSplit split, int k);
// "validation" / "test".
const char* EvalSplitName(EvalSplit split);
// Parses "validation" or "test"; throws ConfigError naming the accepted values otherwise.
EvalSplit ParseEvalSplit(const std::string& name);

EvalMetrics Summarise(const std::vector<EpisodeStats>& episodes);

// The best point of a run's evaluations (BetterEval; the earliest of equals), or -1 when there
// is none. Over the validation evaluations a trainer takes, it is the point best.ddq holds.
int BestEvalIndex(const std::vector<EvalPoint>& evals);
// Early stopping (train.early_stop_evals): true when `patience` > 0 and the last `patience`
// evaluations have all failed to beat the best one before them.
bool EarlyStopReached(const std::vector<EvalPoint>& evals, int patience);

// Called after every decision step of an episode, with the episode's index in its run.
using StepObserver = std::function<void(int episode, const Arena& arena)>;

// Plays one whole episode of `arena` from layout `seed` with `controller`; returns its stats.
// The arena keeps the final state (and the trajectory, when recording is on).
EpisodeStats PlayEpisode(Arena& arena, Controller& controller, uint64_t seed,
                         const StepObserver& observer = {}, int episode = 0);

// The same on a given layout (e.g. from a layout file), reset with `seed`.
EpisodeStats PlayEpisode(Arena& arena, Controller& controller, const Layout& layout, uint64_t seed,
                         const StepObserver& observer = {}, int episode = 0);

// `episodes` episodes on a fixed layout, episode k from JitterStarts(layout, EvalSeed(k)).
std::vector<EpisodeStats> LayoutEpisodes(const ArenaDef& def, Controller& controller,
                                         const Layout& layout, int episodes,
                                         const StepObserver& observer = {});

// Runs one episode per seed, in order.
std::vector<EpisodeStats> RunEpisodes(const ArenaDef& def, Controller& controller,
                                      const std::vector<uint64_t>& seeds,
                                      const StepObserver& observer = {});

// One row per episode (index, seed, achieved, total_reward, the four collision counts,
// final_distance, worst_final_distance); throws std::runtime_error naming the file when it
// cannot be written.
void WriteEpisodesCsv(const std::string& path, const std::vector<EpisodeStats>& episodes);

// One episode on each of SplitSeed(split, 0..n-1), in order.
std::vector<EpisodeStats> EvaluationEpisodes(const ArenaDef& def, Controller& controller,
                                             int episodes, const StepObserver& observer = {},
                                             EvalSplit split = EvalSplit::kValidation);

// Where robot-robot contacts happen: one record per contact begun, taken at the end of the step
// it began in. The pair is the closest pair of robots then (the one in contact, unless two
// contacts began in one step). Target distances are under the least-cost assignment.
struct AgentContact {
  int episode = 0;
  uint64_t seed = 0;
  int step = 0;  // decisions taken, 1..episode_steps
  int robot_a = 0, robot_b = 0;
  float centre_distance = 0;                           // metres, end of step
  float target_distance_a = 0, target_distance_b = 0;  // metres to each one's assigned target
  float speed_a = 0, speed_b = 0;                      // commanded speeds, metres/second
};

class AgentContactLog {
 public:
  // A StepObserver that appends this step's new contacts to the log.
  StepObserver Observer();
  const std::vector<AgentContact>& contacts() const { return contacts_; }
  // One row per contact; throws std::runtime_error naming the file when it cannot be written.
  void WriteCsv(const std::string& path) const;

 private:
  std::vector<AgentContact> contacts_;
  int seen_ = 0;  // agent_collisions of the current episode already logged
};

// Episodes on SplitSeed(split, 0..n-1), summarised.
EvalMetrics Evaluate(const ArenaDef& def, Controller& controller, int episodes,
                     EvalSplit split = EvalSplit::kValidation);

// Uniformly random actions from its own seeded stream.
class RandomController : public Controller {
 public:
  explicit RandomController(uint64_t seed);
  void Act(const Arena& arena, const float* obs, int* actions) override;

 private:
  uint64_t state_[4];
};

}  // namespace ddq
