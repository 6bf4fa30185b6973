// The service learner's evaluations: the greedy policy on the validation layouts at each
// eval point, the list of points, each point's policy kept as snapshots/episode-<N>.ddq, and
// best.ddq rewritten whenever one beats every earlier one (BestEvalIndex).
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "core/config/run_config.h"
#include "core/nn/nn.h"
#include "core/sim/evaluate.h"
#include "core/sim/suite.h"
#include "snapshot.pb.h"

namespace ddq {

class Evaluator {
 public:
  // best.ddq goes to out_dir.
  Evaluator(const DdqConfig& cfg, std::string out_dir);

  // Evaluates `q` (cfg.train.eval_episodes episodes) at `episode`; writes
  // out_dir/snapshots/episode-<episode, 9 digits>.ddq from `snapshot(&metrics)`, and
  // out_dir/best.ddq too when it is the best so far. `written` (when set) hears the snapshot's
  // path.
  const EvalPoint& Run(const nn::Mlp& q, uint64_t episode, double wall_seconds,
                       const std::function<pb::Snapshot(const EvalMetrics*)>& snapshot,
                       const std::function<void(const std::string&)>& written = {});
  // The metrics alone (no point recorded, nothing written).
  EvalMetrics Measure(const nn::Mlp& q, int episodes) const;

  const std::vector<EvalPoint>& points() const { return points_; }
  // Restored points count as earlier points: best.ddq is only rewritten by a better one.
  std::vector<EvalPoint>& points() { return points_; }

 private:
  DdqConfig cfg_;
  std::optional<Suite> suite_;  // train.eval_suite, read once
  std::string out_dir_;
  std::vector<EvalPoint> points_;
};

}  // namespace ddq
