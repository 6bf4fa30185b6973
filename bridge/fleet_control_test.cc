// The bridge's fleet without DDS, rule by rule: when a team drives and when it is held at zero
// (and which RobotState says why), the e-stop's latch, the per-robot enable, the policy checks,
// the layouts, and the counters the status topic reports.
#include "bridge/fleet_control.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "core/config/config.h"
#include "core/config/run_config.h"
#include "core/policy/q_policy.h"

namespace ddq {
namespace {

using Clock = FleetControl::Clock;
using std::chrono::milliseconds;

// A field with nothing in it but its walls, the policy's size unless told otherwise.
FieldLayout Field(double width = 4, double height = 3, double target_x = 3) {
  FieldLayout f;
  f.width = width;
  f.height = height;
  for (Obb& r : f.rects) r = {{-10, -10}, {0.1f, 0.1f}, 0};
  for (size_t j = 0; j < f.targets.size(); ++j) f.targets[j] = {float(target_x), 0.8f + 0.7f * j};
  return f;
}

PolicyUpdate Policy(const DdqConfig& cfg, uint64_t version = 1) {
  Rng rng(version);
  return {std::make_shared<const nn::Mlp>(QLayerSizes(cfg.learner, cfg.arena.NumActions()), rng),
          cfg.arena, version, "sha"};
}

bool IsZero(const BodyTwist& b) { return b.vx == 0 && b.vy == 0 && b.w == 0; }

struct Fixture {
  explicit Fixture(int teams = 1, std::vector<FieldLayout> fixed = {}, std::vector<int> off = {})
      : fleet(cfg.arena, cfg.bridge, teams, fixed, off) {}
  DdqConfig cfg;
  FleetControl fleet;
  Clock::time_point now = Clock::now();

