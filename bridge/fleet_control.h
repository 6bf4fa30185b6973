// The bridge's fleet without DDS (docs/BRIDGE.md): what every robot is sent, and why. It holds
// the policy in use, the latched e-stop, each robot's pose, enable and safety filter, and each
// team's layout and pilot, and it decides each tick whether a team drives or is held at zero
// (RobotState). bridge_node.h reads the ROS 2 inputs into it and writes what it returns.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "bridge/bridge_core.h"
#include "core/config/arena_def.h"
#include "core/config/bridge_def.h"

namespace ddq {

// A policy the bridge may swap in: the Q-network and the arena it acts in.
struct PolicyUpdate {
  std::shared_ptr<const nn::Mlp> q;
  ArenaDef arena;  // the arena the policy acts in (actions, scales, dynamics)
  uint64_t version = 0;
  std::string sha256;  // of the snapshot bytes (empty for live weights)
};

struct BridgeCounters {
  uint64_t ticks = 0;
  uint64_t decisions = 0;          // team decision steps
  uint64_t commands = 0;           // Twist messages written
  uint64_t poses = 0;              // valid poses taken
  uint64_t poses_invalid = 0;      // non-finite, far outside the field, or a bad quaternion
  uint64_t layouts = 0;            // layouts taken (a new one resets its team)
  uint64_t layouts_invalid = 0;    // non-finite, or not the policy's field
  uint64_t policies = 0;           // policies swapped in
  uint64_t policies_rejected = 0;  // refused by the feed or by the bridge (shape, non-finite)
  uint64_t estops = 0;             // times the e-stop latched
  uint64_t estop_resets = 0;       // times it was released
  uint64_t stale_stops = 0;        // times a team stopped for a pose older than pose_timeout
  uint64_t faults = 0;             // non-finite commands replaced by zero
  uint64_t limited = 0;            // commands the safety filter changed
  uint64_t malformed = 0;          // samples on any input topic that did not decode, dropped
};

// One team's episode as ddq fleet follows it.
struct TeamProgress {
  int decisions = 0;               // on the current layout
  uint64_t layout_generation = 0;  // layouts taken for this team so far
  bool finished = false;           // max_decisions reached and its last step over
  std::chrono::steady_clock::time_point first_decision{};  // on the current layout
};

// One robot as the status topic reports it.
struct RobotReport {
  std::string name;  // robot<k>
  RobotState state = RobotState::kNoPolicy;
  bool enabled = true;
  double pose_age = -1;  // seconds since its last valid pose; -1 when it never had one
  uint32_t limits = 0;   // SafetyLimit bits of its last command
  BodyTwist sent{};      // its last command
};

class FleetControl {
 public:
  using Clock = std::chrono::steady_clock;

  // `teams` teams of kNumRobots robots, acting in `arena` until a policy brings its own.
  // `fixed_layouts` non-empty: team t drives on fixed_layouts[t % size] and takes no other.
  // `disabled`: robots disabled at start. Throws ConfigError on a bad team count or robot.
  FleetControl(const ArenaDef& arena, const BridgeDef& def, int teams,
               const std::vector<FieldLayout>& fixed_layouts, const std::vector<int>& disabled);

  // A policy to swap in (between decision steps): "" when it is in use, else why it was
  // refused (its network does not take the observation, or give the arena's actions, or holds
  // a non-finite parameter).
  std::string OfferPolicy(PolicyUpdate u);
  // rt/estop's data: true latches the e-stop (a false never releases it). True when it latched
  // now.
  bool Estop(bool data);
  // rt/estop_reset's data: true releases the e-stop. True when it was released now.
  bool EstopReset(bool data);
  // True when robot k's enable changed.
  bool SetEnabled(size_t k, bool on);
  // Robot k's pose, valid (the node refuses the rest and counts them with PoseRefused).
  void TakePose(size_t k, const RobotPose& pose, Clock::time_point now);
  void PoseRefused() { ++counters_.poses_invalid; }
  // Team t's layout, valid: a different one restarts the team's episode (true), the same one
  // is ignored (false). LayoutRefused counts one the node could not read.
  bool TakeLayout(size_t t, const FieldLayout& f);
  void LayoutRefused() { ++counters_.layouts_invalid; }

  // Team t's tick: its state (RobotState), a decision when one is due, and each robot's
  // command through its safety filter; a team that may not drive gets zeros. Returns the
  // commands, robot first + i at [i], every one of which the caller sends.
  std::array<BodyTwist, kNumRobots> DriveTeam(size_t t, Clock::time_point now);
  void EndTick() { ++counters_.ticks; }
  // Zero for every robot (state kFault), at once: the node's last word before it goes.
  std::vector<BodyTwist> StopAll();

  int teams() const { return int(teams_.size()); }
  int robots() const { return int(robots_.size()); }
  bool estop() const { return estop_; }
  const std::optional<PolicyUpdate>& policy() const { return policy_; }
  const TeamProgress& progress(size_t t) const { return teams_.at(t).progress; }
  const BridgeCounters& counters() const { return counters_; }
  std::vector<RobotReport> Reports(Clock::time_point now) const;

 private:
  struct Robot {
    Robot(std::string n, const BridgeDef& def, double radius)
        : name(std::move(n)), safety(def, radius) {}
    std::string name;
    SafetyFilter safety;
    RobotPose pose;
    bool have_pose = false, enabled = true;
    Clock::time_point pose_time{};
    RobotState state = RobotState::kNoPolicy;
    uint32_t limits = 0;
    BodyTwist sent{};
  };
  struct Team {
    bool fixed = false, have_layout = false, stopped = true, warned_field = false;
    FieldLayout layout;
    LidarScene scene;
    TeamPilot pilot;
    TeamProgress progress;
  };
  RobotState TeamState(Team& team, size_t t, Clock::time_point now);
  BodyTwist Record(Robot& r, const BodyTwist& b);

  BridgeDef def_;
  std::vector<Robot> robots_;
  std::vector<Team> teams_;
  std::optional<PolicyUpdate> policy_;
  bool estop_ = false;
  BridgeCounters counters_;
};

}  // namespace ddq
