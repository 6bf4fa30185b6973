// The twin's robot model: omni-wheel kinematics against the paper's matrix, the plant's and the
// controllers' step responses against the analytic first-order response, the MEC equal to the
// nominal model when there is no model error and better than the factory PID when there is, and
// a stable closed loop across the configured ranges of error.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "twin/omni.h"
#include "twin/wheel.h"

namespace ddq {
namespace {

constexpr double kDt = 0.01;

TEST(OmniKinematics, IsThePapersMatrix) {
  const double d = 0.15, h = std::sqrt(3.0) / 2;
  const OmniKinematics k(d);
  const double want[3][3] = {{0, -1, d}, {-h, 0.5, d}, {h, 0.5, d}};
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) EXPECT_DOUBLE_EQ(k.M()(r, c), want[r][c]) << r << "," << c;
  EXPECT_TRUE((k.M() * k.MInverse()).isIdentity(1e-12));
  EXPECT_TRUE((k.MInverse() * k.M()).isIdentity(1e-12));
  // Pure rotation turns every wheel at d w; pure +x leaves wheel 1 still.
  const WheelSpeeds spin = k.ToWheels({0, 0, 2.0});
  for (double v : spin) EXPECT_NEAR(v, 2.0 * d, 1e-12);
  const WheelSpeeds ahead = k.ToWheels({0.3, 0, 0});
  EXPECT_NEAR(ahead[0], 0, 1e-12);
  EXPECT_NEAR(ahead[1], -h * 0.3, 1e-12);
  EXPECT_NEAR(ahead[2], h * 0.3, 1e-12);
}

TEST(OmniKinematics, RoundTrips) {
  const OmniKinematics k(0.12);
  Rng rng(3);
  for (int i = 0; i < 100; ++i) {
    const BodyTwist t{rng.Uniform(-0.5, 0.5), rng.Uniform(-0.5, 0.5), rng.Uniform(-3, 3)};
    const BodyTwist back = k.ToBody(k.ToWheels(t));
    EXPECT_NEAR(back.vx, t.vx, 1e-12);
    EXPECT_NEAR(back.vy, t.vy, 1e-12);
    EXPECT_NEAR(back.w, t.w, 1e-12);
    const WheelSpeeds w{rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1, 1)};
    const WheelSpeeds w2 = k.ToWheels(k.ToBody(w));
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(w2[size_t(j)], w[size_t(j)], 1e-12);
    const double theta = rng.Uniform(-M_PI, M_PI);
    const BodyTwist world = BodyToWorld(t, theta), body = WorldToBody(world, theta);
    EXPECT_NEAR(body.vx, t.vx, 1e-12);
    EXPECT_NEAR(body.vy, t.vy, 1e-12);
    EXPECT_NEAR(std::hypot(world.vx, world.vy), std::hypot(t.vx, t.vy), 1e-12);
  }
  EXPECT_THROW(OmniKinematics(0.0), std::invalid_argument);
}

TEST(WheelPlant, NominalStepIsTheAnalyticFirstOrderResponse) {
  TwinDef def;
  WheelPlant plant(NominalPlant(def), kDt, 1);
  for (int k = 1; k <= 300; ++k) {
    const double y = plant.Step(0.3);
    EXPECT_NEAR(y, 0.3 * (1 - std::exp(-k * kDt / 0.2)), 1e-12) << "step " << k;
  }
}

