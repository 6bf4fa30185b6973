// The greedy Q-network policy as a Controller (evaluation, rendering).
#pragma once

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

// What the trainers evaluate on: the training world's layouts on `split` (suite empty), or every
// family of the suite file `suite` (train.eval_suite) on that split, `episodes` shared among
// them.
inline EvalMetrics EvaluateGreedyFor(const ArenaDef& def, const std::string& suite,
                                     const nn::Mlp& q, int episodes,
                                     EvalSplit split = EvalSplit::kValidation) {
  if (suite.empty()) return EvaluateGreedy(def, q, episodes, split);
  GreedyController greedy(q);
  return EvaluateOnSuite(LoadSuite(def, suite), greedy, episodes, split);
}

}  // namespace ddq
