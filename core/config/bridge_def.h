// BridgeDef: the bridge that drives the robots over ROS 2 (bridge/, docs/BRIDGE.md), YAML section
// `bridge`: the command rate, how a decision's velocity is spread over it, and the safety layer's
// limits. Like the twin, it is not part of a training run: a checkpoint resumes whatever it says.
#pragma once

#include "core/config/config.h"

namespace ddq {

// Within a decision step: kLowpass runs the arena's low-pass filter continuously, so the command
// reaches the arena's velocity at the step's end; kHold sends that velocity at once.
enum class CommandInterpolation { kLowpass, kHold };

struct BridgeDef {
  double command_hz = 20;  // Twist messages per robot per second
  CommandInterpolation interpolation = CommandInterpolation::kHold;  // chosen on validation layouts
  // --- The safety layer (docs/BRIDGE.md) ---
  double pose_timeout = 0.5;       // seconds: an older pose means zero velocity
  double max_speed = 0.35;         // m/s, on the published linear velocity
  double max_acceleration = 2.5;   // m/s^2 between published commands
  double max_angular_speed = 0.5;  // rad/s
  double heading_gain = 1.0;       // 1/s: angular.z = -gain * heading (keeps the robot square)
  double field_margin = 0.05;      // metres kept between a robot's edge and the field's edge
  double body_margin = 0.005;      // metres kept between a robot's edge and a box or obstacle
  double geofence_horizon = 0.2;   // seconds of travel the geofence looks ahead
  double status_hz = 2;            // rt/bridge/status messages per second
  double policy_poll_seconds = 5;  // a model server URL's latest/best is re-checked this often
  int max_decisions = 0;           // decisions per layout before a team stops (0: no limit)
};

inline void VisitBridgeDef(BridgeDef& d, FieldVisitor& v) {
  v.Field("command_hz", d.command_hz, 1.0, 1000.0,
          "Twist messages per robot per second (a multiple of 1/arena.decision_dt keeps decisions "
          "on ticks)");
  v.Enum("interpolation", d.interpolation,
         {{"lowpass", CommandInterpolation::kLowpass}, {"hold", CommandInterpolation::kHold}},
         "within a decision step: lowpass runs the arena's low-pass filter continuously (it "
         "reaches the arena's velocity at the step's end); hold sends that velocity at once");
  v.Field("pose_timeout", d.pose_timeout, 0.01, 10.0,
          "seconds: a robot whose newest pose (by arrival) is older stops, and so does its team");
  v.Field("max_speed", d.max_speed, 0.0, 10.0, "metres/second: the linear speed limit");
  v.Field("max_acceleration", d.max_acceleration, 0.01, 100.0,
          "metres/second^2: the limit on the change between published commands (stops are "
          "immediate)");
  v.Field("max_angular_speed", d.max_angular_speed, 0.0, 20.0, "radians/second");
  v.Field("heading_gain", d.heading_gain, 0.0, 20.0,
          "1/second: angular.z = -gain x heading, so a robot that turned turns back (0: off)");
  v.Field("field_margin", d.field_margin, 0.0, 1.0,
          "metres: the geofence keeps a robot's edge this far inside the field");
  v.Field("body_margin", d.body_margin, 0.0, 0.5,
          "metres: the geofence keeps a robot's edge this far from a box or obstacle (below "
          "arena.grasp_standoff, or grasp points are out of reach)");
  v.Field("geofence_horizon", d.geofence_horizon, 0.001, 5.0,
          "seconds: the geofence slows a robot that would cross its margin within this time");
  v.Field("status_hz", d.status_hz, 0.1, 100.0, "rt/bridge/status messages per second");
  v.Field("policy_poll_seconds", d.policy_poll_seconds, 0.0, 3600.0,
          "seconds between checks of a model server's latest/best for a new policy (0: never)");
  v.Field("max_decisions", d.max_decisions, 0, 1000000,
          "decisions per layout after which a team stops (0: no limit; ddq fleet: an episode)");
}

}  // namespace ddq
