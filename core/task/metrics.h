// Evaluation metrics (docs/LEARNING.md): what an evaluation over fixed layouts reports, the rule
// that says which of two policies is better, and their protobuf form. Shared by the learner, the
// study and the model server, which ranks stored snapshots by the same rule. No Box2D.
#pragma once

#include <vector>

#include "core/task/episode.h"

namespace ddq {

namespace pb {
class EvalMetrics;  // snapshot.proto
}

// Means over evaluation episodes; EvalMetricFields() says what each one means.
struct EvalMetrics {
  int episodes = 0;
  double achievement_rate = 0;
  double agent_collisions = 0;
  double object_collisions = 0;
  double obstacle_collisions = 0;
  double wall_collisions = 0;
  double mean_reward = 0;
  double mean_final_distance = 0;
};

// One evaluation metric, the mean over episodes of one thing an episode's stats say. Its name
// is its key in the JSON, the snapshot's pb::EvalMetrics field and its place in the learner
// status message's eval_metrics.
struct EvalMetricField {
  const char* name;
  double EvalMetrics::*field;
  double (*of_episode)(const EpisodeStats&);
  const char* doc;
};
// Every metric, once, in a fixed order (the status message's). A new metric is a member of
// EvalMetrics, an entry here and a field of the same name in pb::EvalMetrics (a test checks it).
const std::vector<EvalMetricField>& EvalMetricFields();

// True when `a` is a better policy than `b`: higher achievement, then higher mean reward.
bool BetterEval(const EvalMetrics& a, const EvalMetrics& b);

void EvalToProto(const EvalMetrics& e, pb::EvalMetrics* out);
EvalMetrics EvalFromProto(const pb::EvalMetrics& p);

}  // namespace ddq
