// The bridge's logic without DDS: the pilot's decisions and velocities against the arena's own,
// the interpolation's end points, the safety filter's limits and the geofence.
#include "bridge/bridge_core.h"

#include <gtest/gtest.h>

#include <cmath>

#include "bridge/field_layout.h"
#include "core/config/run_config.h"
#include "core/policy/q_policy.h"
#include "core/sim/arena.h"
#include "core/sim/evaluate.h"
#include "core/sim/greedy_controller.h"
#include "core/sim/layout.h"

namespace ddq {
namespace {

// A field with nothing in it but its walls (rectangles far outside, where they never matter).
FieldLayout EmptyField() {
  FieldLayout f;
  f.width = 4;
  f.height = 3;
  for (Obb& r : f.rects) r = {{-10, -10}, {0.1f, 0.1f}, 0};
  return f;
}

nn::Mlp RandomQ(const DdqConfig& cfg, uint64_t seed) {
  Rng rng(seed);
  return nn::Mlp(QLayerSizes(cfg.learner, cfg.arena.NumActions()), rng);
}

// The bridge, fed the arena's own positions, decides what the arena's greedy controller does and
// commands the velocity the arena's robots get, every decision of an episode.
TEST(TeamPilot, DecidesAndCommandsWhatTheArenaDoes) {
  DdqConfig cfg;
  cfg.bridge.interpolation = CommandInterpolation::kHold;
  for (uint64_t seed : {1, 2, 3}) {
    const nn::Mlp q = RandomQ(cfg, seed);
    Arena arena(cfg.arena);
    arena.Reset(EvalSeed(int(seed)));
    const FieldLayout field = FieldLayoutOf(cfg.arena, arena.layout());
    const LidarScene scene(field.rects);
    TeamPilot pilot(cfg.arena, cfg.bridge);
    ASSERT_EQ(pilot.TicksPerDecision(), 8);
    float obs[kNumRobots * kObsDim];
    int actions[kNumRobots];
    float rewards[kNumRobots];
    for (int step = 0; step < cfg.arena.episode_steps; ++step) {
      arena.Observe(obs);
      GreedyActions(q, obs, kNumRobots, actions);
      ASSERT_TRUE(pilot.DecisionDue());
      std::array<Vec2, kNumRobots> pos;
      for (int i = 0; i < kNumRobots; ++i) pos[size_t(i)] = arena.position(i);
      pilot.Decide(q, pos, field, scene);
      arena.Step(actions, rewards);
      for (int i = 0; i < kNumRobots; ++i) {
        ASSERT_EQ(pilot.actions()[size_t(i)], actions[i]) << "seed " << seed << " step " << step;
        EXPECT_EQ(pilot.commanded()[size_t(i)].x, arena.velocity(i).x);
        EXPECT_EQ(pilot.commanded()[size_t(i)].y, arena.velocity(i).y);
      }
      for (int k = 0; k < 8; ++k) {
        const auto v = pilot.Advance();
        for (int i = 0; i < kNumRobots; ++i) EXPECT_EQ(v[size_t(i)].x, arena.velocity(i).x);
        EXPECT_EQ(pilot.DecisionDue(), k == 7);
      }
    }
    EXPECT_EQ(pilot.decisions(), cfg.arena.episode_steps);
  }
}

// Low-pass interpolation rises monotonically from the step's first velocity and ends exactly on
// the arena's.
TEST(TeamPilot, LowpassInterpolationEndsOnTheArenasVelocity) {
  DdqConfig cfg;
  cfg.bridge.interpolation = CommandInterpolation::kLowpass;
  const nn::Mlp q = RandomQ(cfg, 7);
  Arena arena(cfg.arena);
  arena.Reset(EvalSeed(0));
  const FieldLayout field = FieldLayoutOf(cfg.arena, arena.layout());
  TeamPilot pilot(cfg.arena, cfg.bridge);
  std::array<Vec2, kNumRobots> pos;
  for (int i = 0; i < kNumRobots; ++i) pos[size_t(i)] = arena.position(i);
  pilot.Decide(q, pos, field, LidarScene(field.rects));
  double last = 0;
  std::array<Vec2, kNumRobots> v{};
  for (int k = 0; k < 8; ++k) {
    v = pilot.Advance();
    const double speed = Length(v[0]);
    EXPECT_GE(speed, last - 1e-7);  // from rest, towards the target: never back
    if (k < 7 && pilot.actions()[0] != 0) {
      EXPECT_LT(speed, Length(pilot.commanded()[0]));  // in between: below the step's end
    }
    last = speed;
  }
  for (int i = 0; i < kNumRobots; ++i) {
    EXPECT_EQ(v[size_t(i)].x, pilot.commanded()[size_t(i)].x);
    EXPECT_EQ(v[size_t(i)].y, pilot.commanded()[size_t(i)].y);
  }
  if (pilot.actions()[0] != 0) {
    EXPECT_GT(Length(pilot.commanded()[0]), 0.0f);
  }
  pilot.Halt(0);
  EXPECT_EQ(Length(pilot.commanded()[0]), 0.0f);
  pilot.Reset(true);
  EXPECT_TRUE(pilot.DecisionDue());
  EXPECT_EQ(pilot.decisions(), 0);
}

TEST(Safety, LimitsSpeedAndAccelerationAndStopsAtOnce) {
  BridgeDef def;  // 0.35 m/s, 2.5 m/s^2 at 20 Hz: 0.125 m/s per tick
  SafetyFilter f(def, 0.04);
  const FieldLayout field = EmptyField();
  const RobotPose pose{{2, 1.5f}, 0};
  BodyTwist out;
  uint32_t limits = 0;
  ASSERT_TRUE(f.Filter({1.0f, 0}, pose, field, &out, &limits));
  EXPECT_NEAR(out.vx, 0.125, 1e-6);  // the acceleration limit from rest
  EXPECT_EQ(limits, kLimitSpeed | kLimitAcceleration);
  ASSERT_TRUE(f.Filter({1.0f, 0}, pose, field, &out, &limits));
  EXPECT_NEAR(out.vx, 0.25, 1e-6);
  for (int k = 0; k < 5; ++k) ASSERT_TRUE(f.Filter({1.0f, 0}, pose, field, &out, &limits));
  EXPECT_NEAR(out.vx, 0.35, 1e-6);  // the speed limit
  EXPECT_EQ(limits, kLimitSpeed);
  const BodyTwist stop = f.Stop();
  EXPECT_EQ(stop.vx, 0.0);
  ASSERT_TRUE(f.Filter({0.1f, 0}, pose, field, &out, &limits));
  EXPECT_NEAR(out.vx, 0.1, 1e-6);  // within one tick's change of rest: untouched
  EXPECT_EQ(limits, 0u);
}

TEST(Safety, NonFiniteInputsGiveZero) {
  BridgeDef def;
  SafetyFilter f(def, 0.04);
  BodyTwist out{1, 1, 1};
  uint32_t limits = 0;
  const float nan = std::nanf("");
  EXPECT_FALSE(f.Filter({nan, 0}, {{2, 1.5f}, 0}, EmptyField(), &out, &limits));
  EXPECT_EQ(out.vx, 0.0);
  EXPECT_FALSE(f.Filter({0.1f, 0}, {{2, 1.5f}, std::nan("")}, EmptyField(), &out, &limits));
  EXPECT_FALSE(f.Filter({0.1f, 0}, {{INFINITY, 1.5f}, 0}, EmptyField(), &out, &limits));
  EXPECT_EQ(out.vx, 0.0);
  EXPECT_EQ(out.w, 0.0);
}

TEST(Safety, CommandsAreInTheRobotsFrameAndTheHeadingIsHeld) {
  BridgeDef def;
  SafetyFilter f(def, 0.04);
  BodyTwist out;
  uint32_t limits = 0;
  // Facing +y (heading pi/2), a world +x velocity is the body's -y.
  ASSERT_TRUE(f.Filter({0.1f, 0}, {{2, 1.5f}, M_PI / 2}, EmptyField(), &out, &limits));
  EXPECT_NEAR(out.vx, 0.0, 1e-6);
  EXPECT_NEAR(out.vy, -0.1, 1e-6);
  EXPECT_NEAR(out.w, -def.max_angular_speed, 1e-9);  // turning back, at the angular limit
  EXPECT_TRUE(limits & kLimitAngular);
  ASSERT_TRUE(f.Filter({0.1f, 0}, {{2, 1.5f}, -0.1}, EmptyField(), &out, &limits));
  EXPECT_NEAR(out.w, 0.1 * def.heading_gain, 1e-9);
}

TEST(Geofence, CutsMotionOutOfTheFieldAndKeepsTheRest) {
  BridgeDef def;  // field margin 0.05 m, horizon 0.2 s
  const FieldLayout field = EmptyField();
  bool cut = false;
  // Robot edge 0.05 m from the left wall: motion left is cut to zero, up and right kept.
  Vec2 v = Geofence(def, 0.04, field, {0.09f, 1.5f}, {-0.2f, 0.1f}, &cut);
  EXPECT_TRUE(cut);
  EXPECT_NEAR(v.x, 0.0, 1e-6);
  EXPECT_NEAR(v.y, 0.1, 1e-6);
  v = Geofence(def, 0.04, field, {0.09f, 1.5f}, {0.2f, 0.1f}, &cut);
  EXPECT_FALSE(cut);
  EXPECT_NEAR(v.x, 0.2, 1e-6);
  // 0.03 m of room beyond the margin: at most 0.03 / 0.2 = 0.15 m/s towards the top wall.
  v = Geofence(def, 0.04, field, {2.0f, 3.0f - 0.04f - 0.05f - 0.03f}, {0, 0.3f}, &cut);
  EXPECT_TRUE(cut);
  EXPECT_NEAR(v.y, 0.15, 1e-5);
  // In a corner, both outward components go.
  v = Geofence(def, 0.04, field, {3.91f, 0.09f}, {0.2f, -0.2f}, &cut);
  EXPECT_NEAR(v.x, 0.0, 1e-6);
  EXPECT_NEAR(v.y, 0.0, 1e-6);
  // In the open, nothing changes.
  v = Geofence(def, 0.04, field, {2, 1.5f}, {0.3f, -0.3f}, &cut);
  EXPECT_FALSE(cut);
  EXPECT_NEAR(v.x, 0.3, 1e-6);
}

TEST(Geofence, CutsMotionIntoABoxAlongItsNormalOnly) {
  BridgeDef def;  // body margin 0.005 m
  FieldLayout field = EmptyField();
  // A box rotated 90 degrees: 0.4 x 0.2 m becomes 0.2 wide (x) and 0.4 tall (y), centred (2, 1.5).
  field.rects[0] = {{2, 1.5f}, {0.2f, 0.1f}, float(M_PI / 2)};
  bool cut = false;
  // Robot centre 0.045 m right of the box's right face (x = 2.1): its edge is at the margin.
  const Vec2 p{2.1f + 0.045f, 1.5f};
  Vec2 v = Geofence(def, 0.04, field, p, {-0.2f, 0.1f}, &cut);
  EXPECT_TRUE(cut);
  EXPECT_NEAR(v.x, 0.0, 1e-5);
  EXPECT_NEAR(v.y, 0.1, 1e-5);  // sliding along the face is allowed
  v = Geofence(def, 0.04, field, p, {0.2f, 0}, &cut);
  EXPECT_FALSE(cut);
  // A grasp point (0.03 m standoff) stays reachable: from 0.1 m out, the robot may come in.
  v = Geofence(def, 0.04, field, {2.1f + 0.04f + 0.1f, 1.5f}, {-0.1f, 0}, &cut);
  EXPECT_NEAR(v.x, -0.1, 1e-6);
}

TEST(Policy, AllFiniteSeesANaN) {
  DdqConfig cfg;
  nn::Mlp q = RandomQ(cfg, 1);
  EXPECT_TRUE(AllFinite(q));
  q.layers()[1].b(0) = std::nanf("");
  EXPECT_FALSE(AllFinite(q));
}

}  // namespace
}  // namespace ddq
