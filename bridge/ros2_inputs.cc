#include "bridge/ros2_inputs.h"

#include <cmath>

namespace ddq {
namespace {

bool Finite(double v) { return std::isfinite(v); }

}  // namespace

std::string LayoutFromMessage(const ddq_msgs::msg::Layout& m, FieldLayout* out) {
  FieldLayout f;
  f.width = m.field_width();
  f.height = m.field_height();
  if (!Finite(f.width) || !Finite(f.height) || f.width <= 0 || f.height <= 0)
    return "the field's size is not a positive number";
  auto rect = [&](const ddq_msgs::msg::Rect& r, Obb* b) {
    if (!Finite(r.center_x()) || !Finite(r.center_y()) || !Finite(r.length()) ||
        !Finite(r.width()) || !Finite(r.angle()) || r.length() <= 0 || r.width() <= 0)
      return false;
    *b = {{float(r.center_x()), float(r.center_y())},
          {float(r.length() / 2), float(r.width() / 2)},
          float(r.angle())};
    return true;
  };
  for (size_t b = 0; b < size_t(kNumBoxes); ++b)
    if (!rect(m.boxes()[b], &f.rects[b])) return "box " + std::to_string(b) + " is not a rectangle";
  if (m.obstacles().size() > size_t(kMaxObstacles))
    return "it lists " + std::to_string(m.obstacles().size()) + " obstacles, more than " +
           std::to_string(kMaxObstacles);
  for (size_t k = 0; k < m.obstacles().size(); ++k)
    if (!rect(m.obstacles()[k], &f.rects[size_t(kNumBoxes) + k]))
      return "obstacle " + std::to_string(k) + " is not a rectangle";
  for (size_t j = 0; j < size_t(kNumTargets); ++j) {
    const auto& p = m.targets()[j];
    if (!Finite(p.x()) || !Finite(p.y()) || p.x() < 0 || p.y() < 0 || p.x() > f.width ||
        p.y() > f.height)
      return "target " + std::to_string(j) + " is not inside the field";
    f.targets[j] = {float(p.x()), float(p.y())};
  }
  *out = f;
  return "";
}

bool PoseFromMessage(const geometry_msgs::msg::PoseStamped& p, double width, double height,
                     RobotPose* out) {
  const double far = 1.0;  // metres outside the field where a pose is clearly wrong
  const auto& q = p.pose().orientation();
  const double x = p.pose().position().x(), y = p.pose().position().y();
  const double norm = std::sqrt(q.x() * q.x() + q.y() * q.y() + q.z() * q.z() + q.w() * q.w());
  if (!Finite(x) || !Finite(y) || !Finite(norm) || std::abs(norm - 1) > 0.1 || x < -far ||
      y < -far || x > width + far || y > height + far)
    return false;
  *out = {{float(x), float(y)}, YawOf(q.x(), q.y(), q.z(), q.w())};
  return true;
}

}  // namespace ddq
