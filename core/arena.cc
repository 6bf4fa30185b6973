#include "core/arena.h"

#include <box2d/box2d.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>

namespace ddq {
namespace {

// Fixture tags: kind in the high byte, index in the low byte.
enum Kind : uintptr_t { kRobot = 1, kBox = 2, kObstacle = 3, kWall = 4 };
uintptr_t Tag(Kind kind, int index) { return (uintptr_t(kind) << 8) | uintptr_t(index); }
Kind KindOf(uintptr_t tag) { return Kind(tag >> 8); }
int IndexOf(uintptr_t tag) { return int(tag & 0xff); }

b2Vec2 ToB2(Vec2 v) { return {v.x, v.y}; }

// Contacts are counted when they begin, not on every step they persist (DESIGN §4).
class ContactCounter : public b2ContactListener {
 public:
  std::array<float, kNumRobots>* penalty = nullptr;
  EpisodeStats* stats = nullptr;
  const ArenaDef* def = nullptr;

  void BeginContact(b2Contact* contact) override {
    const uintptr_t a = contact->GetFixtureA()->GetUserData().pointer;
    const uintptr_t b = contact->GetFixtureB()->GetUserData().pointer;
    if (KindOf(a) == kRobot && KindOf(b) == kRobot) {
      ++stats->agent_collisions;
      (*penalty)[IndexOf(a)] += float(def->agent_collision_penalty);
      (*penalty)[IndexOf(b)] += float(def->agent_collision_penalty);
      return;
    }
    if (KindOf(a) == kRobot) Other(IndexOf(a), KindOf(b));
    if (KindOf(b) == kRobot) Other(IndexOf(b), KindOf(a));
  }

 private:
  void Other(int robot, Kind kind) {
    switch (kind) {
      case kBox:
        ++stats->object_collisions;
        (*penalty)[robot] += float(def->object_collision_penalty);
        break;
      case kObstacle:
        ++stats->obstacle_collisions;
        (*penalty)[robot] += float(def->obstacle_collision_penalty);
        break;
      case kWall:
        ++stats->wall_collisions;
        (*penalty)[robot] += float(def->wall_collision_penalty);
        break;
      default: break;
    }
  }
};

// Closest hit among static fixtures; robots are transparent to the lidar.
class ClosestStaticHit : public b2RayCastCallback {
 public:
  float fraction = 1.0f;
  float ReportFixture(b2Fixture* fixture, const b2Vec2&, const b2Vec2&, float f) override {
    if (KindOf(fixture->GetUserData().pointer) == kRobot) return -1.0f;  // ignore, continue
    fraction = std::min(fraction, f);
    return f;  // clip the ray to this hit
  }
};

// A static rectangle in a form that makes ray casts cheap.
struct RayRect {
  Vec2 center, half;
  float c, s;    // cos and sin of the rectangle's angle
  float radius;  // of its circumscribed circle: Length(half)
};
using RayRects = std::array<RayRect, kNumBoxes + kNumObstacles>;
using RayDirs = std::array<Vec2, kNumLidarRays>;

RayDirs MakeRayDirs() {
  RayDirs dirs;
  for (int k = 0; k < kNumLidarRays; ++k) {
    const float th = 2.0f * std::numbers::pi_v<float> * float(k) / kNumLidarRays;
    dirs[k] = {std::cos(th), std::sin(th)};
  }
  return dirs;
}

RayRect MakeRayRect(const Obb& r) {
  return {r.center, r.half, std::cos(r.angle), std::sin(r.angle), Length(r.half)};
}

// Distance along unit ray d from p to the nearest wall or rectangle (slab tests).
float RayDistance(const ArenaDef& def, const RayRect* rects, int n, Vec2 p, Vec2 d) {
  float best = RayFieldWalls(p, d, float(def.field_width), float(def.field_height));
  for (int k = 0; k < n; ++k) {
    const RayRect& r = rects[k];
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
  return best;
}

void ScanRects(const ArenaDef& def, const RayRects& rects, const RayDirs& dirs, Vec2 p, float* out) {
  const float range = float(def.lidar_range);
  // A rectangle whose nearest possible point is beyond the range cannot change any reading
  // (each is clamped to the range), so it is left out of every ray: the same readings, bit for
  // bit, for about half the work when the robot is not near all four rectangles. The 1 mm
  // keeps float rounding in this bound from ever dropping a rectangle a ray could hit.
  RayRects near;
  int n = 0;
  for (const RayRect& r : rects)
    if (Length(p - r.center) - r.radius < range + 1e-3f) near[n++] = r;
  for (int k = 0; k < kNumLidarRays; ++k)
    out[k] = std::min(RayDistance(def, near.data(), n, p, dirs[k]), range) / range;
}

void HashBytes(uint64_t& h, const void* data, size_t n) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 0x100000001B3ull;
}
template <class T>
void HashValue(uint64_t& h, const T& v) {
  HashBytes(h, &v, sizeof(v));
}

}  // namespace

struct Arena::Impl {
  ArenaDef def;
  Layout layout;
  std::unique_ptr<b2World> world;
  std::array<b2Body*, kNumRobots> robots{};
  std::array<Vec2, kNumRobots> command{};  // filtered velocity command, m/s
  std::array<float, kNumRobots> penalty{};
  RayRects rays_rects{};
  RayDirs ray_dirs = MakeRayDirs();
  ContactCounter contacts;
  EpisodeStats stats;
  int step = 0;
  bool record = false;
  std::vector<std::array<Vec2, kNumRobots>> trajectory;

