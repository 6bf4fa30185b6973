// The frames the bridge and the twin share: body <-> world, and yaw <-> quaternion.
#include "core/kinematics/frames.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace ddq {
namespace {

TEST(Frames, BodyToWorldTurnsByTheHeadingAndBack) {
  const double pi = std::numbers::pi;
  // A robot facing +y (heading pi/2) that drives forward (+x in its body) moves along +y.
  const BodyTwist w = BodyToWorld({0.3, 0, 0.5}, pi / 2);
  EXPECT_NEAR(w.vx, 0, 1e-12);
  EXPECT_NEAR(w.vy, 0.3, 1e-12);
  EXPECT_EQ(w.w, 0.5);  // the turn rate is the same in both frames
  for (double theta : {-2.5, -0.3, 0.0, 1.1, 3.0}) {
    const BodyTwist b = WorldToBody(BodyToWorld({0.2, -0.1, 0.4}, theta), theta);
    EXPECT_NEAR(b.vx, 0.2, 1e-12) << theta;
    EXPECT_NEAR(b.vy, -0.1, 1e-12) << theta;
  }
}

TEST(Frames, YawAndQuaternionAreInverse) {
  for (double theta : {-3.0, -1.4, 0.0, 0.6, 2.9}) {
    const YawQuaternion q = QuaternionOfYaw(theta);
    EXPECT_NEAR(q.z * q.z + q.w * q.w, 1.0, 1e-12);
    EXPECT_NEAR(YawOf(0, 0, q.z, q.w), theta, 1e-12) << theta;
  }
  // A quaternion and its negation are the same rotation.
  EXPECT_NEAR(YawOf(0, 0, -std::sin(0.3), -std::cos(0.3)), 0.6, 1e-12);
}

}  // namespace
}  // namespace ddq
