// A planar robot's velocity and its frames, shared by the bridge (which sends body-frame twists)
// and the twin (which drives and reports robots as a ceiling camera sees them). Pure math: no
// Eigen, no Box2D, no DDS.
#pragma once

namespace ddq {

struct BodyTwist {
  double vx = 0, vy = 0;  // metres/second in the body frame
  double w = 0;           // radians/second, counter-clockwise
};

// A body-frame twist -> the world frame, for a robot at heading `theta` (radians), and back.
BodyTwist BodyToWorld(const BodyTwist& body, double theta);
BodyTwist WorldToBody(const BodyTwist& world, double theta);

// The yaw of a quaternion (any unit quaternion; a camera's is a z rotation), radians in
// (-pi, pi].
double YawOf(double qx, double qy, double qz, double qw);

// The z rotation by `theta` as a unit quaternion's z and w (x = y = 0).
struct YawQuaternion {
  double z = 0, w = 1;
};
YawQuaternion QuaternionOfYaw(double theta);

}  // namespace ddq