  explicit Impl(const ArenaDef& d) : def(d) {
    contacts.penalty = &penalty;
    contacts.stats = &stats;
    contacts.def = &def;
  }

  void Build(const Layout& l, uint64_t seed) {
    layout = l;
    stats = EpisodeStats{};
    stats.seed = seed;
    step = 0;
    command = {};
    trajectory.clear();
    world = std::make_unique<b2World>(b2Vec2(0, 0));
    world->SetAllowSleeping(false);
    world->SetContactListener(&contacts);

    // Walls: four static boxes outside [0,W]x[0,H].
    const float W = float(def.field_width), H = float(def.field_height);
    const float t = float(def.wall_thickness);
    b2BodyDef wall_def;
    b2Body* walls = world->CreateBody(&wall_def);
    const b2Vec2 wall_centres[4] = {{W / 2, -t / 2}, {W / 2, H + t / 2}, {-t / 2, H / 2},
                                    {W + t / 2, H / 2}};
    const b2Vec2 wall_halves[4] = {{W / 2 + t, t / 2}, {W / 2 + t, t / 2}, {t / 2, H / 2 + t},
                                   {t / 2, H / 2 + t}};
    for (int k = 0; k < 4; ++k) {
      b2PolygonShape shape;
      shape.SetAsBox(wall_halves[k].x, wall_halves[k].y, wall_centres[k], 0);
      b2FixtureDef fd;
      fd.shape = &shape;
      fd.userData.pointer = Tag(kWall, k);
      walls->CreateFixture(&fd);
    }
    const auto rects = StaticRects(layout);
    for (int k = 0; k < int(rects.size()); ++k) {
      const Obb& r = rects[k];
      b2BodyDef bd;
      bd.position = ToB2(r.center);
      bd.angle = r.angle;
      b2Body* body = world->CreateBody(&bd);
      b2PolygonShape shape;
      shape.SetAsBox(r.half.x, r.half.y);
      b2FixtureDef fd;
      fd.shape = &shape;
      fd.userData.pointer = k < kNumBoxes ? Tag(kBox, k) : Tag(kObstacle, k - kNumBoxes);
      body->CreateFixture(&fd);
      rays_rects[k] = MakeRayRect(r);
    }
    for (int i = 0; i < kNumRobots; ++i) {
      b2BodyDef bd;
      bd.type = b2_dynamicBody;
      bd.position = ToB2(layout.starts[i]);
      bd.fixedRotation = true;  // omnidirectional: heading plays no part
      robots[i] = world->CreateBody(&bd);
      b2CircleShape shape;
      shape.m_radius = float(def.robot_diameter) / 2;
      b2FixtureDef fd;
      fd.shape = &shape;
      fd.density = 1.0f;
      fd.friction = 0.0f;
      fd.restitution = 0.0f;
      fd.userData.pointer = Tag(kRobot, i);
      robots[i]->CreateFixture(&fd);
    }
    if (record) Record();
  }

