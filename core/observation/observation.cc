#include "core/observation/observation.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "core/observation/lidar_directions.h"

namespace ddq {

const std::array<Vec2, kNumLidarRays>& LidarDirections() {
  static const std::array<Vec2, kNumLidarRays> dirs = [] {
    std::array<Vec2, kNumLidarRays> d;
    for (int k = 0; k < kNumLidarRays; ++k) {
      const float th = 2.0f * std::numbers::pi_v<float> * float(k) / kNumLidarRays;
      d[k] = {std::cos(th), std::sin(th)};
    }
    return d;
  }();
  return dirs;
}

LidarScene::LidarScene(const StaticRectSet& rects) {
  for (const Obb& r : rects)
    if (Present(r))
      rects_[size_t(count_++)] = {r.center, r.half, std::cos(r.angle), std::sin(r.angle),
                                  Length(r.half)};
}

void LidarScene::Scan(const ArenaDef& def, Vec2 p, float* out) const {
  const float range = float(def.lidar_range);
  const float width = float(def.field_width), height = float(def.field_height);
  // A rectangle whose nearest possible point is beyond the range cannot change any reading
  // (each is clamped to the range), so it is left out of every ray: the same readings, bit for
  // bit, for about half the work when the robot is not near all four rectangles. The 1 mm
  // keeps float rounding in this bound from ever dropping a rectangle a ray could hit.
  std::array<const Rect*, kNumBoxes + kMaxObstacles> near;
  int n = 0;
  for (int k = 0; k < count_; ++k)
    if (const Rect& r = rects_[size_t(k)]; Length(p - r.center) - r.radius < range + 1e-3f)
      near[n++] = &r;
  const auto& dirs = LidarDirections();
  for (int k = 0; k < kNumLidarRays; ++k) {
    const Vec2 d = dirs[k];
    // Distance along the unit ray d to the nearest wall or rectangle (slab tests).
    float best = RayFieldWalls(p, d, width, height);
    for (int j = 0; j < n; ++j) {
      const Rect& r = *near[j];
      // Into the rectangle frame (rotation by -angle).
      const Vec2 q = p - r.center;
      const float ox = r.c * q.x + r.s * q.y, oy = -r.s * q.x + r.c * q.y;
      const float dx = r.c * d.x + r.s * d.y, dy = -r.s * d.x + r.c * d.y;
      float t0 = -std::numeric_limits<float>::infinity();
      float t1 = std::numeric_limits<float>::infinity();
      if (std::fabs(dx) > 1e-12f) {
        float a = (-r.half.x - ox) / dx, b = (r.half.x - ox) / dx;
        if (a > b) std::swap(a, b);
        t0 = std::max(t0, a), t1 = std::min(t1, b);
      } else if (std::fabs(ox) > r.half.x) {
        continue;
      }
      if (std::fabs(dy) > 1e-12f) {
        float a = (-r.half.y - oy) / dy, b = (r.half.y - oy) / dy;
        if (a > b) std::swap(a, b);
        t0 = std::max(t0, a), t1 = std::min(t1, b);
      } else if (std::fabs(oy) > r.half.y) {
        continue;
      }
      if (t0 <= t1 && t1 >= 0) best = std::min(best, std::max(t0, 0.0f));
    }
    out[k] = std::min(best, range) / range;
  }
}

void LidarScan(const ArenaDef& def, const StaticRectSet& rects, Vec2 p, float* out) {
  LidarScene(rects).Scan(def, p, out);
}

std::array<int, kNumTargets> TargetOrderFor(const ArenaDef& def, const Assignment& as, int i) {
  if (def.target_order != TargetOrder::kAssigned) return {0, 1, 2};
  std::array<int, kNumTargets> order{as.target[i], 0, 0};
  int k = 1;
  for (int j = 0; j < kNumTargets; ++j)
    if (j != as.target[i]) order[k++] = j;
  return order;
}

void BuildObservation(const ArenaDef& def, const std::array<Vec2, kNumRobots>& pos,
                      const std::array<Vec2, kNumRobots>& vel,
                      const std::array<Vec2, kNumTargets>& targets, const LidarScene& scene,
                      float* out) {
  const Assignment as = EuclideanAssignment(pos, targets);
  const float inv = 1.0f / float(def.position_scale);
  const float inv_v = 1.0f / float(def.max_speed);
  const Vec2 centre = {float(def.field_width) / 2, float(def.field_height) / 2};
  for (int i = 0; i < kNumRobots; ++i) {
    float* o = out + i * kObsDim;
    *o++ = (pos[i].x - centre.x) * inv;
    *o++ = (pos[i].y - centre.y) * inv;
    *o++ = vel[i].x * inv_v;
    *o++ = vel[i].y * inv_v;
    for (int j : TargetOrderFor(def, as, i)) {
      *o++ = (targets[j].x - pos[i].x) * inv;
      *o++ = (targets[j].y - pos[i].y) * inv;
    }
    for (int j = 0; j < kNumRobots; ++j) {
      if (j == i) continue;
      *o++ = (pos[j].x - pos[i].x) * inv;
      *o++ = (pos[j].y - pos[i].y) * inv;
    }
    scene.Scan(def, pos[i], o);
  }
}

Assignment AssignmentFromObs(const float* o) {
  using namespace obs;
  return LeastCostAssignment([&](int i, int j) {
    float dx = o[kG + 2 * j], dy = o[kG + 2 * j + 1];
    if (i > 0) dx -= o[kR + 2 * (i - 1)], dy -= o[kR + 2 * (i - 1) + 1];
    return std::sqrt(dx * dx + dy * dy);
  });
}

void PutAssignedTargetFirst(float* o) {
  using obs::kG;
  const int own = AssignmentFromObs(o).target[0];
  if (own == 0) return;
  float g[2 * kNumTargets];
  std::copy(o + kG, o + kG + 2 * kNumTargets, g);
  int k = 0;
  o[kG + 2 * k] = g[2 * own], o[kG + 2 * k + 1] = g[2 * own + 1], ++k;
  for (int j = 0; j < kNumTargets; ++j)
    if (j != own) o[kG + 2 * k] = g[2 * j], o[kG + 2 * k + 1] = g[2 * j + 1], ++k;
}

}  // namespace ddq
