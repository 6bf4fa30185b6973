#include "core/sim/oracle.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace ddq {

Oracle::Oracle(const ArenaDef& arena, const OracleDef& def) : arena_def_(arena), def_(def) {}

void Oracle::Reset(const Arena& arena) {
  const Layout& l = arena.layout();
  grid_ = std::make_unique<FreeSpaceGrid>(arena_def_, l, float(def_.grid_cell),
                                          float(arena_def_.robot_diameter / 2 + def_.clearance));
  for (int j = 0; j < kNumTargets; ++j) field_[j] = grid_->DistanceField(l.targets[j]);
  const auto geodesic = [&](int i, int j) {
    int ix, iy;
    if (!grid_->NearestFree(arena.position(i), &ix, &iy)) return 1e6f;
    const float d = field_[j][size_t(iy) * grid_->nx() + ix];
    return std::isfinite(d) ? d : 1e6f;
  };
  target_of_ = LeastCostAssignment(geodesic).target;
}

// True if the straight run from p to the goal keeps a robot clear of every static rect
// (Box2D's 1 cm polygon skin included) until the last few centimetres, which are the grasp.
bool Oracle::StraightClear(const Arena& arena, Vec2 p, Vec2 goal) const {
  const float need = float(arena_def_.robot_diameter / 2) + 0.02f;
  const float len = Distance(p, goal);
  const auto rects = StaticRects(arena.layout());
  for (float t = 0; t < len - 0.03f; t += 0.01f) {
    const Vec2 q = p + (t / len) * (goal - p);
    for (const Obb& r : rects)
      if (Present(r) && PointObbDistance(q, r) < need &&
          PointObbDistance(q, r) < PointObbDistance(p, r))
        return false;
  }
  return true;
}

Vec2 Oracle::DesiredVelocity(const Arena& arena, int i) const {
  const ArenaDef& a = arena_def_;
  const Vec2 p = arena.position(i);
  const Vec2 goal = arena.layout().targets[target_of_[i]];
  const std::vector<float>& field = field_[target_of_[i]];
  const int nx = grid_->nx(), ny = grid_->ny();
  int cx, cy;
  float remaining = Distance(p, goal);
  Vec2 aim = goal;
  if (grid_->NearestFree(p, &cx, &cy) &&
      (remaining > def_.lookahead || !StraightClear(arena, p, goal))) {
    // Walk down the distance field for `lookahead` metres and aim at where it ends.
    remaining = field[size_t(cy) * nx + cx];
    float walked = 0;
    int x = cx, y = cy;
    while (walked < def_.lookahead) {
      int bx = x, by = y;
      float best = field[size_t(y) * nx + x];
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int u = x + dx, w = y + dy;
          if (u < 0 || w < 0 || u >= nx || w >= ny) continue;
          const float f = field[size_t(w) * nx + u];
          if (f < best) best = f, bx = u, by = w;
        }
      if (bx == x && by == y) break;  // reached the goal cell
      walked += grid_->cell() * ((bx != x && by != y) ? 1.41421356f : 1.0f);
      x = bx, y = by;
    }
    aim = grid_->CenterOf(x, y);
    if (field[size_t(y) * nx + x] < grid_->cell()) aim = goal;
    if (!std::isfinite(remaining)) remaining = Distance(p, goal);
  }
  const Vec2 to_aim = aim - p;
  const float len = Length(to_aim);
  // Speed that still allows stopping at the goal, one decision of lag included.
  float speed = std::min(float(a.max_speed), std::sqrt(2.0f * float(def_.braking) * remaining));
  speed = std::min(speed, float(def_.approach_gain) * remaining / float(a.decision_dt));
  Vec2 v = len > 1e-6f ? (speed / len) * to_aim : Vec2{0, 0};
  // Avoidance: lower-priority robots (larger index) give way; both are pushed apart.
  for (int k = 0; k < kNumRobots; ++k) {
    if (k == i) continue;
    const Vec2 away = p - arena.position(k);
    const float d = Length(away);
    if (d >= def_.avoid_radius || d < 1e-6f) continue;
    const float weight = (def_.avoid_radius - d) / def_.avoid_radius * (k < i ? 1.5f : 0.5f);
    v = v + (weight * float(a.max_speed) / d) * away;
  }
  return v;
}

void Oracle::Act(const Arena& arena, const float*, int* actions) { Act(arena, actions); }

void Oracle::Act(const Arena& arena, int* actions) const {
  for (int i = 0; i < kNumRobots; ++i) {
    const Vec2 want = DesiredVelocity(arena, i);
    float best = std::numeric_limits<float>::infinity();
    for (int act = 0; act < arena_def_.NumActions(); ++act) {
      const float err = Distance(NextVelocity(arena_def_, arena.velocity(i), act), want);
      if (err < best - 1e-7f) best = err, actions[i] = act;
    }
  }
}

}  // namespace ddq
