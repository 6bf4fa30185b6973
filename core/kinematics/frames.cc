#include "core/kinematics/frames.h"

#include <cmath>

namespace ddq {

BodyTwist BodyToWorld(const BodyTwist& b, double theta) {
  const double c = std::cos(theta), s = std::sin(theta);
  return {c * b.vx - s * b.vy, s * b.vx + c * b.vy, b.w};
}

BodyTwist WorldToBody(const BodyTwist& w, double theta) { return BodyToWorld(w, -theta); }

double YawOf(double qx, double qy, double qz, double qw) {
  return std::atan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz));
}

YawQuaternion QuaternionOfYaw(double theta) { return {std::sin(theta / 2), std::cos(theta / 2)}; }

}  // namespace ddq
