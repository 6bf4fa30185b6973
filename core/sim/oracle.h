// The oracle: a scripted controller that drives each robot to its target under the least-cost
// (geodesic) assignment, with simple robot-robot avoidance, using the same discrete actions as
// the learner. It proves the task is solvable and gives learning a reference.
#pragma once

#include <array>
#include <vector>

#include "core/config/oracle_def.h"
#include "core/sim/arena.h"
#include "core/sim/evaluate.h"

namespace ddq {

class Oracle : public Controller {
 public:
  Oracle(const ArenaDef& arena, const OracleDef& def);
  // Plans for the arena's current episode: distance fields and the geodesic assignment.
  void Reset(const Arena& arena) override;
  // Chooses the robots' actions for the arena's current state.
  void Act(const Arena& arena, const float* obs, int* actions) override;
  void Act(const Arena& arena, int* actions) const;
  const std::array<int, kNumRobots>& assignment() const { return target_of_; }

 private:
  Vec2 DesiredVelocity(const Arena& arena, int robot) const;
  bool StraightClear(const Arena& arena, Vec2 p, Vec2 goal) const;
  ArenaDef arena_def_;
  OracleDef def_;
  std::unique_ptr<FreeSpaceGrid> grid_;
  std::array<std::vector<float>, kNumTargets> field_;
  std::array<int, kNumRobots> target_of_{};
};

}  // namespace ddq
