#include "bridge/bridge_core.h"

#include <algorithm>
#include <cmath>

#include "core/observation/actions.h"
#include "core/policy/q_policy.h"

namespace ddq {

const char* Name(RobotState s) {
  switch (s) {
    case RobotState::kDriving:
      return "driving";
    case RobotState::kFinished:
      return "finished";
    case RobotState::kNoPolicy:
      return "no_policy";
    case RobotState::kNoLayout:
      return "no_layout";
    case RobotState::kNoPose:
      return "no_pose";
    case RobotState::kStalePose:
      return "stale_pose";
    case RobotState::kEstop:
      return "estop";
    case RobotState::kDisabled:
      return "disabled";
    case RobotState::kFault:
      return "fault";
  }
  return "?";
}

namespace {

bool Finite(Vec2 v) { return std::isfinite(v.x) && std::isfinite(v.y); }

// Removes from v what would close `gap` (metres, along the unit normal n pointing away from the
// boundary) below `margin` within `horizon`.
Vec2 Fence(Vec2 v, Vec2 n, double gap, double margin, double horizon, bool* cut) {
  const double toward = -Dot(v, n);  // speed towards the boundary
  if (toward <= 0) return v;
  const double allowed = std::max(0.0, (gap - margin) / horizon);
  if (toward <= allowed) return v;
  *cut = true;
  return v + float(toward - allowed) * n;
}

}  // namespace

Vec2 Geofence(const BridgeDef& def, double robot_radius, const FieldLayout& field, Vec2 p, Vec2 v,
              bool* cut) {
  bool any = false;
  const double h = def.geofence_horizon, fm = def.field_margin, r = robot_radius;
  v = Fence(v, {1, 0}, p.x - r, fm, h, &any);
  v = Fence(v, {-1, 0}, field.width - p.x - r, fm, h, &any);
  v = Fence(v, {0, 1}, p.y - r, fm, h, &any);
  v = Fence(v, {0, -1}, field.height - p.y - r, fm, h, &any);
  for (const Obb& b : field.rects) {
    if (!Present(b)) continue;
    // The closest point of the rectangle, in its own frame, then back.
    const float c = std::cos(b.angle), s = std::sin(b.angle);
    const Vec2 d = p - b.center;
    const Vec2 local{c * d.x + s * d.y, -s * d.x + c * d.y};
    const Vec2 q{std::clamp(local.x, -b.half.x, b.half.x),
                 std::clamp(local.y, -b.half.y, b.half.y)};
    Vec2 n_local = local - q;
    double dist = Length(n_local);
    if (dist < 1e-6) {
      // The centre is inside: push out through the nearest face.
      const float ex = b.half.x - std::abs(local.x), ey = b.half.y - std::abs(local.y);
      n_local = ex < ey ? Vec2{local.x < 0 ? -1.0f : 1.0f, 0} : Vec2{0, local.y < 0 ? -1.0f : 1.0f};
      dist = -std::min(ex, ey);
    } else {
      n_local = (1.0f / float(dist)) * n_local;
    }
    const Vec2 n{c * n_local.x - s * n_local.y, s * n_local.x + c * n_local.y};
    v = Fence(v, n, dist - r, def.body_margin, h, &any);
  }
  if (cut) *cut = any;
  return v;
}

SafetyFilter::SafetyFilter(const BridgeDef& def, double robot_radius)
    : def_(def), radius_(robot_radius), dt_(1.0 / def.command_hz) {}

BodyTwist SafetyFilter::Stop() {
  last_ = {};
  return {};
}

bool SafetyFilter::Filter(Vec2 v, const RobotPose& pose, const FieldLayout& field, BodyTwist* out,
                          uint32_t* limits) {
  *limits = 0;
  if (!Finite(v) || !Finite(pose.position) || !std::isfinite(pose.heading)) {
    *out = Stop();
    return false;
  }
  const float speed = Length(v);
  if (speed > def_.max_speed) {
    v = float(def_.max_speed / speed) * v;
    *limits |= kLimitSpeed;
  }
  const Vec2 dv = v - last_;
  const double max_dv = def_.max_acceleration * dt_;
  if (Length(dv) > max_dv) {
    v = last_ + float(max_dv / Length(dv)) * dv;
    *limits |= kLimitAcceleration;
  }
  bool cut = false;
  v = Geofence(def_, radius_, field, pose.position, v, &cut);
  if (cut) *limits |= kLimitGeofence;
  // The heading hold: turn back towards heading 0, the frame the policy's velocities assume.
  const double wrapped = std::remainder(pose.heading, 2 * M_PI);
  double w = -def_.heading_gain * wrapped;
  if (std::abs(w) > def_.max_angular_speed) {
    w = std::copysign(def_.max_angular_speed, w);
    *limits |= kLimitAngular;
  }
  const BodyTwist body = WorldToBody({v.x, v.y, w}, pose.heading);
  if (!std::isfinite(body.vx) || !std::isfinite(body.vy) || !std::isfinite(body.w)) {
    *out = Stop();
    return false;
  }
  last_ = v;
  *out = body;
  return true;
}

TeamPilot::TeamPilot(const ArenaDef& policy_arena, const BridgeDef& def)
    : arena_(policy_arena), def_(def) {}

void TeamPilot::Reset(bool new_layout) {
  v0_ = target_ = v1_ = {};
  ticks_since_ = -1;
  if (new_layout) decisions_ = 0;
}

void TeamPilot::set_arena(const ArenaDef& policy_arena) { arena_ = policy_arena; }

void TeamPilot::Halt(int i) { v0_[size_t(i)] = target_[size_t(i)] = v1_[size_t(i)] = {}; }

int TeamPilot::TicksPerDecision() const {
  return std::max(1, int(std::lround(arena_.decision_dt * def_.command_hz)));
}

void TeamPilot::Decide(const nn::Mlp& q, const std::array<Vec2, kNumRobots>& positions,
                       const FieldLayout& field, const LidarScene& scene) {
  float obs[kNumRobots * kObsDim];
  BuildObservation(arena_, positions, v1_, field.targets, scene, obs);
  GreedyActions(q, obs, kNumRobots, actions_.data());
  for (int i = 0; i < kNumRobots; ++i) {
    v0_[size_t(i)] = v1_[size_t(i)];
    target_[size_t(i)] = VelocityTarget(arena_, v0_[size_t(i)], actions_[size_t(i)]);
    v1_[size_t(i)] = LowPass(arena_, v0_[size_t(i)], target_[size_t(i)], arena_.decision_dt);
  }
  ticks_since_ = 0;
  ++decisions_;
}

std::array<Vec2, kNumRobots> TeamPilot::Advance() {
  std::array<Vec2, kNumRobots> out = v1_;
  if (ticks_since_ >= 0 && def_.interpolation == CommandInterpolation::kLowpass) {
    // The filter's value at the end of this tick's period; the step's last tick sends v1 itself.
    const int n = TicksPerDecision();
    const double t = arena_.decision_dt * double(std::min(ticks_since_ + 1, n)) / n;
    for (int i = 0; i < kNumRobots; ++i)
      out[size_t(i)] = LowPass(arena_, v0_[size_t(i)], target_[size_t(i)], t);
  }
  if (ticks_since_ >= 0) ++ticks_since_;
  return out;
}

bool AllFinite(const nn::Mlp& q) {
  for (const auto& l : q.layers())
    if (!l.w.allFinite() || !l.b.allFinite()) return false;
  return true;
}

}  // namespace ddq
