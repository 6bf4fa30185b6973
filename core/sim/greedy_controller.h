// The greedy Q-network policy as a Controller (evaluation, rendering).
#pragma once

#include <optional>
#include <string>

#include "core/nn/nn.h"
#include "core/policy/q_policy.h"
#include "core/sim/evaluate.h"
#include "core/sim/suite.h"

namespace ddq {

class GreedyController : public Controller {
 public:
  explicit GreedyController(const nn::Mlp& q) : q_(q) {}
  void Act(const Arena&, const float* obs, int* actions) override {
    GreedyActions(q_, obs, kNumRobots, actions);
  }

 private:
  const nn::Mlp& q_;
};

// The greedy policy `q` on SplitSeed(split, 0..episodes-1), summarised. The trainers evaluate
// on the validation split; reports use the test split.
inline EvalMetrics EvaluateGreedy(const ArenaDef& def, const nn::Mlp& q, int episodes,
                                  EvalSplit split = EvalSplit::kValidation) {
  GreedyController greedy(q);
  return Evaluate(def, greedy, episodes, split);
}

// The suite a run evaluates on (train.eval_suite), read once when the run starts, so that a
// file that cannot be read fails the start and a file edited mid-run changes nothing; empty when
// the run evaluates on its training world.
inline std::optional<Suite> EvalSuiteOf(const ArenaDef& def, const std::string& path) {
  if (path.empty()) return std::nullopt;
  return LoadSuite(def, path);
}

// What the trainers evaluate on: the training world's layouts on `split` (no suite), or every
// family of `suite` on that split, `episodes` shared among them.
inline EvalMetrics EvaluateGreedyFor(const ArenaDef& def, const std::optional<Suite>& suite,
                                     const nn::Mlp& q, int episodes,
                                     EvalSplit split = EvalSplit::kValidation) {
  if (!suite) return EvaluateGreedy(def, q, episodes, split);
  GreedyController greedy(q);
  return EvaluateOnSuite(*suite, greedy, episodes, split);
}

}  // namespace ddq
