#include "core/sim/arena.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "core/base/rng.h"
#include "core/sim/test_layouts.h"

namespace ddq {
namespace {

using testing::OpenLayout;

// Robots far from each other and from the box, targets in the top-right corner.
const std::array<Vec2, kNumRobots> kApart = {Vec2{0.8f, 1.5f}, Vec2{2.0f, 0.5f}, Vec2{3.0f, 1.0f}};

// Action index whose acceleration points at `angle_deg` (8 directions, 45 degrees apart).
int Toward(int angle_deg) { return 1 + angle_deg / 45; }

// One step with every robot still, from `at` on the open layout: the learning rewards and the
// episode stats after it.
struct StillStep {
  std::array<float, kNumRobots> reward{};
  EpisodeStats stats;
};
StillStep StepStill(const ArenaDef& def, const std::array<Vec2, kNumRobots>& at) {
  const int still[kNumRobots] = {0, 0, 0};
  Arena arena(def);
  arena.Reset(OpenLayout(at), 1);
  StillStep out;
  arena.Step(still, out.reward.data());
  out.stats = arena.stats();
  return out;
}

TEST(Arena, LidarMatchesHandComputedDistances) {
  for (LidarMethod method : {LidarMethod::kAnalytic, LidarMethod::kBox2d}) {
    ArenaDef d = DefaultArenaDef();
    d.lidar = method;
    d.lidar_range = 2.5;
    Arena arena(d);
    arena.Reset(OpenLayout(kApart), 1);
    float l[kNumLidarRays];
    arena.Lidar({0.8f, 1.5f}, l);
    // Ray 0 (+x) meets the box's left face at x = 2.0 - 0.29.
    EXPECT_NEAR(l[0] * 2.5f, 1.71f - 0.8f, 1e-4f) << Name(method);
    // Ray 8 (-x) meets the wall at x = 0.
    EXPECT_NEAR(l[8] * 2.5f, 0.8f, 1e-4f) << Name(method);
    // Ray 4 (+y) meets the top wall at 1.5 m, ray 12 (-y) the bottom wall at 1.5 m.
    EXPECT_NEAR(l[4] * 2.5f, 1.5f, 1e-4f) << Name(method);
    EXPECT_NEAR(l[12] * 2.5f, 1.5f, 1e-4f) << Name(method);
    // Ray 2 (45 degrees) passes above the box and meets the top wall after 1.5 * sqrt(2).
    EXPECT_NEAR(l[2] * 2.5f, 1.5f * std::numbers::sqrt2_v<float>, 1e-4f) << Name(method);
    // Ray 9 (202.5 degrees) meets the left wall after 0.8 / cos(22.5 degrees).
    EXPECT_NEAR(l[9] * 2.5f, 0.8f / std::cos(std::numbers::pi_v<float> / 8), 1e-4f) << Name(method);
    arena.Lidar({0.3f, 0.3f}, l);  // corner: ray 4 (+y) is longer than the range
    EXPECT_FLOAT_EQ(l[4], 1.0f) << Name(method);
    // From below the box, ray 4 (+y) meets its bottom face at y = 1.5 - 0.215.
    arena.Lidar({2.1f, 0.9f}, l);
    EXPECT_NEAR(l[4] * 2.5f, 1.285f - 0.9f, 1e-4f) << Name(method);
  }
}

TEST(Arena, LidarSeesRotatedBoxCorner) {
  ArenaDef d = DefaultArenaDef();
  Arena arena(d);
  // The box turned 90 degrees: its half length 0.29 now lies along y, half width along x.
  arena.Reset(OpenLayout(kApart, std::numbers::pi_v<float> / 2), 1);
  float l[kNumLidarRays];
  arena.Lidar({1.2f, 1.5f}, l);
  EXPECT_NEAR(l[0], (2.0f - 0.215f - 1.2f) / 1.0f, 1e-4f);
}

TEST(Arena, AnalyticLidarAgreesWithBox2dOnRandomLayouts) {
  ArenaDef d = DefaultArenaDef();
  d.lidar_range = 2.0;
  Arena arena(d);
  Rng rng(99);
  int compared = 0;
  for (int k = 0; k < 200; ++k) {
    arena.Reset(MixSeed(4, uint64_t(k)));
    for (int p = 0; p < 20; ++p) {
      const Vec2 at = {float(rng.Uniform(0.05, 3.95)), float(rng.Uniform(0.05, 2.95))};
      bool inside = false;
      for (const Obb& r : StaticRects(arena.layout())) inside |= PointObbDistance(at, r) < 0.02f;
      if (inside) continue;
      float a[kNumLidarRays], b[kNumLidarRays];
      arena.LidarAnalytic(at, a);
      arena.LidarBox2d(at, b);
      for (int i = 0; i < kNumLidarRays; ++i) ASSERT_NEAR(a[i], b[i], 2e-4f) << k << " ray " << i;
      ++compared;
    }
  }
  EXPECT_GT(compared, 3000);
}

TEST(Arena, OneScriptedBumpIsOneCollision) {
  ArenaDef d = DefaultArenaDef();
  d.penalty_scale = 1.0;        // the paper's -1 (PenaltyScale... checks the scaled signal)
  d.box_proximity_penalty = 0;  // its own test below; here only the contact
  Arena arena(d);
  // Robot 0 starts 0.3 m left of the box face and drives into it, then keeps pushing.
  arena.Reset(OpenLayout({Vec2{1.41f, 1.5f}, Vec2{2.0f, 0.5f}, Vec2{3.0f, 1.0f}}), 1);
  float r[kNumRobots];
  int bump_step = -1;
  for (int s = 0; s < 12; ++s) {
    const int act[kNumRobots] = {Toward(0), 0, 0};
    const int before = arena.stats().object_collisions;
    arena.Step(act, r);
    if (arena.stats().object_collisions > before) {
      bump_step = s;
      // The penalty lands on the bumping robot in that step, on top of the distance term.
      const Assignment as = arena.CurrentAssignment();
      EXPECT_NEAR(r[0], -as.distance[0] - 1.0f, 1e-5f);
      EXPECT_NEAR(r[1], -as.distance[1], 1e-5f);
    }
  }
  EXPECT_GE(bump_step, 0);
  EXPECT_EQ(arena.stats().object_collisions, 1);  // pushing on does not count again
  EXPECT_EQ(arena.stats().agent_collisions, 0);
  // Back off, then bump again: a second contact.
  for (int s = 0; s < 6; ++s) {
    const int act[kNumRobots] = {Toward(180), 0, 0};
    arena.Step(act, r);
  }
  for (int s = 0; s < 8; ++s) {
    const int act[kNumRobots] = {Toward(0), 0, 0};
    arena.Step(act, r);
  }
  EXPECT_EQ(arena.stats().object_collisions, 2);
}

TEST(Arena, RobotRobotBumpCountsOnceAndChargesBoth) {
  ArenaDef d = DefaultArenaDef();
  d.penalty_scale = 1.0;    // the paper's -1 to each robot
  d.proximity_penalty = 0;  // its own test below; here only the term under test
  Arena arena(d);
  arena.Reset(OpenLayout({Vec2{0.6f, 2.5f}, Vec2{1.0f, 2.5f}, Vec2{3.0f, 1.0f}}), 1);
  float r[kNumRobots];
  float total_penalty[2] = {0, 0};
  for (int s = 0; s < 10; ++s) {
    const int act[kNumRobots] = {Toward(0), 0, 0};
    const int before = arena.stats().agent_collisions;
    arena.Step(act, r);
    if (arena.stats().agent_collisions > before) {
      const Assignment as = arena.CurrentAssignment();
      total_penalty[0] += -as.distance[0] - r[0];
      total_penalty[1] += -as.distance[1] - r[1];
    }
  }
  EXPECT_EQ(arena.stats().agent_collisions, 1);
  EXPECT_NEAR(total_penalty[0], 1.0f, 1e-5f);
  EXPECT_NEAR(total_penalty[1], 1.0f, 1e-5f);
}

TEST(Arena, PenaltyScaleChangesTheLearningSignalNotTheEpisodeTotal) {
  ArenaDef d = DefaultArenaDef();
  d.penalty_scale = 3.0;
  d.proximity_penalty = 0;  // its own test below; here only the term under test
  Arena arena(d);
  arena.Reset(OpenLayout({Vec2{0.6f, 2.5f}, Vec2{1.0f, 2.5f}, Vec2{3.0f, 1.0f}}), 1);
  float r[kNumRobots];
  double distances = 0, signal_penalty = 0;
  for (int s = 0; s < 10; ++s) {
    const int act[kNumRobots] = {Toward(0), 0, 0};
    arena.Step(act, r);
    const Assignment as = arena.CurrentAssignment();
    for (int i = 0; i < kNumRobots; ++i) {
      distances += as.distance[i];
      signal_penalty += -as.distance[i] - r[i];
    }
  }
  ASSERT_EQ(arena.stats().agent_collisions, 1);
  EXPECT_NEAR(signal_penalty, 3.0 * 2.0, 1e-4);                     // both robots, scaled
  EXPECT_NEAR(arena.stats().total_reward, -distances - 2.0, 1e-3);  // the paper's -1 each
}

TEST(Arena, NoTunnellingAtTopSpeed) {
  const ArenaDef d = DefaultArenaDef();
  for (float gap : {0.3f, 0.37f, 0.41f, 0.45f, 0.52f}) {
    Arena arena(d);
    arena.Reset(OpenLayout({Vec2{1.0f, 2.5f}, Vec2{1.0f + gap, 2.5f}, Vec2{3.0f, 1.0f}}), 1);
    const float v = float(d.max_speed);
    arena.SetRobotState(0, {1.0f, 2.5f}, {v, 0});
    arena.SetRobotState(1, {1.0f + gap, 2.5f}, {-v, 0});
    float r[kNumRobots];
    float min_sep = 1e9f;
    for (int s = 0; s < 12; ++s) {
      const int act[kNumRobots] = {Toward(0), Toward(180), 0};
      arena.Step(act, r);
      ASSERT_NEAR(Length(arena.velocity(0)), v, 1e-4f);  // still commanded at top speed
      min_sep = std::min(min_sep, arena.position(1).x - arena.position(0).x);
    }
    // Never passed through, and the overlap is at most one substep of closing motion.
    const float closing = 2.0f * v * float(d.SubstepDt());
    EXPECT_GT(min_sep, float(d.robot_diameter) - closing - 1e-3f) << "gap " << gap;
    EXPECT_EQ(arena.stats().agent_collisions, 1) << "gap " << gap;
  }
}

TEST(Arena, ObservationLayoutAndNormalisation) {
  ArenaDef d = DefaultArenaDef();
  d.target_order = TargetOrder::kIndex;
  Arena arena(d);
  const std::array<Vec2, kNumRobots> at = {Vec2{0.8f, 1.5f}, Vec2{2.0f, 0.5f}, Vec2{3.0f, 1.0f}};
  arena.Reset(OpenLayout(at), 1);
  arena.SetRobotState(1, at[1], {0.15f, -0.3f});
  float obs[kNumRobots * kObsDim];
  arena.Observe(obs);
  const float s = float(d.position_scale);
  const Layout& l = arena.layout();
  for (int i = 0; i < kNumRobots; ++i) {
    const float* o = obs + i * kObsDim;
    EXPECT_FLOAT_EQ(o[0], (at[i].x - 2.0f) / s);  // P relative to the field centre
    EXPECT_FLOAT_EQ(o[1], (at[i].y - 1.5f) / s);
    for (int j = 0; j < kNumTargets; ++j) {  // G1-3
      EXPECT_FLOAT_EQ(o[4 + 2 * j], (l.targets[j].x - at[i].x) / s);
      EXPECT_FLOAT_EQ(o[5 + 2 * j], (l.targets[j].y - at[i].y) / s);
    }
    int slot = 0;
    for (int j = 0; j < kNumRobots; ++j) {  // R1-2: the others in index order
      if (j == i) continue;
      EXPECT_FLOAT_EQ(o[10 + 2 * slot], (at[j].x - at[i].x) / s);
      EXPECT_FLOAT_EQ(o[11 + 2 * slot], (at[j].y - at[i].y) / s);
      ++slot;
    }
    for (int k = 14; k < kObsDim; ++k) {  // L1-16 in [0, 1]
      EXPECT_GE(o[k], 0.0f);
      EXPECT_LE(o[k], 1.0f);
    }
  }
  // V is divided by max_speed.
  EXPECT_FLOAT_EQ(obs[kObsDim + 2], 0.5f);
  EXPECT_FLOAT_EQ(obs[kObsDim + 3], -1.0f);
  // Robot 0's first ray sees the box 0.91 m away.
  EXPECT_NEAR(obs[14], 0.91f, 1e-4f);
}

TEST(Arena, AssignedTargetOrderPutsTheOwnTargetFirst) {
  ArenaDef d = DefaultArenaDef();
  ASSERT_EQ(d.target_order, TargetOrder::kAssigned);
  Arena arena(d);
  const Layout base = OpenLayout(kApart);
  // Robots next to targets 2, 0, 1: each sees its own target as G1, then the others in order.
  const std::array<Vec2, kNumRobots> at = {base.targets[2] + Vec2{0, -0.2f},
                                           base.targets[0] + Vec2{0, -0.3f},
                                           base.targets[1] + Vec2{0, -0.4f}};
  arena.Reset(OpenLayout(at), 1);
  float obs[kNumRobots * kObsDim];
  arena.Observe(obs);
  const float s = float(d.position_scale);
  const int expected[kNumRobots][kNumTargets] = {{2, 0, 1}, {0, 1, 2}, {1, 0, 2}};
  for (int i = 0; i < kNumRobots; ++i)
    for (int k = 0; k < kNumTargets; ++k) {
      const Vec2 t = base.targets[expected[i][k]];
      EXPECT_FLOAT_EQ(obs[i * kObsDim + 4 + 2 * k], (t.x - at[i].x) / s) << i << " " << k;
      EXPECT_FLOAT_EQ(obs[i * kObsDim + 5 + 2 * k], (t.y - at[i].y) / s) << i << " " << k;
    }
  // G1 is 0.2, 0.3 and 0.4 m straight above each robot.
  EXPECT_NEAR(obs[5], 0.2f / s, 1e-5f);
  EXPECT_NEAR(obs[kObsDim + 5], 0.3f / s, 1e-5f);
  EXPECT_NEAR(obs[2 * kObsDim + 5], 0.4f / s, 1e-5f);
}

TEST(Arena, RewardIsNegativeAssignedDistance) {
  ArenaDef d = DefaultArenaDef();
  d.distance_weight = 2.0;
  d.proximity_penalty = 0;  // its own test below; here only the term under test
  Arena arena(d);
  // Robots next to targets 2, 0, 1 (in that order): the assignment must find that.
  const Layout base = OpenLayout(kApart);
  const std::array<Vec2, kNumRobots> at = {base.targets[2] + Vec2{0, -0.2f},
                                           base.targets[0] + Vec2{0, -0.3f},
                                           base.targets[1] + Vec2{0, -0.4f}};
  arena.Reset(OpenLayout(at), 1);
  const Assignment as = arena.CurrentAssignment();
  EXPECT_EQ(as.target[0], 2);
  EXPECT_EQ(as.target[1], 0);
  EXPECT_EQ(as.target[2], 1);
  float r[kNumRobots];
  const int still[kNumRobots] = {0, 0, 0};
  arena.Step(still, r);
  EXPECT_NEAR(r[0], -2.0f * 0.2f, 1e-4f);
  EXPECT_NEAR(r[1], -2.0f * 0.3f, 1e-4f);
  EXPECT_NEAR(r[2], -2.0f * 0.4f, 1e-4f);
  EXPECT_NEAR(arena.stats().total_reward, -2.0 * 0.9, 1e-4);
  EXPECT_FALSE(arena.Achieved());
}

TEST(Arena, HoldBonusRewardsOnlyRobotsWithinToleranceAndStaysOutOfEpisodeTotals) {
  ArenaDef d = DefaultArenaDef();
  d.hold_bonus = 0.75;
  d.proximity_penalty = 0;  // its own test below; here only the term under test
  Arena arena(d);
  // Robot 0 sits on its target, robot 1 just inside the tolerance, robot 2 just outside it.
  const Layout base = OpenLayout(kApart);
  const float tol = float(d.reach_tolerance);
  const std::array<Vec2, kNumRobots> at = {base.targets[0], base.targets[1] + Vec2{0, tol - 0.01f},
                                           base.targets[2] + Vec2{0, tol + 0.01f}};
  arena.Reset(OpenLayout(at), 1);
  float r[kNumRobots];
  const int still[kNumRobots] = {0, 0, 0};
  arena.Step(still, r);
  EXPECT_NEAR(r[0], 0.75f, 1e-4f);
  EXPECT_NEAR(r[1], 0.75f - (tol - 0.01f), 1e-4f);
  EXPECT_NEAR(r[2], -(tol + 0.01f), 1e-4f);
  EXPECT_NEAR(DistanceReward(d, tol + 0.01f), r[2], 1e-4f);
  EXPECT_NEAR(DistanceReward(d, tol - 0.01f), r[1], 1e-4f);
  // The episode total is the paper's reward: distances only.
  EXPECT_NEAR(arena.stats().total_reward, -(tol - 0.01f) - (tol + 0.01f), 1e-4);
}

TEST(Arena, ProximityPenaltyRampsWithTheGapAndStaysOutOfEpisodeTotals) {
  ArenaDef off = DefaultArenaDef();
  off.proximity_penalty = 0;
  ArenaDef on = off;
  on.proximity_penalty = 2.0;
  on.proximity_margin = 0.10;
  // Robots 0 and 1 have a 4 cm gap between their edges (60% into the 10 cm margin); robot 2 is
  // far from both.
  const float gap = 0.04f;
  const float centre = float(on.robot_diameter) + gap;
  const std::array<Vec2, kNumRobots> at = {Vec2{1.0f, 1.0f}, Vec2{1.0f + centre, 1.0f},
                                           Vec2{2.0f, 1.0f}};
  const StillStep a_off = StepStill(off, at), a_on = StepStill(on, at);
  const float expected = -2.0f * (1.0f - gap / 0.10f);
  EXPECT_NEAR(a_on.reward[0] - a_off.reward[0], expected, 1e-4f);
  EXPECT_NEAR(a_on.reward[1] - a_off.reward[1], expected, 1e-4f);
  EXPECT_NEAR(a_on.reward[2] - a_off.reward[2], 0.0f, 1e-6f);
  EXPECT_EQ(a_on.stats.agent_collisions, 0);
  EXPECT_DOUBLE_EQ(a_on.stats.total_reward, a_off.stats.total_reward);
  // The ramp: zero at the margin and beyond, the full penalty at contact, never more.
  EXPECT_EQ(ProximityReward(on, float(on.robot_diameter) + 0.10f), 0.0f);
  EXPECT_EQ(ProximityReward(on, 1.0f), 0.0f);
  EXPECT_NEAR(ProximityReward(on, float(on.robot_diameter)), -2.0f, 1e-6f);
  EXPECT_NEAR(ProximityReward(on, 0.0f), -2.0f, 1e-6f);
  EXPECT_EQ(ProximityReward(off, float(off.robot_diameter)), 0.0f);  // 0 turns it off
}

TEST(Arena, BoxProximityPenaltyRampsWithTheGapToABoxAndStaysOutOfEpisodeTotals) {
  ArenaDef off = DefaultArenaDef();
  off.box_proximity_penalty = 0;
  off.proximity_penalty = 0;  // its own test above; here only the term under test
  ArenaDef on = off;
  on.box_proximity_penalty = 2.0;
  on.box_proximity_margin = 0.02;
  // Robot 0 stands 1.2 cm (60% into the 2 cm margin) left of box 0, whose left edge is at
  // x = 2.0 - 0.29; robots 1 and 2 are far from both boxes.
  const float gap = 0.012f;
  const float x = 2.0f - 0.29f - 0.5f * float(on.robot_diameter) - gap;
  const std::array<Vec2, kNumRobots> at = {Vec2{x, 1.5f}, Vec2{2.0f, 0.5f}, Vec2{3.0f, 1.0f}};
  const StillStep a_off = StepStill(off, at), a_on = StepStill(on, at);
  EXPECT_NEAR(a_on.reward[0] - a_off.reward[0], -2.0f * (1.0f - gap / 0.02f), 1e-3f);
  EXPECT_EQ(a_on.reward[1], a_off.reward[1]);
  EXPECT_EQ(a_on.reward[2], a_off.reward[2]);
  EXPECT_EQ(a_on.stats.object_collisions, 0);
  EXPECT_DOUBLE_EQ(a_on.stats.total_reward, a_off.stats.total_reward);  // the paper's reward
  EXPECT_EQ(BoxProximityReward(on, 0.02f), 0.0f);
  EXPECT_NEAR(BoxProximityReward(on, 0.0f), -2.0f, 1e-6f);
  EXPECT_NEAR(BoxProximityReward(on, -0.01f), -2.0f, 1e-6f);  // never more than the penalty
  EXPECT_EQ(BoxProximityReward(off, 0.0f), 0.0f);
}

TEST(Arena, SuccessNeedsEveryTargetHeldAtTheEnd) {
  ArenaDef d = DefaultArenaDef();
  d.episode_steps = 3;
  Arena arena(d);
  const Layout base = OpenLayout(kApart);
  const std::array<Vec2, kNumRobots> held = {base.targets[1], base.targets[2] + Vec2{0.05f, 0},
                                             base.targets[0]};
  arena.Reset(OpenLayout(held), 1);
  EXPECT_TRUE(arena.Achieved());
  float r[kNumRobots];
  const int still[kNumRobots] = {0, 0, 0};
  EXPECT_FALSE(arena.Step(still, r));
  EXPECT_FALSE(arena.Step(still, r));
  EXPECT_TRUE(arena.Step(still, r));  // the third step ends a 3-step episode
  EXPECT_TRUE(arena.stats().achieved);
  // Two robots on one target do not make a formation.
  const std::array<Vec2, kNumRobots> doubled = {base.targets[1], base.targets[1] + Vec2{0.02f, 0},
                                                base.targets[0]};
  arena.Reset(OpenLayout(doubled), 1);
  EXPECT_FALSE(arena.Achieved());
}

TEST(Arena, VelocityModelDampsClampsAndFilters) {
  const ArenaDef d = DefaultArenaDef();
  // From rest, one push: raw = a dt; the filter passes alpha = 1 - exp(-dt / tau).
  const float dt = float(d.decision_dt), acc = float(d.acceleration);
  const float alpha = 1.0f - std::exp(-dt / float(d.lowpass_time_constant));
  Vec2 v = NextVelocity(d, {0, 0}, Toward(90));
  EXPECT_NEAR(v.x, 0.0f, 1e-6f);
  EXPECT_NEAR(v.y, alpha * acc * dt, 1e-6f);
  // Pushing forever converges to the speed limit, never beyond.
  for (int k = 0; k < 50; ++k) v = NextVelocity(d, v, Toward(90));
  EXPECT_NEAR(Length(v), d.max_speed, 1e-4f);
  // Zero action: damping bleeds speed off.
  const Vec2 coast = NextVelocity(d, v, 0);
  EXPECT_LT(Length(coast), Length(v));
  const float keep = 1.0f - float(d.damping) * dt;
  EXPECT_NEAR(coast.y, v.y + alpha * (keep * v.y - v.y), 1e-5f);
}

TEST(Arena, EpisodesLastEpisodeSteps) {
  Arena arena(DefaultArenaDef());
  arena.Reset(11);
  float r[kNumRobots];
  const int act[kNumRobots] = {1, 2, 3};
  int steps = 0;
  while (!arena.Step(act, r)) ++steps;
  EXPECT_EQ(steps + 1, 35);
  EXPECT_EQ(arena.stats().steps, 35);
}

TEST(Arena, SameSeedSameEpisodeBitForBit) {
  const ArenaDef d = DefaultArenaDef();
  auto run = [&](uint64_t seed) {
    Arena arena(d);
    arena.Reset(seed);
    Rng rng(seed);
    std::vector<uint64_t> hashes;
    float r[kNumRobots];
    for (bool done = false; !done;) {
      int act[kNumRobots];
      for (int& a : act) a = int(rng.Below(9));
      done = arena.Step(act, r);
      hashes.push_back(arena.StateHash());
    }
    return hashes;
  };
  EXPECT_EQ(run(21), run(21));
  EXPECT_NE(run(21).back(), run(22).back());
}

}  // namespace
}  // namespace ddq

