#include "core/config/arena_def.h"

#include <cmath>
#include <sstream>

namespace ddq {

const char* Name(LidarMethod m) { return m == LidarMethod::kBox2d ? "box2d" : "analytic"; }
const char* Name(TargetOrder o) { return o == TargetOrder::kIndex ? "index" : "assigned"; }

ArenaDef DefaultArenaDef() { return ArenaDef{}; }

void VisitArenaDef(ArenaDef& d, FieldVisitor& v) {
  v.Field("field_width", d.field_width, 1.0, 50.0, "metres (x) of the walled field");
  v.Field("field_height", d.field_height, 1.0, 50.0, "metres (y) of the walled field");
  v.Field("wall_thickness", d.wall_thickness, 0.01, 1.0, "metres; walls sit outside the field");
  v.Field("robot_diameter", d.robot_diameter, 0.01, 0.5, "metres; the paper's robot point is 0.08");
  v.Field("target_diameter", d.target_diameter, 0.0, 0.5, "metres; drawn only");
  v.Field("reach_tolerance", d.reach_tolerance, 0.005, 0.5,
          "metres; a target is held when a robot centre is within this distance");
  v.Field("box_small_length", d.box_small_length, 0.05, 5.0, "metres");
  v.Field("box_small_width", d.box_small_width, 0.05, 5.0, "metres");
  v.Field("box_medium_length", d.box_medium_length, 0.05, 5.0, "metres");
  v.Field("box_medium_width", d.box_medium_width, 0.05, 5.0, "metres");
  v.Field("box_big_length", d.box_big_length, 0.05, 5.0, "metres");
  v.Field("box_big_width", d.box_big_width, 0.05, 5.0, "metres");
  v.Field("grasp_standoff", d.grasp_standoff, 0.0, 0.5,
          "metres between robot edge and box edge at a grasp point");
  v.Field("obstacle_length", d.obstacle_length, 0.01, 5.0, "metres, along the gate axis");
  v.Field("obstacle_width", d.obstacle_width, 0.01, 5.0, "metres");
  v.Field("obstacle_gap", d.obstacle_gap, 0.1, 5.0, "metres of clear gap between the obstacles");
  v.Field("start_noise", d.start_noise, 0.0, 0.5,
          "metres; start = grasp point + uniform disc noise");
  v.Field("layout_clearance", d.layout_clearance, 0.0, 2.0,
          "metres kept free between any two static bodies and the walls");
  v.Field("min_box_distance", d.min_box_distance, 0.0, 50.0, "metres between box centres");
  v.Field("max_box_distance", d.max_box_distance, 0.1, 50.0, "metres between box centres");
  v.Field("episode_steps", d.episode_steps, 1, 100000, "decisions per episode (paper: 35)");
  v.Field("decision_dt", d.decision_dt, 0.01, 5.0, "seconds per decision");
  v.Field("substeps", d.substeps, 1, 100, "Box2D steps per decision");
  v.Field("velocity_iterations", d.velocity_iterations, 1, 100, "Box2D velocity iterations");
  v.Field("position_iterations", d.position_iterations, 1, 100, "Box2D position iterations");
  v.Field("max_speed", d.max_speed, 0.01, 10.0, "metres/second clamp on the commanded velocity");
  v.Field("acceleration", d.acceleration, 0.01, 50.0, "metres/second^2 of every non-zero action");
  v.Field("action_directions", d.action_directions, 1, 64,
          "non-zero actions, evenly spaced from +x; action 0 is zero acceleration");
  v.Field("action_magnitudes", d.action_magnitudes, 1, 8,
          "rings of non-zero actions; ring k (1-based) accelerates at acceleration * k / rings");
  v.Field("damping", d.damping, 0.0, 100.0,
          "1/second; v <- v (1 - damping dt) + a dt, then clamp, then low-pass");
  v.Field("lowpass_time_constant", d.lowpass_time_constant, 0.0, 10.0,
          "seconds; first-order filter on the velocity command (0 = none)");
  v.Field("lidar_range", d.lidar_range, 0.05, 50.0, "metres; rays report min(d, range)/range");
  v.Enum("lidar", d.lidar, {{"analytic", LidarMethod::kAnalytic}, {"box2d", LidarMethod::kBox2d}},
         "analytic ray-rectangle lidar, or Box2D world ray casts (same values)");
  v.Field("position_scale", d.position_scale, 0.01, 100.0,
          "metres; positions and relative offsets in the observation are divided by this");
  v.Enum("target_order", d.target_order,
         {{"assigned", TargetOrder::kAssigned}, {"index", TargetOrder::kIndex}},
         "G1-3 order: own least-cost target first (assigned) or fixed target order (index)");
  v.Field("distance_weight", d.distance_weight, 0.0, 100.0,
          "reward per metre of distance to the assigned target (negated)");
  v.Field("agent_collision_penalty", d.agent_collision_penalty, 0.0, 100.0,
          "per new robot-robot contact, charged to each robot in it");
  v.Field("object_collision_penalty", d.object_collision_penalty, 0.0, 100.0,
          "per new robot-box contact");
  v.Field("obstacle_collision_penalty", d.obstacle_collision_penalty, 0.0, 100.0,
          "per new robot-obstacle contact (not in the paper)");
  v.Field("wall_collision_penalty", d.wall_collision_penalty, 0.0, 100.0,
          "per new robot-wall contact (not in the paper)");
  v.Field("hold_bonus", d.hold_bonus, 0.0, 100.0,
          "learning-signal bonus per step a robot ends within reach_tolerance of its assigned "
          "target (not in the paper; episode rewards reported stay the paper's)");
  v.Field("penalty_scale", d.penalty_scale, 0.0, 100.0,
          "learning-signal multiplier on the collision penalties (not in the paper; episode "
          "rewards reported use the unscaled penalties)");
  v.Field("proximity_penalty", d.proximity_penalty, 0.0, 100.0,
          "learning-signal penalty per step and other robot, times (1 - gap / proximity_margin) "
          "while the edge-to-edge gap is under proximity_margin (not in the paper)");
  v.Field("proximity_margin", d.proximity_margin, 0.001, 1.0,
          "metres of edge-to-edge gap between robots below which proximity_penalty applies");
  v.Field("box_proximity_penalty", d.box_proximity_penalty, 0.0, 100.0,
          "learning-signal penalty per step and box, times (1 - gap / box_proximity_margin) while "
          "a robot's edge-to-edge gap to the box is under box_proximity_margin (not in the paper; "
          "0 = off)");
  v.Field("box_proximity_margin", d.box_proximity_margin, 0.001, 1.0,
          "metres of edge-to-edge gap between a robot and a box below which box_proximity_penalty "
          "applies (keep it under grasp_standoff)");
}

void ValidateArenaDef(const ArenaDef& d) {
  auto fail = [](const std::string& msg) { throw ConfigError(msg); };
  if (d.min_box_distance > d.max_box_distance)
    fail("config key 'arena.min_box_distance' must not exceed 'arena.max_box_distance'");
  // Two robots closing at top speed move 2 * max_speed * dt per substep. Box2D sees the
  // overlap only if that is below the sum of their radii's span (2 diameters); keep it below
  // one diameter so every approach has at least two overlapping samples.
  const double closing = 2.0 * d.max_speed * d.SubstepDt();
  if (closing >= d.robot_diameter) {
    std::ostringstream os;
    os << "config key 'arena.substeps': " << d.substeps << " substeps let two robots at "
       << "arena.max_speed close " << closing << " m per substep, which is not below "
       << "arena.robot_diameter (" << d.robot_diameter << " m); they could tunnel. Use at least "
       << static_cast<int>(std::floor(2.0 * d.max_speed * d.decision_dt / d.robot_diameter)) + 1
       << " substeps";
    fail(os.str());
  }
  const double longest = std::max({d.box_small_length, d.box_medium_length, d.box_big_length});
  if (longest + 2 * d.layout_clearance >= std::min(d.field_width, d.field_height))
    fail(
        "config key 'arena.field_width'/'arena.field_height': the field is too small for the "
        "boxes at 'arena.layout_clearance'");
}

}  // namespace ddq