TEST(WheelPlant, EachModelErrorDoesWhatItSays) {
  auto final_speed = [](const WheelPlantParams& p, double u, int steps = 500) {
    WheelPlant plant(p, kDt, 1);
    double y = 0;
    for (int k = 0; k < steps; ++k) y = plant.Step(u);
    return y;
  };
  WheelPlantParams p;
  p.gain = 0.8;
  EXPECT_NEAR(final_speed(p, 0.3), 0.24, 1e-6);
  p = {};
  p.dead_zone = 0.05;
  EXPECT_EQ(final_speed(p, 0.04), 0.0);
  EXPECT_NEAR(final_speed(p, 0.3), 0.25, 1e-6);
  p = {};
  p.coulomb_friction = 0.02;
  EXPECT_EQ(final_speed(p, 0.015), 0.0);  // held at rest
  EXPECT_NEAR(final_speed(p, 0.3), 0.28, 1e-6);
  p = {};
  p.max_command = 0.2;
  EXPECT_NEAR(final_speed(p, 0.5), 0.2, 1e-6);
  // An extra pole: slower at first, the same in the end.
  p = {};
  p.extra_lag = 0.05;
  EXPECT_LT(final_speed(p, 0.3, 10), 0.3 * (1 - std::exp(-10 * kDt / 0.2)));
  EXPECT_NEAR(final_speed(p, 0.3), 0.3, 1e-6);
  // The encoder: quantised readings, noise around the truth.
  p = {};
  p.encoder_quantum = 0.01;
  WheelPlant q(p, kDt, 1);
  for (int k = 0; k < 20; ++k) q.Step(0.3);
  EXPECT_NEAR(std::fmod(q.Measure() / 0.01, 1.0), 0.0, 1e-9);
  EXPECT_NEAR(q.Measure(), q.speed(), 0.005 + 1e-12);
  p = {};
  p.encoder_noise = 0.01;
  WheelPlant n(p, kDt, 2);
  double sum = 0, sq = 0;
  for (int k = 0; k < 4000; ++k) {
    const double e = n.Measure() - n.speed();
    sum += e, sq += e * e;
  }
  EXPECT_NEAR(sum / 4000, 0.0, 0.001);
  EXPECT_NEAR(std::sqrt(sq / 4000), 0.01, 0.001);
}

// The wheel's speed under `kind` following reference `r(t)`, and the nominal model's response
// Pn r, sampled every period.
struct Track {
  std::vector<double> y, nominal;
};
Track Follow(const TwinDef& def, WheelControl kind, const WheelPlantParams& plant,
             double (*r)(double), double seconds) {
  WheelPlant p(plant, kDt, 5);
  WheelController c(def, kind, kDt);
  FirstOrderLag pn(def.nominal_time_constant, kDt);
  Track t;
  for (int k = 0; k < int(seconds / kDt); ++k) {
    const double ref = r(k * kDt);
    t.y.push_back(p.Step(c.Command(ref, p.Measure())));
    t.nominal.push_back(pn.Step(ref));
  }
  return t;
}

double Rms(const Track& t) {
  double s = 0;
  for (size_t k = 0; k < t.y.size(); ++k) s += (t.y[k] - t.nominal[k]) * (t.y[k] - t.nominal[k]);
  return std::sqrt(s / double(t.y.size()));
}

double Step03(double) { return 0.3; }
// Accelerate, cruise, turn back, stop: the kind of profile a decision sequence gives a wheel.
double Profile(double t) {
  if (t < 1) return 0.25 * t;
  if (t < 3) return 0.25;
  if (t < 4) return 0.25 - 0.4 * (t - 3);
  if (t < 6) return -0.15;
  return 0.0;
}

TEST(WheelControl, WithNoModelErrorTheMecIsTheNominalModel) {
  TwinDef def;
  for (double (*r)(double) : {Step03, Profile}) {
    const Track t = Follow(def, WheelControl::kMec, NominalPlant(def), r, 8.0);
    for (size_t k = 0; k < t.y.size(); ++k) ASSERT_NEAR(t.y[k], t.nominal[k], 1e-12) << k;
  }
  // The MEC's step response is then the analytic one.
  const Track s = Follow(def, WheelControl::kMec, NominalPlant(def), Step03, 2.0);
  for (size_t k = 0; k < s.y.size(); ++k)
    ASSERT_NEAR(s.y[k], 0.3 * (1 - std::exp(-double(k + 1) * kDt / 0.2)), 1e-12);
}

