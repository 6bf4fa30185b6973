#include "twin/omni.h"

#include <cmath>
#include <stdexcept>

namespace ddq {

OmniKinematics::OmniKinematics(double d) {
  if (!(d > 0)) throw std::invalid_argument("omni kinematics: wheel distance must be > 0");
  const double h = std::sqrt(3.0) / 2.0;
  m_ << 0, -1, d,  //
      -h, 0.5, d,  //
      h, 0.5, d;
  const double s3 = std::sqrt(3.0);
  m_inv_ << 0, -1 / s3, 1 / s3,          //
      -2.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0,  //
      1 / (3 * d), 1 / (3 * d), 1 / (3 * d);
}

WheelSpeeds OmniKinematics::ToWheels(const BodyTwist& t) const {
  const Eigen::Vector3d v = m_ * Eigen::Vector3d(t.vx, t.vy, t.w);
  return {v[0], v[1], v[2]};
}

BodyTwist OmniKinematics::ToBody(const WheelSpeeds& w) const {
  const Eigen::Vector3d b = m_inv_ * Eigen::Vector3d(w[0], w[1], w[2]);
  return {b[0], b[1], b[2]};
}

}  // namespace ddq