  void PoseAll(size_t team, Clock::time_point at) {
    for (size_t i = 0; i < kNumRobots; ++i)
      fleet.TakePose(team * kNumRobots + i, {{0.5f, 0.8f + 0.7f * i}, 0.0}, at);
  }
  RobotState State(size_t k) { return fleet.Reports(now)[k].state; }
  // Team 0 ready to drive: a policy, a layout and fresh poses.
  void Ready() {
    ASSERT_EQ(fleet.OfferPolicy(Policy(cfg)), "");
    ASSERT_TRUE(fleet.TakeLayout(0, Field()));
    PoseAll(0, now);
  }
};

TEST(FleetControl, HoldsEveryRobotAtZeroUntilThereIsAPolicy) {
  Fixture f;
  ASSERT_TRUE(f.fleet.TakeLayout(0, Field()));
  f.PoseAll(0, f.now);
  for (const BodyTwist& b : f.fleet.DriveTeam(0, f.now)) EXPECT_TRUE(IsZero(b));
  for (size_t k = 0; k < kNumRobots; ++k) EXPECT_EQ(f.State(k), RobotState::kNoPolicy);
  EXPECT_EQ(f.fleet.counters().commands, 3u);
  EXPECT_EQ(f.fleet.counters().decisions, 0u);
}

TEST(FleetControl, DrivesWithAPolicyALayoutAndFreshPoses) {
  Fixture f;
  f.Ready();
  // The decision's commands ramp from rest: some robot moves within its eight ticks.
  bool moved = false;
  for (int tick = 0; tick < 8; ++tick) {
    for (const BodyTwist& b : f.fleet.DriveTeam(0, f.now)) moved |= !IsZero(b);
    if (tick == 0) {
      for (size_t k = 0; k < kNumRobots; ++k) EXPECT_EQ(f.State(k), RobotState::kDriving);
    }
  }
  EXPECT_TRUE(moved);
  EXPECT_EQ(f.fleet.counters().decisions, 1u);
  EXPECT_EQ(f.fleet.progress(0).decisions, 1);
  EXPECT_EQ(f.fleet.counters().commands, 24u);
}

TEST(FleetControl, RefusesAPolicyOfTheWrongShapeOrWithANaN) {
  Fixture f;
  Rng rng(1);
  PolicyUpdate narrow{std::make_shared<const nn::Mlp>(std::vector<int>{10, 8, 5}, rng), f.cfg.arena,
                      1, ""};
  EXPECT_NE(f.fleet.OfferPolicy(narrow).find("30-float observation"), std::string::npos);
  PolicyUpdate few{std::make_shared<const nn::Mlp>(std::vector<int>{kObsDim, 8, 2}, rng),
                   f.cfg.arena, 2, ""};
  EXPECT_NE(f.fleet.OfferPolicy(few).find("actions"), std::string::npos);
  PolicyUpdate nan = Policy(f.cfg, 3);
  auto q = std::make_shared<nn::Mlp>(*nan.q);
  q->layers().front().w(0, 0) = std::numeric_limits<float>::quiet_NaN();
  nan.q = q;
  EXPECT_EQ(f.fleet.OfferPolicy(nan), "a non-finite parameter");
  EXPECT_FALSE(f.fleet.policy().has_value());
  EXPECT_EQ(f.fleet.counters().policies_rejected, 3u);
  EXPECT_EQ(f.fleet.OfferPolicy(Policy(f.cfg, 4)), "");
  EXPECT_EQ(f.fleet.policy()->version, 4u);
  EXPECT_EQ(f.fleet.counters().policies, 1u);
}

TEST(FleetControl, AWrongSizedFieldIsHeldAndCountedOnce) {
  Fixture f;
  ASSERT_EQ(f.fleet.OfferPolicy(Policy(f.cfg)), "");
  for (const BodyTwist& b : f.fleet.DriveTeam(0, f.now)) EXPECT_TRUE(IsZero(b));
  EXPECT_EQ(f.State(0), RobotState::kNoLayout);  // none yet
  ASSERT_TRUE(f.fleet.TakeLayout(0, Field(5, 3)));
  f.PoseAll(0, f.now);
  for (int tick = 0; tick < 3; ++tick)
    for (const BodyTwist& b : f.fleet.DriveTeam(0, f.now)) EXPECT_TRUE(IsZero(b));
  EXPECT_EQ(f.State(0), RobotState::kNoLayout);
  EXPECT_EQ(f.fleet.counters().layouts_invalid, 1u);
}

TEST(FleetControl, ARobotWithoutAPoseHoldsItsTeam) {
  Fixture f;
  ASSERT_EQ(f.fleet.OfferPolicy(Policy(f.cfg)), "");
  ASSERT_TRUE(f.fleet.TakeLayout(0, Field()));
  f.fleet.TakePose(0, {{0.5f, 0.8f}, 0}, f.now);
  f.fleet.TakePose(1, {{0.5f, 1.5f}, 0}, f.now);
  f.fleet.DriveTeam(0, f.now);
  for (size_t k = 0; k < kNumRobots; ++k) EXPECT_EQ(f.State(k), RobotState::kNoPose);
  EXPECT_EQ(f.fleet.Reports(f.now)[2].pose_age, -1.0);
}

TEST(FleetControl, AStalePoseStopsTheTeamOnceAndAFreshOneResumesIt) {
  Fixture f;
  f.Ready();
  f.fleet.DriveTeam(0, f.now);
  ASSERT_EQ(f.State(0), RobotState::kDriving);
  const auto later = f.now + milliseconds(int(f.cfg.bridge.pose_timeout * 1000) + 100);
  for (int tick = 0; tick < 3; ++tick)
    for (const BodyTwist& b : f.fleet.DriveTeam(0, later)) EXPECT_TRUE(IsZero(b));
  EXPECT_EQ(f.fleet.Reports(later)[1].state, RobotState::kStalePose);
  EXPECT_EQ(f.fleet.counters().stale_stops, 1u);  // one stop, not one per tick
  f.PoseAll(0, later);
  f.fleet.DriveTeam(0, later);
  EXPECT_EQ(f.fleet.Reports(later)[1].state, RobotState::kDriving);
}

TEST(FleetControl, TheEstopLatchesUntilAnExplicitReset) {
  Fixture f;
  f.Ready();
  EXPECT_TRUE(f.fleet.Estop(true));
  EXPECT_FALSE(f.fleet.Estop(true));  // already latched
  for (const BodyTwist& b : f.fleet.DriveTeam(0, f.now)) EXPECT_TRUE(IsZero(b));
  EXPECT_EQ(f.State(0), RobotState::kEstop);
  EXPECT_FALSE(f.fleet.Estop(false));  // a false on rt/estop never releases it
  EXPECT_FALSE(f.fleet.EstopReset(false));
  EXPECT_TRUE(f.fleet.estop());
  EXPECT_TRUE(f.fleet.EstopReset(true));
  f.fleet.DriveTeam(0, f.now);
  EXPECT_EQ(f.State(0), RobotState::kDriving);
  EXPECT_EQ(f.fleet.counters().estops, 1u);
  EXPECT_EQ(f.fleet.counters().estop_resets, 1u);
}

TEST(FleetControl, ADisabledRobotIsHeldWhileItsTeamDrives) {
  Fixture f(1, {}, {1});
  f.Ready();
  for (int tick = 0; tick < 8; ++tick) {
    const auto cmds = f.fleet.DriveTeam(0, f.now);
    EXPECT_TRUE(IsZero(cmds[1]));
  }
  EXPECT_EQ(f.State(0), RobotState::kDriving);
  EXPECT_EQ(f.State(1), RobotState::kDisabled);
  EXPECT_FALSE(f.fleet.SetEnabled(1, false));  // no change
  EXPECT_TRUE(f.fleet.SetEnabled(1, true));
  f.fleet.DriveTeam(0, f.now);
  EXPECT_EQ(f.State(1), RobotState::kDriving);
  EXPECT_THROW(FleetControl(f.cfg.arena, f.cfg.bridge, 1, {}, {3}), ConfigError);
  EXPECT_THROW(FleetControl(f.cfg.arena, f.cfg.bridge, 0, {}, {}), ConfigError);
}

TEST(FleetControl, ANonFiniteCommandIsAFaultAndZero) {
  Fixture f;
  f.Ready();
  f.fleet.TakePose(2, {{0.5f, 2.2f}, std::nan("")}, f.now);
  const auto cmds = f.fleet.DriveTeam(0, f.now);
  EXPECT_TRUE(IsZero(cmds[2]));
  EXPECT_EQ(f.State(2), RobotState::kFault);
  EXPECT_EQ(f.State(0), RobotState::kDriving);
  EXPECT_EQ(f.fleet.counters().faults, 1u);
}

TEST(FleetControl, ATeamFinishesAfterMaxDecisions) {
  Fixture f;
  f.cfg.bridge.max_decisions = 2;
  f.fleet = FleetControl(f.cfg.arena, f.cfg.bridge, 1, {}, {});
  f.Ready();
  int driving_ticks = 0;
  for (int tick = 0; tick < 40; ++tick) {
    f.fleet.DriveTeam(0, f.now);
    driving_ticks += f.State(0) == RobotState::kDriving;
  }
  EXPECT_EQ(f.State(0), RobotState::kFinished);
  EXPECT_TRUE(f.fleet.progress(0).finished);
  EXPECT_EQ(f.fleet.progress(0).decisions, 2);
  EXPECT_EQ(driving_ticks, 16);  // two decisions of eight ticks
}

TEST(FleetControl, ANewLayoutRestartsTheEpisodeAndTheSameOneDoesNot) {
  Fixture f;
  f.Ready();
  f.fleet.DriveTeam(0, f.now);
  ASSERT_EQ(f.fleet.progress(0).decisions, 1);
  EXPECT_EQ(f.fleet.progress(0).layout_generation, 1u);
  EXPECT_FALSE(f.fleet.TakeLayout(0, Field()));
  EXPECT_EQ(f.fleet.progress(0).decisions, 1);
  EXPECT_TRUE(f.fleet.TakeLayout(0, Field(4, 3, 2.5)));
  EXPECT_EQ(f.fleet.progress(0).decisions, 0);
  EXPECT_EQ(f.fleet.progress(0).layout_generation, 2u);
  EXPECT_EQ(f.fleet.counters().layouts, 3u);
}

TEST(FleetControl, FixedLayoutsTakeNoOther) {
  Fixture f(2, {Field()});
  EXPECT_FALSE(f.fleet.TakeLayout(1, Field(4, 3, 2.5)));
  EXPECT_EQ(f.fleet.progress(1).layout_generation, 1u);
  ASSERT_EQ(f.fleet.OfferPolicy(Policy(f.cfg)), "");
  f.PoseAll(1, f.now);
  f.fleet.DriveTeam(1, f.now);
  EXPECT_EQ(f.State(3), RobotState::kDriving);
  EXPECT_EQ(f.State(0), RobotState::kNoPolicy);  // team 0 not driven yet
}

TEST(FleetControl, StopAllSendsZeroToEveryRobot) {
  Fixture f(2);
  f.Ready();
  f.fleet.DriveTeam(0, f.now);
  const auto zeros = f.fleet.StopAll();
  ASSERT_EQ(zeros.size(), 6u);
  for (const BodyTwist& b : zeros) EXPECT_TRUE(IsZero(b));
  for (const RobotReport& r : f.fleet.Reports(f.now)) {
    EXPECT_EQ(r.state, RobotState::kFault);
    EXPECT_TRUE(IsZero(r.sent));
  }
  EXPECT_EQ(f.fleet.Reports(f.now)[4].name, "robot4");
}

}  // namespace
}  // namespace ddq
