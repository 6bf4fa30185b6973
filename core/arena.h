// The formation-change arena (DESIGN §4): a Box2D 2.4 world with three omnidirectional robots,
// two transport boxes and two obstacles, plus the task on top of it (observation, reward,
// success). Box2D types stay in arena.cc.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "core/arena_def.h"
#include "core/assignment.h"
#include "core/layout.h"

namespace ddq {

struct EpisodeStats {
  uint64_t seed = 0;
  int steps = 0;
  double total_reward = 0;    // summed over robots and steps (the paper's Fig. 13 value)
  bool achieved = false;      // every target held by a distinct robot at the final step
  int agent_collisions = 0;   // robot-robot contacts begun
  int object_collisions = 0;  // robot-box contacts begun
  int obstacle_collisions = 0;
  int wall_collisions = 0;
  float final_distance = 0;   // metres, summed under the least-cost assignment at the end
  float worst_final_distance = 0;  // metres, the farthest robot's under that assignment
};

class Arena {
 public:
  explicit Arena(const ArenaDef& def);
  ~Arena();
  Arena(const Arena&) = delete;
  Arena& operator=(const Arena&) = delete;
  Arena(Arena&&) noexcept;
  Arena& operator=(Arena&&) noexcept;

  // Starts an episode on the layout drawn from `seed`.
  void Reset(uint64_t seed);
  // Starts an episode on a given layout (hand-made layouts in tests, fixed render layouts).
  void Reset(const Layout& layout, uint64_t seed);

  // One decision: `actions[kNumRobots]` in [0, NumActions()). Writes each robot's reward.
  // Returns true when the episode has ended (after episode_steps decisions).
  bool Step(const int* actions, float* rewards);

  // Observations of all robots, kNumRobots x kObsDim floats, in the paper's order:
  // P(x,y), V(x,y), G1-3(x,y), R1-2(x,y), L1-16.
  void Observe(float* out) const;

  const ArenaDef& def() const;
  const Layout& layout() const;
  const EpisodeStats& stats() const;
  int step() const;
  bool done() const;
  Vec2 position(int robot) const;
  // The commanded (filtered) velocity, metres/second.
  Vec2 velocity(int robot) const;
  // Least-cost assignment of the current positions to the targets.
  Assignment CurrentAssignment() const;
  // True if every target is held by a distinct robot now.
  bool Achieved() const;

  // Normalised lidar ranges (kNumLidarRays values in [0,1]) from point p, by the configured
  // method or an explicit one; the two must agree.
  void Lidar(Vec2 p, float* out) const;
  void LidarAnalytic(Vec2 p, float* out) const;
  void LidarBox2d(Vec2 p, float* out) const;

  // Bitwise hash of the whole dynamic state (bodies, commands, counters, layout).
  uint64_t StateHash() const;

  // Records each robot's position at every substep while on (for rendering).
  void set_record(bool on);
  const std::vector<std::array<Vec2, kNumRobots>>& trajectory() const;

  // Test hook: place robot i at p with commanded velocity v.
  void SetRobotState(int robot, Vec2 p, Vec2 v);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The analytic lidar from point p against the field walls and these rectangles (boxes then
// obstacles): what Arena::LidarAnalytic computes, for callers without an Arena (world models).
void LidarScan(const ArenaDef& def, const std::array<Obb, kNumBoxes + kNumObstacles>& rects,
               Vec2 p, float* out);

// The acceleration vector (m/s^2) of a discrete action: 0 is zero, k >= 1 points at
// angle 2 pi (k-1) / action_directions.
Vec2 ActionAcceleration(const ArenaDef& def, int action);
// The distance part of a robot's learning signal at distance d (metres) from its assigned
// target: -distance_weight * d, plus hold_bonus when d is within reach_tolerance. The arena and
// the structured world model both use this, so imagined rewards match real ones.
float DistanceReward(const ArenaDef& def, float d);
// The proximity part of a robot's learning signal for one other robot whose centre is
// centre_distance metres away: -proximity_penalty * (1 - gap / proximity_margin) while the
// edge-to-edge gap is under proximity_margin, else 0.
float ProximityReward(const ArenaDef& def, float centre_distance);
// The part of a robot's learning signal that the state alone fixes: DistanceReward at d plus
// ProximityReward for each other robot (centre distances in `others`). The arena and the
// structured world model both use this, so imagined rewards match real ones.
float StateReward(const ArenaDef& def, float d, const std::array<float, kNumRobots - 1>& others);
// The learning-signal ramp for one box at edge-to-edge `gap` metres (ArenaDef::box_proximity_*).
float BoxProximityReward(const ArenaDef& def, float gap);
// The velocity model: damp, add a dt, clamp to max_speed, then the first-order low-pass.
Vec2 NextVelocity(const ArenaDef& def, Vec2 v, int action);

}  // namespace ddq
