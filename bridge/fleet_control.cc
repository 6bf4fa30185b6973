#include "bridge/fleet_control.h"

#include <spdlog/spdlog.h>

#include <cmath>

#include "core/config/config.h"
#include "core/observation/observation.h"

namespace ddq {
namespace {

double Seconds(FleetControl::Clock::duration d) { return std::chrono::duration<double>(d).count(); }

bool SameLayout(const FieldLayout& a, const FieldLayout& b) {
  if (a.width != b.width || a.height != b.height) return false;
  for (size_t k = 0; k < a.rects.size(); ++k)
    if (a.rects[k].center.x != b.rects[k].center.x || a.rects[k].center.y != b.rects[k].center.y ||
        a.rects[k].half.x != b.rects[k].half.x || a.rects[k].half.y != b.rects[k].half.y ||
        a.rects[k].angle != b.rects[k].angle)
      return false;
  for (size_t j = 0; j < a.targets.size(); ++j)
    if (a.targets[j].x != b.targets[j].x || a.targets[j].y != b.targets[j].y) return false;
  return true;
}

}  // namespace

FleetControl::FleetControl(const ArenaDef& arena, const BridgeDef& def, int teams,
                           const std::vector<FieldLayout>& fixed_layouts,
                           const std::vector<int>& disabled)
    : def_(def) {
  if (teams < 1) throw ConfigError("bridge: --teams must be at least 1");
  const double radius = arena.robot_diameter / 2;
  for (int t = 0; t < teams; ++t) {
    Team team{false, false, true, false, {}, {}, TeamPilot(arena, def), {}};
    if (!fixed_layouts.empty()) {
      team.fixed = team.have_layout = true;
      team.layout = fixed_layouts[size_t(t) % fixed_layouts.size()];
      team.scene = LidarScene(team.layout.rects);
      team.progress.layout_generation = 1;
    }
    teams_.push_back(std::move(team));
    for (int i = 0; i < kNumRobots; ++i)
      robots_.emplace_back("robot" + std::to_string(t * kNumRobots + i), def, radius);
  }
  for (int k : disabled) {
    if (k < 0 || k >= int(robots_.size()))
      throw ConfigError("bridge: cannot disable robot " + std::to_string(k) + ": there are " +
                        std::to_string(robots_.size()) + " robots");
    robots_[size_t(k)].enabled = false;
  }
}

std::string FleetControl::OfferPolicy(PolicyUpdate u) {
  const auto& layers = u.q->layers();
  std::string bad;
  if (layers.empty() || layers.front().in() != kObsDim)
    bad = "its Q-network does not take the 30-float observation";
  else if (layers.back().out() != u.arena.NumActions())
    bad = "its Q-network's outputs are not its arena's " + std::to_string(u.arena.NumActions()) +
          " actions";
  else if (!AllFinite(*u.q))
    bad = "a non-finite parameter";
  if (!bad.empty()) {
    ++counters_.policies_rejected;
    return bad;
  }
  for (Team& t : teams_) t.pilot.set_arena(u.arena);
  policy_ = std::move(u);
  ++counters_.policies;
  return "";
}

bool FleetControl::Estop(bool data) {
  if (!data || estop_) return false;
  estop_ = true;
  ++counters_.estops;
  return true;
}

bool FleetControl::EstopReset(bool data) {
  if (!data || !estop_) return false;
  estop_ = false;
  ++counters_.estop_resets;
  return true;
}

bool FleetControl::SetEnabled(size_t k, bool on) {
  Robot& r = robots_.at(k);
  if (r.enabled == on) return false;
  r.enabled = on;
  return true;
}

void FleetControl::TakePose(size_t k, const RobotPose& pose, Clock::time_point now) {
  Robot& r = robots_.at(k);
  r.pose = pose;
  r.have_pose = true;
  r.pose_time = now;
  ++counters_.poses;
}

bool FleetControl::TakeLayout(size_t t, const FieldLayout& f) {
  Team& team = teams_.at(t);
  if (team.fixed) return false;
  ++counters_.layouts;
  if (team.have_layout && SameLayout(team.layout, f)) return false;
  team.layout = f;
  team.scene = LidarScene(f.rects);
  team.have_layout = true;
  team.warned_field = false;
  team.pilot.Reset(true);
  const uint64_t generation = team.progress.layout_generation;
  team.progress = {};
  team.progress.layout_generation = generation + 1;
  return true;
}

RobotState FleetControl::TeamState(Team& team, size_t t, Clock::time_point now) {
  if (estop_) return RobotState::kEstop;
  if (!policy_) return RobotState::kNoPolicy;
  if (!team.have_layout) return RobotState::kNoLayout;
  if (std::abs(team.layout.width - policy_->arena.field_width) > 1e-3 ||
      std::abs(team.layout.height - policy_->arena.field_height) > 1e-3) {
    if (!team.warned_field) {
      team.warned_field = true;
      ++counters_.layouts_invalid;
      spdlog::warn("bridge: team {}'s field is {} x {} m, the policy's {} x {} m: holding it", t,
                   team.layout.width, team.layout.height, policy_->arena.field_width,
                   policy_->arena.field_height);
    }
    return RobotState::kNoLayout;
  }
  const size_t first = t * kNumRobots;
  for (size_t i = first; i < first + kNumRobots; ++i) {
    if (!robots_[i].have_pose) return RobotState::kNoPose;
    if (Seconds(now - robots_[i].pose_time) > def_.pose_timeout) return RobotState::kStalePose;
  }
  const int max = def_.max_decisions;
  if (max > 0 && team.pilot.decisions() >= max && team.pilot.DecisionDue())
    return RobotState::kFinished;
  return RobotState::kDriving;
}

BodyTwist FleetControl::Record(Robot& r, const BodyTwist& b) {
  r.sent = b;
  ++counters_.commands;
  return b;
}

std::array<BodyTwist, kNumRobots> FleetControl::DriveTeam(size_t t, Clock::time_point now) {
  Team& team = teams_.at(t);
  const size_t first = t * kNumRobots;
  std::array<BodyTwist, kNumRobots> out{};
  const RobotState state = TeamState(team, t, now);
  if (state != RobotState::kDriving) {
    if (state == RobotState::kStalePose && !team.stopped) {
      ++counters_.stale_stops;
      spdlog::warn("bridge: team {} stopped: a pose is older than {:.2f} s", t, def_.pose_timeout);
    }
    if (state == RobotState::kFinished) team.progress.finished = true;
    // The robots are stopped: the next decision starts them from rest.
    if (state != RobotState::kFinished) team.pilot.Reset(false);
    team.stopped = true;
    for (int i = 0; i < kNumRobots; ++i) {
      Robot& r = robots_[first + size_t(i)];
      r.state = r.enabled ? state : RobotState::kDisabled;
      r.limits = 0;
      out[size_t(i)] = Record(r, r.safety.Stop());
    }
    return out;
  }
  team.stopped = false;
  if (team.pilot.DecisionDue()) {
    std::array<Vec2, kNumRobots> pos;
    for (int i = 0; i < kNumRobots; ++i) pos[size_t(i)] = robots_[first + size_t(i)].pose.position;
    team.pilot.Decide(*policy_->q, pos, team.layout, team.scene);
    if (team.pilot.decisions() == 1) team.progress.first_decision = now;
    team.progress.decisions = team.pilot.decisions();
    ++counters_.decisions;
  }
  const std::array<Vec2, kNumRobots> v = team.pilot.Advance();
  for (int i = 0; i < kNumRobots; ++i) {
    Robot& r = robots_[first + size_t(i)];
    if (!r.enabled) {
      r.state = RobotState::kDisabled;
      r.limits = 0;
      team.pilot.Halt(i);
      out[size_t(i)] = Record(r, r.safety.Stop());
      continue;
    }
    BodyTwist cmd;
    if (!r.safety.Filter(v[size_t(i)], r.pose, team.layout, &cmd, &r.limits)) {
      r.state = RobotState::kFault;
      ++counters_.faults;
      team.pilot.Halt(i);
      spdlog::error("bridge: {}: a non-finite command was computed; sending zero", r.name);
    } else {
      r.state = RobotState::kDriving;
      if (r.limits) ++counters_.limited;
    }
    out[size_t(i)] = Record(r, cmd);
  }
  return out;
}

std::vector<BodyTwist> FleetControl::StopAll() {
  std::vector<BodyTwist> out;
  for (Robot& r : robots_) {
    r.state = RobotState::kFault;
    r.limits = 0;
    out.push_back(Record(r, r.safety.Stop()));
  }
  return out;
}

std::vector<RobotReport> FleetControl::Reports(Clock::time_point now) const {
  std::vector<RobotReport> out;
  for (const Robot& r : robots_)
    out.push_back({r.name, r.state, r.enabled, r.have_pose ? Seconds(now - r.pose_time) : -1.0,
                   r.limits, r.sent});
  return out;
}

}  // namespace ddq
