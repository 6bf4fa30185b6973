#include "core/observation/observation.h"

#include <gtest/gtest.h>

#include "core/observation/actions.h"

namespace ddq {
namespace {

StaticRectSet FarRects() {
  // Four small rectangles in the far corner, out of a 1 m lidar's reach from the test point.
  StaticRectSet r;
  for (int k = 0; k < kNumBoxes + kMaxObstacles; ++k) r[k] = {{3.8f, 2.8f}, {0.05f, 0.05f}, 0.0f};
  return r;
}

TEST(Observation, NamedOffsetsFollowThePapersOrder) {
  ArenaDef d = DefaultArenaDef();
  d.target_order = TargetOrder::kIndex;
  const std::array<Vec2, kNumRobots> pos = {{{1.0f, 1.0f}, {2.0f, 1.5f}, {3.0f, 2.0f}}};
  const std::array<Vec2, kNumRobots> vel = {{{0.3f, 0.0f}, {0.0f, -0.15f}, {0.0f, 0.0f}}};
  const std::array<Vec2, kNumTargets> targets = {{{1.5f, 1.0f}, {2.5f, 1.0f}, {3.5f, 1.0f}}};
  float o[kNumRobots * kObsDim];
  BuildObservation(d, pos, vel, targets, LidarScene(FarRects()), o);
  const float s = float(d.position_scale);
  EXPECT_FLOAT_EQ(o[obs::kP], (1.0f - 2.0f) / s);  // relative to the field centre (2, 1.5)
  EXPECT_FLOAT_EQ(o[obs::kP + 1], (1.0f - 1.5f) / s);
  EXPECT_FLOAT_EQ(o[obs::kV], 1.0f);  // v / max_speed
  EXPECT_FLOAT_EQ(o[kObsDim + obs::kV + 1], -0.5f);
  EXPECT_FLOAT_EQ(o[obs::kG], 0.5f / s);      // target 0 from robot 0
  EXPECT_FLOAT_EQ(o[obs::kG + 4], 2.5f / s);  // target 2
  EXPECT_FLOAT_EQ(o[obs::kR], 1.0f / s);      // robot 1 from robot 0
  EXPECT_FLOAT_EQ(o[obs::kR + 3], 1.0f / s);  // robot 2's y offset
  // The lidar from (1, 1): the bottom wall 1 m below is at the range (1.0), -x (the left wall)
  // at 1 m too, and +y (up) reaches the range.
  EXPECT_FLOAT_EQ(o[obs::kL + 12], 1.0f);
  EXPECT_FLOAT_EQ(o[obs::kL + 8], 1.0f);
}

TEST(Observation, AssignedOrderPutsTheRobotsOwnTargetFirst) {
  ArenaDef d = DefaultArenaDef();
  const std::array<Vec2, kNumRobots> pos = {{{3.4f, 1.0f}, {1.4f, 1.0f}, {2.4f, 1.0f}}};
  const std::array<Vec2, kNumTargets> targets = {{{1.5f, 1.0f}, {2.5f, 1.0f}, {3.5f, 1.0f}}};
  float o[kNumRobots * kObsDim];
  BuildObservation(d, pos, {}, targets, LidarScene(FarRects()), o);
  // Robot 0 is nearest target 2: its G1 is target 2, 0.1 m away.
  EXPECT_NEAR(o[obs::kG] * float(d.position_scale), 0.1f, 1e-6f);
  // Seen from its own observation, the assignment agrees.
  EXPECT_EQ(AssignmentFromObs(o).target[0], 0);
  // Re-sorting an index-ordered observation gives the same one.
  d.target_order = TargetOrder::kIndex;
  float plain[kNumRobots * kObsDim];
  BuildObservation(d, pos, {}, targets, LidarScene(FarRects()), plain);
  PutAssignedTargetFirst(plain);
  for (int k = 0; k < kObsDim; ++k) EXPECT_FLOAT_EQ(plain[k], o[k]) << k;
}

TEST(Observation, LidarSeesARectangleInReach) {
  ArenaDef d = DefaultArenaDef();
  StaticRectSet r = FarRects();
  r[0] = {{1.5f, 1.0f}, {0.1f, 0.2f}, 0.0f};  // its left face 0.4 m right of (1, 1)
  float l[kNumLidarRays];
  LidarScan(d, r, {1.0f, 1.0f}, l);
  EXPECT_NEAR(l[0], 0.4f, 1e-6f);
  LidarScene scene(r);
  float again[kNumLidarRays];
  scene.Scan(d, {1.0f, 1.0f}, again);
  for (int k = 0; k < kNumLidarRays; ++k) EXPECT_EQ(again[k], l[k]);
}

TEST(Actions, VelocityModelClampsAndFilters) {
  const ArenaDef d = DefaultArenaDef();
  const Vec2 a = ActionAcceleration(d, 1);  // +x at full acceleration
  EXPECT_FLOAT_EQ(a.x, float(d.acceleration));
  EXPECT_FLOAT_EQ(ActionAcceleration(d, 0).x, 0.0f);
  Vec2 v{0, 0};
  for (int k = 0; k < 200; ++k) v = NextVelocity(d, v, 1);
  EXPECT_LE(Length(v), float(d.max_speed) + 1e-6f);
  EXPECT_GT(v.x, 0.9f * float(d.max_speed));
}

}  // namespace
}  // namespace ddq
