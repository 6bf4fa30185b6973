// `ddq bridge`: trained policies drive the robots over ROS 2, behind a safety layer
// (docs/BRIDGE.md). For each team of three robots (robot k is in team k / 3) it
//   subscribes  rt/robot<k>/pose     geometry_msgs/PoseStamped (the ceiling camera)
//               rt/team<t>/layout    ddq_msgs/Layout, latched (unless the layouts come from a file)
//               rt/estop             std_msgs/Bool: true latches the e-stop for every robot
//               rt/estop_reset       std_msgs/Bool: true releases it (a false on rt/estop never
//               does) rt/robot<k>/enable   std_msgs/Bool: the per-robot enable
//   publishes   rt/robot<k>/cmd_vel  geometry_msgs/Twist, body frame, at bridge.command_hz
//               rt/bridge/status     ddq_msgs/BridgeStatus, at bridge.status_hz
// Each decision step (the arena's decision_dt) it builds the 30-float observations from the
// newest poses (the virtual lidar included), runs the greedy policy and the arena's velocity
// model; every tick the safety filter (bridge_core.h) turns the step's velocity into each
// robot's twist. What each robot is sent, and why, is FleetControl's (fleet_control.h), which
// knows no DDS. Types and QoS are ROS 2's (idl/ros2, Channel::kRos2); the domain ROS_DOMAIN_ID's.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <vector>

#include "bridge/bridge_core.h"
#include "bridge/fleet_control.h"
#include "bridge/policy_feed.h"
#include "core/config/run_config.h"

namespace ddq {

struct BridgeOptions {
  int teams = 1;
  // Non-empty: team t drives on layouts[t % size] and reads no layout topic.
  std::vector<FieldLayout> layouts;
  std::vector<int> disabled;    // robots disabled at start (rt/robot<k>/enable turns them on)
  bool record_latency = false;  // keep every pose-taken -> Twist-written latency (the benchmark)
};

class BridgeNode {
 public:
  // `ros`: the robots' DDS participant (domain, transport). Throws std::runtime_error when DDS
  // refuses, ConfigError on bad options.
  BridgeNode(const DdqConfig& cfg, const DdsDef& ros, std::unique_ptr<PolicyFeed> feed,
             const BridgeOptions& options);
  // Publishes zero to every robot before its writers go.
  ~BridgeNode();

  // Ticks at bridge.command_hz until `stop` (or Stop()); `max_seconds` > 0 bounds it. On an
  // exception in a tick it publishes zero to every robot and rethrows.
  void Run(const std::atomic<bool>* stop, double max_seconds = 0);
  void Stop() { stop_ = true; }
  // One tick now: inputs, decisions, safety, one Twist per robot.
  void Tick();
  // Zero to every robot now, waiting (up to `seconds`) until the robots' readers have it.
  void StopAll(double seconds = 1.0);

  // Thread-safe controls and views, for ddq fleet and tests.
  void SetEnabled(int robot, bool on);
  void ResetEstop();
  TeamProgress progress(int team) const;
  BridgeCounters counters() const;
  bool estop() const;
  uint64_t policy_version() const;
  std::vector<double> TakeLatenciesMs();
  int robots() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::atomic<bool> stop_{false};
};

}  // namespace ddq
