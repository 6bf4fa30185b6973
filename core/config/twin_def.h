// TwinDef: the digital twin's robots (twin/, docs/TWIN.md), YAML section `twin`: the
// omni-wheel geometry, the wheel plant's model error relative to the nominal model, the two wheel
// controllers (the factory PID and the MEC of paper §5.2) and the camera that reports poses.
#pragma once

#include "core/config/config.h"

namespace ddq {

struct TwinDef {
  // --- Geometry (paper §5.1, Fig. 21) ---
  double wheel_distance = 0.15;  // d: metres from the robot's centre to each wheel

  // --- The firmware loop (the Arduino 328 of Fig. 22) ---
  double control_hz = 100;         // wheel controller and plant updates per second
  double max_wheel_command = 0.6;  // |u| limit of a wheel's drive command, m/s equivalent

  // --- The nominal model Pn(s) = 1 / (nominal_time_constant s + 1) (paper eq. 5) ---
  double nominal_time_constant = 0.2;

  // --- The plant P(s): the nominal model plus model error ---
  double gain = 0.85;              // DC gain of drive -> speed (1 = nominal)
  double gain_spread = 0.08;       // each wheel's gain is gain * (1 + U(-spread, +spread))
  double time_constant = 0.25;     // seconds (nominal 0.2)
  double extra_lag = 0.03;         // seconds: a second, faster pole (motor electrics, PWM filter)
  double dead_zone = 0.015;        // m/s equivalent: |u| below this does not move the wheel
  double coulomb_friction = 0.01;  // m/s equivalent subtracted from the drive against motion
  double encoder_quantum = 0.002;  // m/s: the encoder's speed resolution at control_hz
  double encoder_noise = 0.002;    // m/s standard deviation added before quantisation

  // --- The factory PID on wheel speed (paper §5.4): u = r + PID(r - y) ---
  double pid_kp = 0.26, pid_ki = 0.02, pid_kd = 0.0;
  // --- The MEC's compensator C(s): u = r + C(yn - y), yn = Pn(s) r (paper §5.2) ---
  double mec_kp = 1.3, mec_ki = 5.5, mec_kd = 0.0;
  double integral_limit = 0.3;  // anti-windup: |integral term| at most this (m/s equivalent)

  // --- The ceiling camera and the robot's own watchdog (ddq twin) ---
  double pose_hz = 30;           // poses published per second
  double pose_latency = 0.03;    // seconds from capture to publication
  double pose_noise = 0.003;     // metres standard deviation on x and y
  double command_timeout = 0.5;  // seconds without cmd_vel before the robot stops
};

inline void VisitTwinDef(TwinDef& d, FieldVisitor& v) {
  v.Field("wheel_distance", d.wheel_distance, 0.01, 1.0,
          "metres from the robot's centre to each omni wheel (d in M, paper eq. 2)");
  v.Field("control_hz", d.control_hz, 10.0, 10000.0,
          "wheel control loop rate, Hz (the robot's firmware loop; 100 Hz resolves the 0.2 s "
          "nominal time constant with 20 steps)");
  v.Field("max_wheel_command", d.max_wheel_command, 0.01, 10.0,
          "metres/second equivalent: a wheel's drive command saturates here (twice the arena's "
          "0.3 m/s top speed, so a controller has headroom to correct)");
  v.Field("nominal_time_constant", d.nominal_time_constant, 0.001, 5.0,
          "seconds: the nominal model Pn(s) = 1/(T s + 1) on each wheel (paper: 0.2)");
  v.Field("gain", d.gain, 0.1, 3.0,
          "plant DC gain, drive -> speed (1 = nominal; 0.85: worn wheels and a sagging battery "
          "lose about 15% of speed)");
  v.Field("gain_spread", d.gain_spread, 0.0, 0.5,
          "each wheel's gain is gain x (1 + U(-spread, spread)), drawn per robot seed (unequal "
          "wheels make an uncompensated robot turn and curve)");
  v.Field("time_constant", d.time_constant, 0.001, 5.0,
          "seconds: the plant's main pole (0.25: a loaded robot is slower than the nominal 0.2)");
  v.Field("extra_lag", d.extra_lag, 0.0, 1.0,
          "seconds: a second pole the nominal model lacks (motor inductance, PWM filtering)");
  v.Field("dead_zone", d.dead_zone, 0.0, 0.5,
          "metres/second equivalent: drive commands smaller than this do not turn the wheel "
          "(PWM dead band, static friction)");
  v.Field("coulomb_friction", d.coulomb_friction, 0.0, 0.5,
          "metres/second equivalent: drive lost to friction against the wheel's motion");
  v.Field("encoder_quantum", d.encoder_quantum, 0.0, 0.1,
          "metres/second: speed resolution of the wheel encoder at control_hz (0 = exact)");
  v.Field("encoder_noise", d.encoder_noise, 0.0, 0.1,
          "metres/second: standard deviation of the encoder's speed reading");
  v.Field("pid_kp", d.pid_kp, 0.0, 100.0, "factory wheel PID: proportional gain (paper: 0.26)");
  v.Field("pid_ki", d.pid_ki, 0.0, 100.0, "factory wheel PID: integral gain, 1/s (paper: 0.02)");
  v.Field("pid_kd", d.pid_kd, 0.0, 10.0, "factory wheel PID: derivative gain, s (paper: 0)");
  v.Field("mec_kp", d.mec_kp, 0.0, 100.0, "MEC compensator C(s): proportional gain (paper: 1.3)");
  v.Field("mec_ki", d.mec_ki, 0.0, 100.0, "MEC compensator C(s): integral gain, 1/s (paper: 5.5)");
  v.Field("mec_kd", d.mec_kd, 0.0, 10.0, "MEC compensator C(s): derivative gain, s (paper: 0)");
  v.Field("integral_limit", d.integral_limit, 0.0, 10.0,
          "metres/second equivalent: anti-windup clamp on either controller's integral term");
  v.Field("pose_hz", d.pose_hz, 1.0, 1000.0, "ddq twin: poses published per robot per second");
  v.Field("pose_latency", d.pose_latency, 0.0, 1.0,
          "ddq twin: seconds from the camera's capture to the pose's publication");
  v.Field("pose_noise", d.pose_noise, 0.0, 0.1,
          "ddq twin: metres, standard deviation of the camera's x and y");
  v.Field("command_timeout", d.command_timeout, 0.01, 10.0,
          "ddq twin: seconds without a cmd_vel before a robot's firmware stops its wheels");
}

}  // namespace ddq
