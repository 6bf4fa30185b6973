#include "twin/wheel.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace ddq {
namespace {

double Sign(double x) { return x > 0 ? 1.0 : (x < 0 ? -1.0 : 0.0); }

}  // namespace

FirstOrderLag::FirstOrderLag(double time_constant, double dt)
    : alpha_(time_constant > 0 ? 1.0 - std::exp(-dt / time_constant) : 1.0) {}

double FirstOrderLag::Step(double input) {
  x_ += alpha_ * (input - x_);
  return x_;
}

WheelPlantParams NominalPlant(const TwinDef& def) {
  WheelPlantParams p;
  p.gain = 1.0;
  p.time_constant = def.nominal_time_constant;
  p.max_command = def.max_wheel_command;
  return p;
}

WheelPlantParams ErrorPlant(const TwinDef& def, uint64_t seed, int wheel) {
  Rng rng(MixSeed(seed, 0x57484545ull /* "WHEE" */, uint64_t(wheel)));
  WheelPlantParams p;
  p.gain = def.gain * (1.0 + rng.Uniform(-def.gain_spread, def.gain_spread));
  p.time_constant = def.time_constant;
  p.extra_lag = def.extra_lag;
  p.dead_zone = def.dead_zone;
  p.coulomb_friction = def.coulomb_friction;
  p.encoder_quantum = def.encoder_quantum;
  p.encoder_noise = def.encoder_noise;
  p.max_command = def.max_wheel_command;
  return p;
}

WheelPlant::WheelPlant(const WheelPlantParams& p, double dt, uint64_t noise_seed)
    : p_(p), extra_(p.extra_lag, dt), main_(p.time_constant, dt), noise_(noise_seed) {}

double WheelPlant::Step(double u) {
  u = std::clamp(u, -p_.max_command, p_.max_command);
  // The dead zone: a band of commands that do not move the wheel at all.
  const double drive = Sign(u) * std::max(0.0, std::abs(u) - p_.dead_zone);
  double force = p_.gain * drive;
  // Coulomb friction opposes the motion; at rest it holds the wheel against a weaker drive.
  const double y = main_.value();
  if (std::abs(y) > 1e-6) {
    force -= p_.coulomb_friction * Sign(y);
  } else {
    force = Sign(force) * std::max(0.0, std::abs(force) - p_.coulomb_friction);
  }
  return main_.Step(extra_.Step(force));
}

double WheelPlant::Measure() {
  double v = main_.value();
  if (p_.encoder_noise > 0) v += p_.encoder_noise * noise_.Normal();
  if (p_.encoder_quantum > 0) v = std::round(v / p_.encoder_quantum) * p_.encoder_quantum;
  return v;
}

Pid::Pid(PidGains gains, double dt, double integral_limit)
    : g_(gains), dt_(dt), limit_(integral_limit) {}

double Pid::Step(double error) {
  last_integral_ = integral_;
  integral_ += error * dt_;
  if (g_.ki > 0) integral_ = std::clamp(integral_, -limit_ / g_.ki, limit_ / g_.ki);
  const double derivative = first_ ? 0.0 : (error - last_error_) / dt_;
  first_ = false;
  last_error_ = error;
  return g_.kp * error + g_.ki * integral_ + g_.kd * derivative;
}

void Pid::Saturated() { integral_ = last_integral_; }

void Pid::Reset() {
  integral_ = last_integral_ = last_error_ = 0;
  first_ = true;
}

const char* Name(WheelControl c) { return c == WheelControl::kMec ? "mec" : "pid"; }

WheelController::WheelController(const TwinDef& def, WheelControl kind, double dt)
    : kind_(kind),
      max_command_(def.max_wheel_command),
      pid_(kind == WheelControl::kMec ? PidGains{def.mec_kp, def.mec_ki, def.mec_kd}
                                      : PidGains{def.pid_kp, def.pid_ki, def.pid_kd},
           dt, def.integral_limit),
      nominal_(def.nominal_time_constant, dt) {}

double WheelController::Command(double reference, double measured) {
  // The error each controller works on: the reference itself (PID), or the nominal model's
  // response to it (MEC). yn is the nominal output for this period, before it advances.
  const double error =
      kind_ == WheelControl::kMec ? nominal_.value() - measured : reference - measured;
  double u = reference + pid_.Step(error);
  if (std::abs(u) > max_command_) {
    if (Sign(error) == Sign(u)) pid_.Saturated();
    u = std::clamp(u, -max_command_, max_command_);
  }
  nominal_.Step(reference);
  return u;
}

TwinDrive::TwinDrive(const TwinDef& def, WheelControl kind, uint64_t plant_seed)
    : TwinDrive(def, kind,
                {ErrorPlant(def, plant_seed, 0), ErrorPlant(def, plant_seed, 1),
                 ErrorPlant(def, plant_seed, 2)},
                MixSeed(plant_seed, 0x454E43ull /* "ENC" */)) {}

TwinDrive::TwinDrive(const TwinDef& def, WheelControl kind,
                     const std::array<WheelPlantParams, 3>& plants, uint64_t noise_seed)
    : dt_(1.0 / def.control_hz),
      kin_(def.wheel_distance),
      plants_{WheelPlant(plants[0], dt_, MixSeed(noise_seed, 0)),
              WheelPlant(plants[1], dt_, MixSeed(noise_seed, 1)),
              WheelPlant(plants[2], dt_, MixSeed(noise_seed, 2))},
      controllers_{WheelController(def, kind, dt_), WheelController(def, kind, dt_),
                   WheelController(def, kind, dt_)} {}

BodyTwist TwinDrive::Step(const BodyTwist& reference) {
  const WheelSpeeds ref = kin_.ToWheels(reference);
  for (int k = 0; k < 3; ++k) {
    const double u = controllers_[size_t(k)].Command(ref[size_t(k)], plants_[size_t(k)].Measure());
    speeds_[size_t(k)] = plants_[size_t(k)].Step(u);
  }
  return kin_.ToBody(speeds_);
}

Vec2 TwinRobot::Step(const BodyTwist& reference) {
  const BodyTwist body = drive.Step(reference);
  const BodyTwist world = BodyToWorld(body, heading);
  heading += body.w * drive.dt();
  return {float(world.vx), float(world.vy)};
}

}  // namespace ddq
