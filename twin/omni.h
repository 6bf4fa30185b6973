// Omni-wheel kinematics of the paper's Nexus robots (§5.1, Fig. 21): three omni wheels at 120°,
// each at distance d from the centre. In the body frame,
//   [v1 v2 v3]^T = M [vx vy w]^T,  M = [[0, -1, d], [-sqrt(3)/2, 1/2, d], [sqrt(3)/2, 1/2, d]]
// (paper eq. 2), with wheel rim speeds in m/s, vx and vy in m/s and w in rad/s.
#pragma once

#include <Eigen/Core>
#include <array>

#include "core/kinematics/frames.h"

namespace ddq {

using WheelSpeeds = std::array<double, 3>;  // metres/second at each wheel's rim

class OmniKinematics {
 public:
  // `d`: metres from the centre to each wheel (> 0).
  explicit OmniKinematics(double d);

  // M [vx vy w].
  WheelSpeeds ToWheels(const BodyTwist& t) const;
  // M^-1 v: the body twist that the wheel speeds produce.
  BodyTwist ToBody(const WheelSpeeds& v) const;

  const Eigen::Matrix3d& M() const { return m_; }
  // Closed form: vx = (v3 - v2) / sqrt(3), vy = (v2 + v3 - 2 v1) / 3, w = (v1 + v2 + v3) / (3 d).
  const Eigen::Matrix3d& MInverse() const { return m_inv_; }

 private:
  Eigen::Matrix3d m_, m_inv_;
};

}  // namespace ddq