TEST(WheelControl, TheMecBeatsTheFactoryPidUnderModelError) {
  TwinDef def;  // the documented default model error
  for (int wheel = 0; wheel < 3; ++wheel) {
    const WheelPlantParams plant = ErrorPlant(def, 11, wheel);
    const double mec = Rms(Follow(def, WheelControl::kMec, plant, Profile, 8.0));
    const double pid = Rms(Follow(def, WheelControl::kFactoryPid, plant, Profile, 8.0));
    EXPECT_LT(mec, 0.5 * pid) << "wheel " << wheel << ": MEC " << mec << " m/s, PID " << pid;
  }
}

// Across the configured ranges of model error, both loops stay bounded, and the MEC settles on
// the reference; the factory PID (weak gains, feed-forward) settles somewhere, without
// oscillating.
TEST(WheelControl, TheClosedLoopIsStableAcrossTheConfiguredErrorRanges) {
  TwinDef def;
  int cases = 0;
  for (double gain : {0.5, 0.85, 1.0, 1.5, 2.0})
    for (double tau : {0.05, 0.2, 0.5, 1.0})
      for (double lag : {0.0, 0.03, 0.1, 0.2})
        for (double dz : {0.0, 0.03}) {
          WheelPlantParams p = ErrorPlant(def, 1, 0);
          p.gain = gain, p.time_constant = tau, p.extra_lag = lag, p.dead_zone = dz;
          for (WheelControl kind : {WheelControl::kMec, WheelControl::kFactoryPid}) {
            const Track t = Follow(def, kind, p, Step03, 20.0);
            double lo = 1e9, hi = -1e9, peak = 0;
            for (size_t k = 0; k < t.y.size(); ++k) {
              peak = std::max(peak, std::abs(t.y[k]));
              if (k >= t.y.size() - 200) lo = std::min(lo, t.y[k]), hi = std::max(hi, t.y[k]);
            }
            const std::string what = std::string(Name(kind)) + " gain " + std::to_string(gain) +
                                     " tau " + std::to_string(tau) + " lag " + std::to_string(lag) +
                                     " dead zone " + std::to_string(dz);
            EXPECT_LT(peak, 2.0 * def.max_wheel_command) << what;
            EXPECT_LT(hi - lo, 0.02) << what << ": still swinging after 18 s";
            // Settling on 0.3 m/s needs a drive of 0.3 / gain + dead zone, which must fit under
            // the command limit and the integral clamp (gain 0.5 with a dead zone does not).
            const double drive = 0.3 / gain + dz;
            const bool reachable =
                drive <= def.max_wheel_command && drive - 0.3 <= def.integral_limit;
            if (kind == WheelControl::kMec && reachable) {
              EXPECT_NEAR(0.5 * (hi + lo), 0.3, 0.02) << what;
            }
            ++cases;
          }
        }
  EXPECT_EQ(cases, 320);
}

TEST(TwinDrive, UnequalWheelsTurnAnUncompensatedRobotMoreThanOneWithTheMec) {
  TwinDef def;
  def.encoder_noise = 0;
  // Wheels 2 and 3, which carry +x motion, at 78% and 92% of nominal.
  std::array<WheelPlantParams, 3> plants;
  for (int k = 0; k < 3; ++k) plants[size_t(k)] = ErrorPlant(def, 21, k);
  plants[1].gain = 0.78, plants[2].gain = 0.92;
  auto heading_after = [&](WheelControl kind) {
    TwinDrive drive(def, kind, plants, 21);
    double theta = 0;
    for (int k = 0; k < 400; ++k) theta += drive.Step({0.2, 0.0, 0.0}).w * drive.dt();
    return std::abs(theta);
  };
  const double pid = heading_after(WheelControl::kFactoryPid),
               mec = heading_after(WheelControl::kMec);
  EXPECT_GT(pid, 0.05) << "unequal wheels should turn the robot";
  EXPECT_LT(mec, 0.5 * pid) << "MEC " << mec << " rad, PID " << pid << " rad";
}

}  // namespace
}  // namespace ddq