namespace ddq {
namespace {

// Every robot pushed the same way for one decision from rest, on the open layout.
std::array<Vec2, kNumRobots> MovesAfterOnePush(Arena& arena, uint64_t seed, int action) {
  arena.Reset(OpenLayout(kApart), seed);
  const int push[kNumRobots] = {action, action, action};
  float rewards[kNumRobots];
  arena.Step(push, rewards);
  std::array<Vec2, kNumRobots> moved;
  for (int i = 0; i < kNumRobots; ++i) moved[i] = arena.position(i) - kApart[size_t(i)];
  return moved;
}

TEST(ArenaRandomisation, GainScalesWhatEachRobotMakesOfItsCommand) {
  ArenaDef d = DefaultArenaDef();
  Arena perfect(d);
  const auto nominal = MovesAfterOnePush(perfect, 3, Toward(0));
  d.actuation_gain_spread = 0.2;
  Arena worn(d);
  bool any_off = false;
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    const auto moved = MovesAfterOnePush(worn, seed, Toward(0));
    for (int i = 0; i < kNumRobots; ++i) {
      const Actuation a = worn.actuation(i);
      ASSERT_GE(a.gain, 0.8f);
      ASSERT_LE(a.gain, 1.2f);
      EXPECT_NEAR(moved[size_t(i)].x, a.gain * nominal[size_t(i)].x, 2e-4f) << "robot " << i;
      any_off |= std::fabs(a.gain - 1) > 0.02f;
    }
  }
  EXPECT_TRUE(any_off) << "the gains are drawn, not all 1";
  // The draws are the episode's: the same seed, the same robots.
  worn.Reset(OpenLayout(kApart), 4);
  const float g = worn.actuation(2).gain;
  worn.Reset(OpenLayout(kApart), 9);
  worn.Reset(OpenLayout(kApart), 4);
  EXPECT_EQ(worn.actuation(2).gain, g);
}

TEST(ArenaRandomisation, ACommandInsideTheDeadZoneDoesNotMoveTheRobot) {
  ArenaDef d = DefaultArenaDef();
  d.actuation_dead_zone = 0.2;  // U(0, 0.2) m/s per robot
  Arena arena(d);
  int stuck = 0, moving = 0;
  for (uint64_t seed = 1; seed <= 12; ++seed) {
    const auto moved = MovesAfterOnePush(arena, seed, Toward(90));
    for (int i = 0; i < kNumRobots; ++i) {
      const float command = Length(arena.velocity(i));
      if (command < arena.actuation(i).dead_zone) {
        EXPECT_EQ(Length(moved[size_t(i)]), 0.0f) << "seed " << seed << " robot " << i;
        ++stuck;
      } else {
        EXPECT_GT(moved[size_t(i)].y, 0.0f) << "seed " << seed << " robot " << i;
        ++moving;
      }
    }
  }
  EXPECT_GT(stuck, 0);
  EXPECT_GT(moving, 0);
}

TEST(ArenaRandomisation, LatencyHoldsThePreviousCommandForItsSubsteps) {
  ArenaDef d = DefaultArenaDef();
  Arena perfect(d);
  const auto nominal = MovesAfterOnePush(perfect, 3, Toward(0));
  d.command_latency = d.decision_dt;  // up to a whole decision
  Arena late(d);
  bool partial = false;
  for (uint64_t seed = 1; seed <= 8; ++seed) {
    const auto moved = MovesAfterOnePush(late, seed, Toward(0));
    for (int i = 0; i < kNumRobots; ++i) {
      const int l = late.actuation(i).latency_substeps;
      ASSERT_GE(l, 0);
      ASSERT_LE(l, d.substeps);
      // From rest the previous command is zero: only the substeps after the latency move it.
      EXPECT_NEAR(moved[size_t(i)].x, nominal[size_t(i)].x * float(d.substeps - l) / d.substeps,
                  2e-4f)
          << "seed " << seed << " robot " << i << " latency " << l;
      partial |= l > 0 && l < d.substeps;
    }
  }
  EXPECT_TRUE(partial);
}

TEST(ArenaRandomisation, PositionNoiseMovesWhatTheRobotsSeeNotWhereTheyAre) {
  ArenaDef d = DefaultArenaDef();
  Arena clean(d);
  d.position_noise = 0.01;
  Arena noisy(d);
  clean.Reset(OpenLayout(kApart), 7);
  noisy.Reset(OpenLayout(kApart), 7);
  float a[kNumRobots * kObsDim], b[kNumRobots * kObsDim], again[kNumRobots * kObsDim];
  double sum_sq = 0;
  int n = 0;
  const int still[kNumRobots] = {0, 0, 0};
  float rewards[kNumRobots];
  for (int step = 0; step < 20; ++step) {
    clean.Observe(a);
    noisy.Observe(b);
    noisy.Observe(again);
    for (int k = 0; k < kNumRobots * kObsDim; ++k) ASSERT_EQ(b[k], again[k]) << "one draw a step";
    for (int i = 0; i < kNumRobots; ++i)
      for (int c = 0; c < 2; ++c) {
        const double e =
            (b[i * kObsDim + obs::kP + c] - a[i * kObsDim + obs::kP + c]) * d.position_scale;
        sum_sq += e * e, ++n;
      }
    for (int i = 0; i < kNumRobots; ++i) ASSERT_EQ(clean.position(i).x, noisy.position(i).x);
    clean.Step(still, rewards);
    noisy.Step(still, rewards);
  }
  const double rms = std::sqrt(sum_sq / n);
  EXPECT_GT(rms, 0.007);
  EXPECT_LT(rms, 0.013);
}

}  // namespace
}  // namespace ddq
