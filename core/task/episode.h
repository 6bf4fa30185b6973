// One episode's outcome, as the arena counts it and the roles report it (docs/ARENA.md-5).
#pragma once

#include <cstdint>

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
  float final_distance = 0;        // metres, summed under the least-cost assignment at the end
  float worst_final_distance = 0;  // metres, the farthest robot's under that assignment
};

}  // namespace ddq
