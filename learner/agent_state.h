// What the synchronous trainer and the distributed learner both store: the agent's networks,
// optimisers, RNG streams, replay and counters in a checkpoint, the training curve and eval
// points, and the snapshot of the policy. One copy of each conversion, used by both.
#pragma once

#include <vector>

#include "checkpoint.pb.h"
#include "core/config/run_config.h"
#include "core/sim/evaluate.h"
#include "learner/dyna_q.h"

namespace ddq {

// The agent's learning state: networks, Adam states, RNG streams, update counters and (when
// `with_replay`) the replay buffer.
void SaveAgentState(const DynaQAgent& agent, bool with_replay, pb::Checkpoint* out);
// Inverse of SaveAgentState. Throws SnapshotError when the checkpoint does not fit the agent
// or holds no replay buffer.
void RestoreAgentState(const pb::Checkpoint& c, DynaQAgent* agent);

void SaveCurves(const std::vector<EpisodeRecord>& history, const std::vector<EvalPoint>& evals,
                pb::Checkpoint* out);
void RestoreCurves(const pb::Checkpoint& c, std::vector<EpisodeRecord>* history,
                   std::vector<EvalPoint>* evals);

// The policy (and world model) as a snapshot, with the resolved config and counters.
pb::Snapshot AgentSnapshot(const DynaQAgent& agent, const DdqConfig& cfg, uint64_t version,
                           uint64_t env_steps, uint64_t episodes, const EvalMetrics* eval);

// Protobuf refuses messages of 2 GiB or more, and a checkpoint holds the whole replay ring. Returns
// `cfg`, or throws ConfigError naming learner.replay_capacity when (with
// train.checkpoint_replay) a checkpoint could not be written; called before the replay is
// allocated, so that the run is refused at once rather than at its first checkpoint.
const DdqConfig& CheckpointableConfig(const DdqConfig& cfg);

// Refuses a checkpoint of another format or another run (SameRun); names the difference.
void CheckCheckpointFits(const pb::Checkpoint& c, uint32_t format, const DdqConfig& cfg);

// Moving average and achievement rate of the last `window` episodes.
void RecentAverages(const std::vector<EpisodeRecord>& history, int window, double* mean_reward,
                    double* achievement_rate);

}  // namespace ddq
