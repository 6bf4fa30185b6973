// The distributed learner (DESIGN §2, §6): ingests actors' transitions from ddq/transitions
// into the replay, trains with the learning core (DynaQAgent: DQN or Deep Dyna-Q with
// planning; no second copy of the algorithms), publishes Q weights on ddq/weights, counts the
// actors' episodes from ddq/episodes, evaluates, checkpoints and reports on
// ddq/learner_status.
//
// Flow control: a Learn call (one direct update of batch_size, the model update, K planning
// updates) is allowed once per `batch_size * updates_per_step / samples_per_insert` inserted
// transitions. Transitions are taken off the wire only while inserts are at most
// `insert_slack` ahead of that ratio; otherwise they wait in the reliable KEEP_ALL buffers,
// which fill and hold the actors' writes back (backpressure). Batches acted on weights more
// than `max_policy_lag` updates old are dropped and counted.
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/config/run_config.h"
#include "learner/agent_state.h"
#include "training.h"

namespace ddq {

class ServiceLearner {
 public:
  // `out_dir`: checkpoints in out_dir/checkpoints, results at the end. Throws
  // std::runtime_error when DDS refuses.
  ServiceLearner(const DdqConfig& cfg, std::string out_dir);
  ~ServiceLearner();

  // Loads the newest good checkpoint (falling back past bad ones, which `log` hears about).
  // False when there is none. Throws on a config mismatch.
  bool Resume(const std::function<void(const std::string&)>& log);
  // Trains until the episode budget, `stop`, or (service.idle_exit_seconds) silence. Writes a
  // checkpoint periodically and at the end. `status` hears every status sample published.
  void Run(const std::atomic<bool>* stop,
           const std::function<void(const wire::LearnerStatus&)>& status = {});
  // curve.csv, eval.csv, final.ddq, trajectory.png into out_dir (and best.ddq, written as
  // evaluations come in).
  void WriteResults();

  bool finished() const;  // the episode budget was reached
  const std::vector<EpisodeRecord>& history() const;
  const std::vector<EvalPoint>& evals() const;
  const wire::LearnerStatus& last_status() const;
  EvalMetrics Evaluate(int episodes) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ddq
