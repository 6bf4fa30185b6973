#include "core/base/geometry.h"

#include <algorithm>
#include <limits>

namespace ddq {

float PointObbDistance(Vec2 p, const Obb& box) {
  const Vec2 local = Rotate(p - box.center, -box.angle);
  const float dx = std::max(std::fabs(local.x) - box.half.x, 0.0f);
  const float dy = std::max(std::fabs(local.y) - box.half.y, 0.0f);
  return std::sqrt(dx * dx + dy * dy);
}

namespace {
// Half the projected extent of `box` (grown by `grow`) on unit axis `axis`.
float ProjectedRadius(const Obb& box, Vec2 axis, float grow) {
  const Vec2 ux = Rotate({1, 0}, box.angle), uy = Rotate({0, 1}, box.angle);
  return (box.half.x + grow) * std::fabs(Dot(ux, axis)) +
         (box.half.y + grow) * std::fabs(Dot(uy, axis));
}
}  // namespace

bool ObbsOverlap(const Obb& a, const Obb& b, float clearance) {
  const float grow = 0.5f * clearance;
  const Vec2 axes[4] = {Rotate({1, 0}, a.angle), Rotate({0, 1}, a.angle), Rotate({1, 0}, b.angle),
                        Rotate({0, 1}, b.angle)};
  const Vec2 d = b.center - a.center;
  for (const Vec2& axis : axes) {
    const float gap =
        std::fabs(Dot(d, axis)) - ProjectedRadius(a, axis, grow) - ProjectedRadius(b, axis, grow);
    if (gap > 0) return false;  // separating axis found
  }
  return true;
}

float RayObb(Vec2 origin, Vec2 dir, const Obb& box) {
  constexpr float kInf = std::numeric_limits<float>::infinity();
  // Slab test in the rectangle's frame.
  const Vec2 o = Rotate(origin - box.center, -box.angle);
  const Vec2 d = Rotate(dir, -box.angle);
  float t_enter = -kInf, t_exit = kInf;
  const float os[2] = {o.x, o.y}, ds[2] = {d.x, d.y}, hs[2] = {box.half.x, box.half.y};
  for (int k = 0; k < 2; ++k) {
    if (std::fabs(ds[k]) < 1e-12f) {
      if (std::fabs(os[k]) > hs[k]) return kInf;  // parallel and outside this slab
      continue;
    }
    const float inv = 1.0f / ds[k];
    float t0 = (-hs[k] - os[k]) * inv, t1 = (hs[k] - os[k]) * inv;
    if (t0 > t1) std::swap(t0, t1);
    t_enter = std::max(t_enter, t0);
    t_exit = std::min(t_exit, t1);
  }
  if (t_enter > t_exit || t_exit < 0) return kInf;
  return std::max(t_enter, 0.0f);
}

float RayFieldWalls(Vec2 origin, Vec2 dir, float width, float height) {
  constexpr float kInf = std::numeric_limits<float>::infinity();
  float t = kInf;
  if (dir.x > 1e-12f) t = std::min(t, (width - origin.x) / dir.x);
  if (dir.x < -1e-12f) t = std::min(t, -origin.x / dir.x);
  if (dir.y > 1e-12f) t = std::min(t, (height - origin.y) / dir.y);
  if (dir.y < -1e-12f) t = std::min(t, -origin.y / dir.y);
  return std::max(t, 0.0f);
}

}  // namespace ddq
