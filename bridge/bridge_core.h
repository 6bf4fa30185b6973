// The bridge's logic, free of DDS (docs/BRIDGE.md): one team's pilot, which turns the greedy
// policy's decisions into the arena's velocities at the command rate, and each robot's safety
// filter (speed and acceleration limits, the geofence, non-finite guards), which turns a
// world-frame velocity into the body-frame twist a robot is sent. bridge_node.h puts them on
// ROS 2's topics.
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "core/config/bridge_def.h"
#include "core/kinematics/frames.h"
#include "core/nn/nn.h"
#include "core/observation/observation.h"

namespace ddq {

// One team's field as the bridge knows it: the field's size, the static rectangles (boxes, then
// obstacles) and the targets, metres from the field's lower-left corner.
struct FieldLayout {
  double width = 0, height = 0;
  StaticRectSet rects{};
  std::array<Vec2, kNumTargets> targets{};
};

// A robot's pose as the camera reports it: position in metres, heading in radians.
struct RobotPose {
  Vec2 position{};
  double heading = 0;
};

// Why a robot is sent what it is sent; the status topic's `state` codes.
enum class RobotState : uint8_t {
  kDriving = 0,    // the policy's command, through the safety filter
  kFinished = 1,   // bridge.max_decisions reached on this layout: zero
  kNoPolicy = 2,   // no valid policy yet: zero
  kNoLayout = 3,   // no valid layout for the team yet: zero
  kNoPose = 4,     // a robot of the team has never reported a pose: zero
  kStalePose = 5,  // a robot of the team has a pose older than bridge.pose_timeout: zero
  kEstop = 6,      // the latched e-stop: zero
  kDisabled = 7,   // this robot is disabled: zero
  kFault = 8,      // a non-finite command was computed: zero
};
const char* Name(RobotState s);

// Bits of the status topic's `limits`: what the safety filter changed in this tick's command.
enum SafetyLimit : uint32_t {
  kLimitSpeed = 1,
  kLimitAcceleration = 2,
  kLimitGeofence = 4,
  kLimitAngular = 8,
};

// The geofence: `v` (world frame, m/s) for a robot centred at `p`, with every component removed
// that would bring the robot's edge within bridge.field_margin of the field's edge, or within
// bridge.body_margin of a rectangle, inside bridge.geofence_horizon seconds. Motion away from
// or along a boundary is kept. `cut` (may be null) is set when anything was removed.
Vec2 Geofence(const BridgeDef& def, double robot_radius, const FieldLayout& field, Vec2 p, Vec2 v,
              bool* cut);

// One robot's safety filter: keeps the last command for the acceleration limit.
class SafetyFilter {
 public:
  SafetyFilter(const BridgeDef& def, double robot_radius);
  // The world-frame velocity `v` the pilot wants for a robot at `pose`: speed-limited,
  // acceleration-limited against the last command, fenced, and turned into the body frame, with
  // the heading hold's angular speed. `limits` gets the SafetyLimit bits of what changed. A
  // non-finite input or result gives a stop, and false.
  bool Filter(Vec2 v, const RobotPose& pose, const FieldLayout& field, BodyTwist* out,
              uint32_t* limits);
  // A stop: zero at once (stops skip the acceleration limit); the next command ramps from zero.
  BodyTwist Stop();

 private:
  BridgeDef def_;
  double radius_, dt_;
  Vec2 last_{};  // the last command's world-frame linear velocity
};

// One team's pilot: a decision every arena.decision_dt (every TicksPerDecision() command ticks),
// the greedy policy's actions through the arena's velocity model, and in between the command
// the interpolation gives.
class TeamPilot {
 public:
  // `policy_arena`: the arena the policy was trained in (its actions, scales and dynamics).
  TeamPilot(const ArenaDef& policy_arena, const BridgeDef& def);
  // Back to rest: velocities zero, the next tick decides, the decision count restarts when
  // `new_layout`.
  void Reset(bool new_layout);
  void set_arena(const ArenaDef& policy_arena);
  // True when this tick starts a decision step.
  bool DecisionDue() const { return ticks_since_ < 0 || ticks_since_ >= TicksPerDecision(); }
  // The decision: the observation from `positions`, the pilot's own commanded velocities and
  // `field`, the greedy actions of `q`, and the velocity model's next targets.
  void Decide(const nn::Mlp& q, const std::array<Vec2, kNumRobots>& positions,
              const FieldLayout& field, const LidarScene& scene);
  // Robot i's world-frame velocity for this tick (the one that runs until the next), then
  // advances the tick count. Call once per tick, after Decide on a decision tick.
  std::array<Vec2, kNumRobots> Advance();
  // Robot i stands still (disabled, or a fault): its velocities are zero from now on, so the
  // observations the others see and its own next decision start from rest.
  void Halt(int i);
  int TicksPerDecision() const;
  int decisions() const { return decisions_; }
  const std::array<int, kNumRobots>& actions() const { return actions_; }
  // The velocities the observation uses: what the arena's robots would be commanded now.
  const std::array<Vec2, kNumRobots>& commanded() const { return v1_; }

 private:
  ArenaDef arena_;
  BridgeDef def_;
  std::array<Vec2, kNumRobots> v0_{}, target_{}, v1_{};  // at the decision, filter input, at end
  std::array<int, kNumRobots> actions_{};
  int ticks_since_ = -1, decisions_ = 0;
};

// True when every parameter of `q` is finite.
bool AllFinite(const nn::Mlp& q);

}  // namespace ddq
