#include "core/task/reward.h"

#include <algorithm>

#include "core/base/assignment.h"
#include "core/observation/observation.h"

namespace ddq {

float DistanceReward(const ArenaDef& def, float d) {
  const float bonus = d <= float(def.reach_tolerance) ? float(def.hold_bonus) : 0.0f;
  return -float(def.distance_weight) * d + bonus;
}

namespace {
// -penalty * (1 - gap / margin) while gap < margin, never beyond -penalty; 0 when penalty is 0.
float ProximityRamp(double penalty, double margin, float gap) {
  if (penalty <= 0 || gap >= float(margin)) return 0.0f;
  return -float(penalty) * std::min(1.0f, 1.0f - gap / float(margin));
}
}  // namespace

float ProximityReward(const ArenaDef& def, float centre_distance) {
  return ProximityRamp(def.proximity_penalty, def.proximity_margin,
                       centre_distance - float(def.robot_diameter));
}

float BoxProximityReward(const ArenaDef& def, float gap) {
  return ProximityRamp(def.box_proximity_penalty, def.box_proximity_margin, gap);
}

float StateReward(const ArenaDef& def, float d, const std::array<float, kNumRobots - 1>& others) {
  float r = DistanceReward(def, d);
  // A robot holding its target cannot give way without breaking the formation; the one
  // passing it is the one told to keep clear.
  if (d <= float(def.reach_tolerance)) return r;
  for (float c : others) r += ProximityReward(def, c);
  return r;
}

float StateRewardFromObs(const ArenaDef& def, const float* o) {
  // Robot 0 here is the observing robot; robots 1-2 are the others, at R relative to it. The
  // offset of target j from robot k is G_j - R_k.
  const float scale = float(def.position_scale);
  const Assignment as = AssignmentFromObs(o);
  std::array<float, kNumRobots - 1> others;
  for (int k = 0; k < kNumRobots - 1; ++k)
    others[k] = scale * Length({o[obs::kR + 2 * k], o[obs::kR + 2 * k + 1]});
  return StateReward(def, as.distance[0] * scale, others);
}

bool FormationAchieved(const ArenaDef& def, const std::array<Vec2, kNumRobots>& pos,
                       const std::array<Vec2, kNumTargets>& targets) {
  // With reach_tolerance below half the target spacing, a matching with every distance within
  // tolerance exists iff the least-cost one has it.
  const float tol = float(def.reach_tolerance);
  const Assignment as = LeastCostAssignment([&](int i, int j) {
    return Distance(pos[i], targets[j]) <= tol ? 0.0f : 1.0f;  // count of misses
  });
  return as.total == 0.0f;
}

}  // namespace ddq
