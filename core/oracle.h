// The oracle: a scripted controller that drives each robot to its target under the least-cost
// (geodesic) assignment, with simple robot-robot avoidance, using the same discrete actions as
// the learner. It proves the task is solvable and gives learning a reference.
#pragma once

#include <array>
#include <vector>

#include "core/arena.h"
#include "core/config.h"
#include "core/evaluate.h"

namespace ddq {

struct OracleDef {
  double grid_cell = 0.03;      // metres per cell of the planning grid
  double clearance = 0.04;      // metres kept between a robot's edge and static bodies
  double lookahead = 0.25;      // metres along the path to aim at
  double braking = 0.2;         // metres/second^2 assumed for stopping (below acceleration: lag)
  double avoid_radius = 0.22;   // metres; closer robots repel each other
  double approach_gain = 1.0;   // fraction of the remaining distance to cover per decision
};
void VisitOracleDef(OracleDef& def, FieldVisitor& v);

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
