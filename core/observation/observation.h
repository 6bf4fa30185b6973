// The observation library: what a robot's policy sees (docs/ARENA.md, paper §3.2 and Fig. 8-10), as
// pure functions of poses and the static layout. The Box2D arena, the structured world model
// and the bridge to the real robots all build the 30 floats here. It does not link Box2D.
#pragma once

#include <array>

#include "core/base/assignment.h"
#include "core/base/geometry.h"
#include "core/config/arena_def.h"

namespace ddq {

// The static rectangles of one layout: the two boxes, then the kMaxObstacles obstacle slots
// (an absent obstacle is all zero, see Present in core/base/geometry.h; the lidar skips it).
using StaticRectSet = std::array<Obb, kNumBoxes + kMaxObstacles>;

// Offsets into one robot's kObsDim floats, in the paper's order.
namespace obs {
inline constexpr int kP = 0;   // own position, 2 floats: (p - field centre) / position_scale
inline constexpr int kV = 2;   // own commanded velocity, 2 floats: v / max_speed
inline constexpr int kG = 4;   // the 3 targets relative to the robot, 6 floats (/ position_scale)
inline constexpr int kR = 10;  // the 2 other robots relative to it, 4 floats (/ position_scale)
inline constexpr int kL = 14;  // the 16 lidar ranges in [0, 1] (distance / lidar_range)
static_assert(kL + kNumLidarRays == kObsDim);
}  // namespace obs

// The static rectangles prepared for the analytic lidar (cosines, bounding radii). Build it once
// per layout; scans then cost a few slab tests per ray.
class LidarScene {
 public:
  LidarScene() = default;
  explicit LidarScene(const StaticRectSet& rects);
  // Normalised ranges (kNumLidarRays values in [0, 1]) from point p to the nearest wall of the
  // def's field or rectangle. Robots are transparent to the lidar.
  void Scan(const ArenaDef& def, Vec2 p, float* out) const;

 private:
  struct Rect {
    Vec2 center, half;
    float c = 1, s = 0;  // cos and sin of the rectangle's angle
    float radius = 0;    // of its circumscribed circle
  };
  std::array<Rect, kNumBoxes + kMaxObstacles> rects_{};
  int count_ = 0;  // present rectangles, packed at the front of rects_
};

// The analytic lidar from p against the field walls and `rects`, without a prepared scene (the
// world model, which sees a different layout in every sample).
void LidarScan(const ArenaDef& def, const StaticRectSet& rects, Vec2 p, float* out);

// The G1-3 order for robot i: its own assigned target first, then the others in index order
// (TargetOrder::kAssigned), or 0, 1, 2 (kIndex).
std::array<int, kNumTargets> TargetOrderFor(const ArenaDef& def, const Assignment& as, int robot);

// All robots' observations, kNumRobots x kObsDim floats: P(x,y), V(x,y), G1-3(x,y), R1-2(x,y),
// L1-16. Positions and targets in metres from the field's lower-left corner, velocities the
// commanded (filtered) ones in metres/second.
void BuildObservation(const ArenaDef& def, const std::array<Vec2, kNumRobots>& positions,
                      const std::array<Vec2, kNumRobots>& velocities,
                      const std::array<Vec2, kNumTargets>& targets, const LidarScene& scene,
                      float* out);

// The least-cost assignment seen from one robot's observation: robot 0 is the observer, robots
// 1-2 the others at R relative to it. Distances are in observation units (/ position_scale).
Assignment AssignmentFromObs(const float* obs);
// Re-sorts G1-3 so that the observer's assigned target comes first, as TargetOrder::kAssigned
// does after the robot has moved.
void PutAssignedTargetFirst(float* obs);

}  // namespace ddq
