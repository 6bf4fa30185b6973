// What a policy's output means (docs/ARENA.md, paper §3.1 and §5.1): the discrete actions are
// acceleration vectors, and the velocity model turns one into the next commanded velocity. The
// arena, the bridge and the twin move robots by these functions alone.
#pragma once

#include "core/base/geometry.h"
#include "core/config/arena_def.h"

namespace ddq {

// The acceleration vector (m/s^2) of a discrete action: 0 is zero, k >= 1 points at
// angle 2 pi (k-1) / action_directions.
Vec2 ActionAcceleration(const ArenaDef& def, int action);
// The velocity model: damp, add a dt, clamp to max_speed, then the first-order low-pass.
Vec2 NextVelocity(const ArenaDef& def, Vec2 v, int action);
// Its two halves. The low-pass's input: v damped over a decision_dt, plus the action's
// acceleration over it, clamped to max_speed.
Vec2 VelocityTarget(const ArenaDef& def, Vec2 v, int action);
// The low-pass from v towards `target` after `t` seconds: v + (1 - exp(-t / tau)) (target - v).
// At t = decision_dt it is NextVelocity; in between it is the filter's continuous response.
Vec2 LowPass(const ArenaDef& def, Vec2 v, Vec2 target, double t);

}  // namespace ddq