  Vec2 Position(int i) const {
    const b2Vec2 p = robots[i]->GetPosition();
    return {p.x, p.y};
  }
  std::array<Vec2, kNumRobots> Positions() const {
    std::array<Vec2, kNumRobots> out;
    for (int i = 0; i < kNumRobots; ++i) out[i] = Position(i);
    return out;
  }
  void Record() { trajectory.push_back(Positions()); }

  void LidarAnalytic(Vec2 p, float* out) const { ScanRects(def, rays_rects, ray_dirs, p, out); }

  void LidarBox2d(Vec2 p, float* out) const {
    const float range = float(def.lidar_range);
    for (int k = 0; k < kNumLidarRays; ++k) {
      ClosestStaticHit hit;
      world->RayCast(&hit, ToB2(p), ToB2(p + range * ray_dirs[k]));
      out[k] = hit.fraction;
    }
  }

  // G1-3 order for robot i: its own assigned target first ("assigned"), or 0, 1, 2.
  std::array<int, kNumTargets> TargetOrder(const Assignment& as, int i) const {
    if (def.target_order != "assigned") return {0, 1, 2};
    std::array<int, kNumTargets> order{as.target[i], 0, 0};
    int k = 1;
    for (int j = 0; j < kNumTargets; ++j)
      if (j != as.target[i]) order[k++] = j;
    return order;
  }

