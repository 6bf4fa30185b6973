// One robot's wheels as the twin simulates them (paper §5.2, Fig. 23): per wheel, a plant P(s)
// with model error relative to the nominal model Pn(s) = 1/(T s + 1), driven by either the
// factory PID or the model error compensator (MEC), all discretised at the firmware's control
// rate. docs/TWIN.md draws the block diagrams.
//
//   factory PID:  u = r + PID(r - y)                 (the reference fed forward, trimmed)
//   MEC:          u = r + C(yn - y),  yn = Pn(s) r   (pulled onto the nominal model's response)
//
// r is the wheel's reference speed, y the encoder's reading and u the drive command, all in
// metres/second at the rim. With no model error the MEC's plant output equals Pn(s) r exactly.
#pragma once

#include <array>
#include <cstdint>

#include "core/base/geometry.h"
#include "core/base/rng.h"
#include "core/config/twin_def.h"
#include "twin/omni.h"

namespace ddq {

// x' = (input - x) / T, exact for an input held over each period: x += (1 - e^(-dt/T))(in - x).
// T = 0 passes the input straight through.
class FirstOrderLag {
 public:
  FirstOrderLag(double time_constant, double dt);
  double Step(double input);
  double value() const { return x_; }
  void Reset(double x = 0) { x_ = x; }

 private:
  double alpha_;
  double x_ = 0;
};

struct WheelPlantParams {
  double gain = 1, time_constant = 0.2, extra_lag = 0, dead_zone = 0, coulomb_friction = 0;
  double encoder_quantum = 0, encoder_noise = 0;
  double max_command = 1e9;
};
// The nominal model: unit gain, the nominal time constant, and nothing else.
WheelPlantParams NominalPlant(const TwinDef& def);
// The plant of wheel `wheel` of the robot seeded `seed`: TwinDef's model error, its gain spread
// drawn from the seed.
WheelPlantParams ErrorPlant(const TwinDef& def, uint64_t seed, int wheel);

// drive u -> saturation -> dead zone -> gain -> Coulomb friction -> extra lag -> main lag -> y.
class WheelPlant {
 public:
  WheelPlant(const WheelPlantParams& p, double dt, uint64_t noise_seed);
  // One control period with drive command `u`; returns the true rim speed after it.
  double Step(double u);
  double speed() const { return main_.value(); }
  // The encoder's reading of the current speed: noise, then quantisation.
  double Measure();

 private:
  WheelPlantParams p_;
  FirstOrderLag extra_, main_;
  Rng noise_;
};

struct PidGains {
  double kp = 0, ki = 0, kd = 0;
};

// A discrete PID: backward-Euler integral clamped to |ki I| <= integral_limit, derivative on the
// error. The caller says when its output saturated, and the integral then does not grow further
// in that direction (anti-windup).
class Pid {
 public:
  Pid(PidGains gains, double dt, double integral_limit);
  double Step(double error);
  // After Step: the output was clipped with the same sign as `error`; undo this step's integral.
  void Saturated();
  void Reset();

 private:
  PidGains g_;
  double dt_, limit_;
  double integral_ = 0, last_integral_ = 0, last_error_ = 0;
  bool first_ = true;
};

enum class WheelControl { kFactoryPid, kMec };
const char* Name(WheelControl c);

class WheelController {
 public:
  WheelController(const TwinDef& def, WheelControl kind, double dt);
  // The drive command for this period from the reference and the encoder's reading.
  double Command(double reference, double measured);
  double nominal() const { return nominal_.value(); }  // yn (MEC only)

 private:
  WheelControl kind_;
  double max_command_;
  Pid pid_;
  FirstOrderLag nominal_;
};

// A robot's three wheels with their controllers: a body-frame reference twist in, the body twist
// the wheels actually produce out, one control period at a time.
class TwinDrive {
 public:
  // `plant_seed` draws the wheels' gain spread and their encoders' noise.
  TwinDrive(const TwinDef& def, WheelControl kind, uint64_t plant_seed);
  TwinDrive(const TwinDef& def, WheelControl kind, const std::array<WheelPlantParams, 3>& plants,
            uint64_t noise_seed);
  BodyTwist Step(const BodyTwist& reference);
  double dt() const { return dt_; }
  const WheelSpeeds& wheel_speeds() const { return speeds_; }

 private:
  double dt_;
  OmniKinematics kin_;
  std::array<WheelPlant, 3> plants_;
  std::array<WheelController, 3> controllers_;
  WheelSpeeds speeds_{};
};

// One robot of the twin: its drive and the heading that its wheels have turned it to. `ddq
// twin` and the open-loop comparison (twin_study.h) both move their robots with Step.
struct TwinRobot {
  TwinDrive drive;
  double heading = 0;  // radians; the body frame is the field's at 0
  // One control period for the body-frame `reference`: the world-frame velocity the wheels give
  // the robot over it, for the field's physics; the heading turns by what they give.
  Vec2 Step(const BodyTwist& reference);
};

}  // namespace ddq
