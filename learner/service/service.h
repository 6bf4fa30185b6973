// The distributed learner's node (docs/ARCHITECTURE.md, docs/SERVICE.md): ingests actors'
// transitions from ddq/transitions into the replay, trains with the learning core (DynaQAgent: DQN
// or Deep Dyna-Q with planning; no second copy of the algorithms), publishes Q weights on
// ddq/weights, counts the actors' episodes from ddq/episodes, evaluates, checkpoints and reports on
// ddq/learner_status.
//
// It owns its participant and endpoints (the DDS role implementations of core/dds/roles_dds.h
// and the status writer) and calls the pieces that are not transport: FlowControl
// (flow_control.h: samples per insert and backpressure), Evaluator (evaluator.h: eval points and
// best.ddq) and CheckpointDir (learner/checkpoint_dir.h). Batches acted on weights more than
// `max_policy_lag` updates old are dropped and counted.
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/config/run_config.h"
#include "core/group/group.h"
#include "idl/training_fwd.h"
#include "learner/agent_state.h"

namespace ddq {

// How a learner's start treats the checkpoints already in its run folder.
enum class LearnerStart {
  kNew,     // refuse (ConfigError) when there are any: they are an earlier run's
  kResume,  // continue from the newest good one (none: start fresh)
  kFresh,   // delete them, then start fresh
};

class ServiceLearner {
 public:
  // `out_dir`: checkpoints in out_dir/checkpoints, results at the end. Throws
  // std::runtime_error when DDS refuses.
  //
  // With a `group` of P > 1 (docs/SCALING.md, "The learner group"), this is member `rank` of P
  // learners that train one set of networks: each ingests its own actors' transitions
  // (dds::TransitionsTopic(rank)) into its own replay shard, and every update's gradients are
  // averaged over the group. Member 0 is the learner the run sees: it counts the episodes, owns
  // the schedule, evaluates, publishes weights, status and snapshots, and writes the results into
  // `out_dir`. Member r > 0 keeps its checkpoints (its shard) in out_dir/member-<r>. Every loop
  // turn the members agree, in one small all-reduce, on whether all can learn, the episode count,
  // stop, the end, and when to checkpoint; at every eval point they check that their Q-networks
  // hash the same. A member that dies ends the group: the survivors (mpirun or Slurm signal them,
  // and their collectives give up: GroupAborted) write a checkpoint each and Run throws.
  ServiceLearner(const DdqConfig& cfg, std::string out_dir, LearnerGroup* group = nullptr);
  ~ServiceLearner();

  // Pushes every snapshot the run writes (and those already in out_dir/snapshots) to the model
  // server at `url` with the push `token`, from a thread of its own (snapshot_publisher.h);
  // `ca_cert_file` is the CA to trust for https (empty: the system's).
  void PublishTo(const std::string& url, const std::string& token,
                 const std::string& ca_cert_file = "");
  // Loads the newest good checkpoint (falling back past bad ones, which `log` hears about).
  // False when there is none. Throws on a config mismatch.
  bool Resume(const std::function<void(const std::string&)>& log);
  // The start `how` asks for, before Run. A new run beside an old run's checkpoints would lose
  // its own to pruning (the old ones have the higher episode numbers), and a later resume would
  // pick the old run: kNew refuses, naming the newest and both ways on. Returns whether a
  // checkpoint was resumed.
  bool Begin(LearnerStart how, const std::function<void(const std::string&)>& log);
  // Trains until the episode budget, `stop`, or (service.idle_exit_seconds) silence. Writes a
  // checkpoint periodically and at the end. `status` hears every status sample published.
  void Run(const std::atomic<bool>* stop,
           const std::function<void(const wire::LearnerStatus&)>& status = {});
  // Ends Run at its next turn, from another thread (as a set `stop` flag does).
  void Stop();
  // curve.csv, eval.csv, final.ddq, trajectory.png into out_dir (and best.ddq and
  // snapshots/episode-N.ddq, written as evaluations come in); then gives the publisher up to 10 s
  // (2 s when stopped before the budget) to push what it has left.
  void WriteResults();

  bool finished() const;  // the episode budget was reached
  bool leader() const;    // alone, or member 0 of a group
  const std::vector<EpisodeRecord>& history() const;
  const std::vector<EvalPoint>& evals() const;
  const wire::LearnerStatus& last_status() const;
  EvalMetrics Evaluate(int episodes) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ddq