  void Observe(float* out) const {
    const auto pos = Positions();
    const Assignment as = EuclideanAssignment(pos, layout.targets);
    const float inv = 1.0f / float(def.position_scale);
    const float inv_v = 1.0f / float(def.max_speed);
    const Vec2 centre = {float(def.field_width) / 2, float(def.field_height) / 2};
    for (int i = 0; i < kNumRobots; ++i) {
      float* o = out + i * kObsDim;
      *o++ = (pos[i].x - centre.x) * inv;
      *o++ = (pos[i].y - centre.y) * inv;
      *o++ = command[i].x * inv_v;
      *o++ = command[i].y * inv_v;
      for (int j : TargetOrder(as, i)) {
        *o++ = (layout.targets[j].x - pos[i].x) * inv;
        *o++ = (layout.targets[j].y - pos[i].y) * inv;
      }
      for (int j = 0; j < kNumRobots; ++j) {
        if (j == i) continue;
        *o++ = (pos[j].x - pos[i].x) * inv;
        *o++ = (pos[j].y - pos[i].y) * inv;
      }
      if (def.lidar == "box2d") {
        LidarBox2d(pos[i], o);
      } else {
        LidarAnalytic(pos[i], o);
      }
    }
  }
};

Vec2 ActionAcceleration(const ArenaDef& def, int action) {
  if (action <= 0) return {0, 0};
  // Actions 1..dirs are the outer ring (full acceleration), then the next ring inwards.
  const int dir = (action - 1) % def.action_directions;
  const int ring = def.action_magnitudes - (action - 1) / def.action_directions;
  const float mag = float(def.acceleration) * float(ring) / float(def.action_magnitudes);
  const float th = 2.0f * std::numbers::pi_v<float> * float(dir) / def.action_directions;
  return {mag * std::cos(th), mag * std::sin(th)};
}

float DistanceReward(const ArenaDef& def, float d) {
  const float bonus = d <= float(def.reach_tolerance) ? float(def.hold_bonus) : 0.0f;
  return -float(def.distance_weight) * d + bonus;
}

namespace {
// -penalty * (1 - gap / margin) while gap < margin, never beyond -penalty; 0 when penalty is 0.
float ProximityRamp(double penalty, double margin, float gap) {
  if (penalty <= 0 || gap >= float(margin)) return 0.0f;
  return -float(penalty) * std::min(1.0f, 1.0f - gap / float(margin));
}
}  // namespace

float ProximityReward(const ArenaDef& def, float centre_distance) {
  return ProximityRamp(def.proximity_penalty, def.proximity_margin,
                       centre_distance - float(def.robot_diameter));
}

float BoxProximityReward(const ArenaDef& def, float gap) {
  return ProximityRamp(def.box_proximity_penalty, def.box_proximity_margin, gap);
}

float StateReward(const ArenaDef& def, float d, const std::array<float, kNumRobots - 1>& others) {
  float r = DistanceReward(def, d);
  // A robot holding its target cannot give way without breaking the formation; the one
  // passing it is the one told to keep clear.
  if (d <= float(def.reach_tolerance)) return r;
  for (float c : others) r += ProximityReward(def, c);
  return r;
}

Vec2 NextVelocity(const ArenaDef& def, Vec2 v, int action) {
  const float dt = float(def.decision_dt);
  const Vec2 a = ActionAcceleration(def, action);
  Vec2 raw = std::max(0.0f, 1.0f - float(def.damping) * dt) * v + dt * a;
  const float speed = Length(raw);
  if (speed > float(def.max_speed)) raw = (float(def.max_speed) / speed) * raw;
  // First-order low-pass, discretised exactly for a step of dt: alpha = 1 - exp(-dt / tau).
  const float tau = float(def.lowpass_time_constant);
  const float alpha = tau > 0 ? 1.0f - std::exp(-dt / tau) : 1.0f;
  return v + alpha * (raw - v);
}

Arena::Arena(const ArenaDef& def) : impl_(std::make_unique<Impl>(def)) {}
Arena::~Arena() = default;
Arena::Arena(Arena&&) noexcept = default;
Arena& Arena::operator=(Arena&&) noexcept = default;

void Arena::Reset(uint64_t seed) { impl_->Build(GenerateLayout(impl_->def, seed), seed); }
void Arena::Reset(const Layout& layout, uint64_t seed) { impl_->Build(layout, seed); }

bool Arena::Step(const int* actions, float* rewards) {
  Impl& m = *impl_;
  const ArenaDef& d = m.def;
  for (int i = 0; i < kNumRobots; ++i) {
    const int a = std::clamp(actions[i], 0, d.NumActions() - 1);
    m.command[i] = NextVelocity(d, m.command[i], a);
  }
  m.penalty = {};
  const float sub_dt = float(d.SubstepDt());
  for (int s = 0; s < d.substeps; ++s) {
    // The robot's motor controller tracks the command; contacts push it off between substeps.
    for (int i = 0; i < kNumRobots; ++i) m.robots[i]->SetLinearVelocity(ToB2(m.command[i]));
    m.world->Step(sub_dt, d.velocity_iterations, d.position_iterations);
    if (m.record) m.Record();
  }
  const auto pos = m.Positions();
  const Assignment as = EuclideanAssignment(pos, m.layout.targets);
  for (int i = 0; i < kNumRobots; ++i) {
    const float paper = -float(d.distance_weight) * as.distance[i] - m.penalty[i];
    m.stats.total_reward += paper;
    std::array<float, kNumRobots - 1> others;
    for (int j = 0, k = 0; j < kNumRobots; ++j)
      if (j != i) others[k++] = Length(pos[j] - pos[i]);
    rewards[i] = StateReward(d, as.distance[i], others) - float(d.penalty_scale) * m.penalty[i];
    // Not part of StateReward: the observation does not give the gap to a box exactly, so the
    // structured world model learns this term with the collision part.
    if (d.box_proximity_penalty > 0)
      for (const Obb& box : m.layout.boxes)
        rewards[i] += BoxProximityReward(d, PointObbDistance(pos[i], box) - 0.5f * float(d.robot_diameter));
  }
  ++m.step;
  m.stats.steps = m.step;
  m.stats.final_distance = as.total;
  m.stats.worst_final_distance = *std::max_element(as.distance.begin(), as.distance.end());
  if (m.step >= d.episode_steps) m.stats.achieved = Achieved();
  return m.step >= d.episode_steps;
}

void Arena::Observe(float* out) const { impl_->Observe(out); }
const ArenaDef& Arena::def() const { return impl_->def; }
const Layout& Arena::layout() const { return impl_->layout; }
const EpisodeStats& Arena::stats() const { return impl_->stats; }
int Arena::step() const { return impl_->step; }
bool Arena::done() const { return impl_->step >= impl_->def.episode_steps; }
Vec2 Arena::position(int robot) const { return impl_->Position(robot); }
Vec2 Arena::velocity(int robot) const { return impl_->command[robot]; }

Assignment Arena::CurrentAssignment() const {
  return EuclideanAssignment(impl_->Positions(), impl_->layout.targets);
}

bool Arena::Achieved() const {
  // With reach_tolerance below half the target spacing, a matching with every distance within
  // tolerance exists iff the least-cost one has it.
  const auto pos = impl_->Positions();
  const float tol = float(impl_->def.reach_tolerance);
  const Assignment as =
      LeastCostAssignment([&](int i, int j) {
        const float dist = Distance(pos[i], impl_->layout.targets[j]);
        return dist <= tol ? 0.0f : 1.0f;  // count of misses
      });
  return as.total == 0.0f;
}

void LidarScan(const ArenaDef& def, const std::array<Obb, kNumBoxes + kNumObstacles>& rects,
               Vec2 p, float* out) {
  static const RayDirs dirs = MakeRayDirs();
  RayRects rr;
  for (size_t k = 0; k < rects.size(); ++k) rr[k] = MakeRayRect(rects[k]);
  ScanRects(def, rr, dirs, p, out);
}

void Arena::Lidar(Vec2 p, float* out) const {
  if (impl_->def.lidar == "box2d") {
    impl_->LidarBox2d(p, out);
  } else {
    impl_->LidarAnalytic(p, out);
  }
}
void Arena::LidarAnalytic(Vec2 p, float* out) const { impl_->LidarAnalytic(p, out); }
void Arena::LidarBox2d(Vec2 p, float* out) const { impl_->LidarBox2d(p, out); }

uint64_t Arena::StateHash() const {
  const Impl& m = *impl_;
  uint64_t h = 0xCBF29CE484222325ull;
  HashValue(h, m.step);
  for (int i = 0; i < kNumRobots; ++i) {
    const b2Vec2 p = m.robots[i]->GetPosition();
    const b2Vec2 v = m.robots[i]->GetLinearVelocity();
    HashValue(h, p.x), HashValue(h, p.y), HashValue(h, v.x), HashValue(h, v.y);
    HashValue(h, m.command[i].x), HashValue(h, m.command[i].y);
  }
  HashValue(h, m.stats.total_reward);
  HashValue(h, m.stats.agent_collisions), HashValue(h, m.stats.object_collisions);
  HashValue(h, m.stats.obstacle_collisions), HashValue(h, m.stats.wall_collisions);
  for (const Obb& r : StaticRects(m.layout)) HashValue(h, r);
  HashValue(h, m.layout.starts), HashValue(h, m.layout.targets);
  return h;
}

void Arena::set_record(bool on) { impl_->record = on; }
const std::vector<std::array<Vec2, kNumRobots>>& Arena::trajectory() const {
  return impl_->trajectory;
}

void Arena::SetRobotState(int robot, Vec2 p, Vec2 v) {
  impl_->robots[robot]->SetTransform(ToB2(p), 0);
  impl_->command[robot] = v;
}

}  // namespace ddq
