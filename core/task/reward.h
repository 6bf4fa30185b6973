// The formation-change task on top of the physics (docs/ARENA.md, paper §3.1 and §4.2): the
// learning signal's terms and the success test, as pure functions of positions and observations.
// The Box2D arena and the structured world model both use them, so imagined rewards match real
// ones. It does not link Box2D.
#pragma once

#include <array>

#include "core/base/geometry.h"
#include "core/config/arena_def.h"

namespace ddq {

// The distance part of a robot's learning signal at distance d (metres) from its assigned
// target: -distance_weight * d, plus hold_bonus when d is within reach_tolerance.
float DistanceReward(const ArenaDef& def, float d);
// The proximity part of a robot's learning signal for one other robot whose centre is
// centre_distance metres away: -proximity_penalty * (1 - gap / proximity_margin) while the
// edge-to-edge gap is under proximity_margin, else 0.
float ProximityReward(const ArenaDef& def, float centre_distance);
// The part of a robot's learning signal that the state alone fixes: DistanceReward at d plus
// ProximityReward for each other robot (centre distances in `others`).
float StateReward(const ArenaDef& def, float d, const std::array<float, kNumRobots - 1>& others);
// The learning-signal ramp for one box at edge-to-edge `gap` metres (ArenaDef::box_proximity_*).
float BoxProximityReward(const ArenaDef& def, float gap);
// StateReward computed from one robot's own observation alone (targets G relative to it, the
// other robots R relative to it).
float StateRewardFromObs(const ArenaDef& def, const float* obs);

// True when every target is held by a distinct robot: a robot centre within reach_tolerance.
bool FormationAchieved(const ArenaDef& def, const std::array<Vec2, kNumRobots>& positions,
                       const std::array<Vec2, kNumTargets>& targets);

}  // namespace ddq
