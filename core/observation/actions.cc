#include "core/observation/actions.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace ddq {

Vec2 ActionAcceleration(const ArenaDef& def, int action) {
  if (action <= 0) return {0, 0};
  // Actions 1..dirs are the outer ring (full acceleration), then the next ring inwards.
  const int dir = (action - 1) % def.action_directions;
  const int ring = def.action_magnitudes - (action - 1) / def.action_directions;
  const float mag = float(def.acceleration) * float(ring) / float(def.action_magnitudes);
  const float th = 2.0f * std::numbers::pi_v<float> * float(dir) / def.action_directions;
  return {mag * std::cos(th), mag * std::sin(th)};
}

Vec2 VelocityTarget(const ArenaDef& def, Vec2 v, int action) {
  const float dt = float(def.decision_dt);
  const Vec2 a = ActionAcceleration(def, action);
  Vec2 raw = std::max(0.0f, 1.0f - float(def.damping) * dt) * v + dt * a;
  const float speed = Length(raw);
  if (speed > float(def.max_speed)) raw = (float(def.max_speed) / speed) * raw;
  return raw;
}

Vec2 LowPass(const ArenaDef& def, Vec2 v, Vec2 target, double t) {
  // First-order low-pass, discretised exactly for a held input: alpha = 1 - exp(-t / tau).
  const float tau = float(def.lowpass_time_constant);
  const float alpha = tau > 0 ? 1.0f - std::exp(-float(t) / tau) : 1.0f;
  return v + alpha * (target - v);
}

Vec2 NextVelocity(const ArenaDef& def, Vec2 v, int action) {
  return LowPass(def, v, VelocityTarget(def, v, action), def.decision_dt);
}

}  // namespace ddq
