// ArenaDef: every number of the formation-change arena (docs/ARENA.md), with the paper's setup as
// the defaults. YAML section `arena`. Each field's unit, range and meaning are written once, in
// VisitArenaDef below; `ddq config --doc` prints them.
#pragma once

#include <string>

#include "core/config/config.h"

namespace ddq {

constexpr int kNumRobots = 3;
constexpr int kNumTargets = 3;
constexpr int kNumBoxes = 2;
// Room for static obstacles in one layout: 0 up to this many (a wall with a door is two, the
// scattered-blocks family up to blocks_max). Absent ones are zero-size rectangles everywhere a
// layout travels (StaticRectSet, the transitions' rects, the replay buffer).
constexpr int kMaxObstacles = 6;
constexpr int kNumLidarRays = 16;
// P(2) V(2) G1-3(6) R1-2(4) L1-16(16), paper §3.2 / Fig. 8.
constexpr int kObsDim = 2 + 2 + 2 * kNumTargets + 2 * (kNumRobots - 1) + kNumLidarRays;
static_assert(kObsDim == 30);

enum class LidarMethod { kAnalytic, kBox2d };
enum class TargetOrder { kAssigned, kIndex };
const char* Name(LidarMethod m);
const char* Name(TargetOrder o);

struct ArenaDef {
  // --- field and bodies (paper §2) ---
  double field_width = 4.0;
  double field_height = 3.0;
  double wall_thickness = 0.1;
  double robot_diameter = 0.08;
  double target_diameter = 0.06;
  double reach_tolerance = 0.08;
  double box_small_length = 0.58, box_small_width = 0.43;
  double box_medium_length = 0.85, box_medium_width = 0.43;
  double box_big_length = 0.87, box_big_width = 0.575;
  double grasp_standoff = 0.03;
  double obstacle_length = 0.30;
  double obstacle_width = 0.15;
  double obstacle_gap = 0.90;
  double start_noise = 0.015;
  double layout_clearance = 0.12;
  double min_box_distance = 1.2;
  double max_box_distance = 2.2;
  double box_size_jitter = 0.0;

  // --- the world distribution (paper §6: "various random layouts, positions, and obstacle
  // sizes"): relative weights of the obstacle families, and each family's ranges ---
  double family_gate = 1.0;
  double family_wall = 0.0;
  double family_blocks = 0.0;
  double family_none = 0.0;
  double divider_thickness = 0.15;
  double door_width_min = 0.7, door_width_max = 1.0;
  double divider_end_gap = 0.05;
  double divider_tilt_deg = 30.0;
  double door_offset = 0.6;
  int blocks_min = 3, blocks_max = 4;
  double block_length_min = 0.15, block_length_max = 0.6;
  double block_width_min = 0.1, block_width_max = 0.3;

  // --- dynamics randomisation (sim-to-real), drawn per episode; all 0 = the paper's robots ---
  double actuation_gain_spread = 0.0;
  double actuation_dead_zone = 0.0;
  double command_latency = 0.0;
  double position_noise = 0.0;

  // --- dynamics (paper §3.1, §5.1) ---
  int episode_steps = 35;
  double decision_dt = 0.4;
  int substeps = 5;
  int velocity_iterations = 8;
  int position_iterations = 3;
  double max_speed = 0.3;
  double acceleration = 0.3;
  int action_directions = 8;
  int action_magnitudes = 2;
  double damping = 0.5;
  double lowpass_time_constant = 0.2;

  // --- sensing and observation (paper Fig. 8-10) ---
  double lidar_range = 1.0;
  LidarMethod lidar = LidarMethod::kAnalytic;
  double position_scale = 2.0;
  TargetOrder target_order = TargetOrder::kAssigned;

  // --- reward (paper §3.1) ---
  double distance_weight = 1.0;
  double agent_collision_penalty = 1.0;
  double object_collision_penalty = 1.0;
  double obstacle_collision_penalty = 1.0;
  double wall_collision_penalty = 0.0;
  double hold_bonus = 1.0;
  double penalty_scale = 3.0;
  double proximity_penalty = 3.0;
  double proximity_margin = 0.20;
  double box_proximity_penalty = 1.0;
  double box_proximity_margin = 0.02;

  int NumActions() const { return 1 + action_directions * action_magnitudes; }
  double SubstepDt() const { return decision_dt / substeps; }
};

// The fields' units, ranges and meanings, written once: YAML keys, --set, range checks, the
// resolved-config dump and `ddq config --doc` all come from here.
inline void VisitArenaDef(ArenaDef& d, FieldVisitor& v) {
  v.Field("field_width", d.field_width, 1.0, 50.0, "metres (x) of the walled field (paper: 4 x 3)");
  v.Field("field_height", d.field_height, 1.0, 50.0, "metres (y) of the walled field");
  v.Field("wall_thickness", d.wall_thickness, 0.01, 1.0, "metres; walls sit outside the field");
  v.Field("robot_diameter", d.robot_diameter, 0.01, 0.5, "metres; the paper's robot point is 0.08");
  v.Field("target_diameter", d.target_diameter, 0.0, 0.5,
          "metres; drawn only (success uses reach_tolerance)");
  v.Field("reach_tolerance", d.reach_tolerance, 0.005, 0.5,
          "metres; a target is held when a robot centre is within this distance");
  // Transport boxes (length x width, metres): small, medium, big (paper §2).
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
  v.Field("max_box_distance", d.max_box_distance, 0.1, 50.0,
          "metres between box centres; bounds the travel per episode");
  v.Field("box_size_jitter", d.box_size_jitter, 0.0, 0.5,
          "each box side is its size class's times U(1 - jitter, 1 + jitter), per layout (0: the "
          "paper's three sizes exactly)");
  // The obstacle families. Each layout draws one family in proportion to these weights; with
  // only family_gate > 0 (the default) no family is drawn, so the paper's world and its seeds
  // are what they were before the families existed.
  v.Field("family_gate", d.family_gate, 0.0, 1000.0,
          "weight of the paper's gate: two obstacle_length x obstacle_width obstacles with "
          "obstacle_gap between them");
  v.Field("family_wall", d.family_wall, 0.0, 1000.0,
          "weight of a wall across the field, between the two boxes, with one door");
  v.Field("family_blocks", d.family_blocks, 0.0, 1000.0,
          "weight of blocks_min..blocks_max scattered rectangular blocks");
  v.Field("family_none", d.family_none, 0.0, 1000.0, "weight of a field with no obstacles");
  v.Field("divider_thickness", d.divider_thickness, 0.02, 1.0, "metres; the wall family's wall");
  v.Field("door_width_min", d.door_width_min, 0.1, 5.0,
          "metres; the wall family's door width is U(door_width_min, door_width_max)");
  v.Field("door_width_max", d.door_width_max, 0.1, 5.0, "metres");
  v.Field("divider_end_gap", d.divider_end_gap, 0.0, 1.0,
          "metres; each end of the wall stops U(0, this) short of the field wall (under the "
          "robot diameter, so the door is the only way through)");
  v.Field("divider_tilt_deg", d.divider_tilt_deg, 0.0, 90.0,
          "degrees; the wall is square to the line between the boxes, tilted by U(-this, this)");
  v.Field("door_offset", d.door_offset, 0.0, 5.0,
          "metres; the door's centre is U(-this, this) along the wall from where the line between "
          "the boxes crosses it");
  v.Field("blocks_min", d.blocks_min, 0, kMaxObstacles, "blocks per layout, at least");
  v.Field("blocks_max", d.blocks_max, 0, kMaxObstacles, "blocks per layout, at most");
  v.Field("block_length_min", d.block_length_min, 0.02, 5.0, "metres; a block's long side");
  v.Field("block_length_max", d.block_length_max, 0.02, 5.0, "metres");
  v.Field("block_width_min", d.block_width_min, 0.02, 5.0, "metres; a block's short side");
  v.Field("block_width_max", d.block_width_max, 0.02, 5.0, "metres");
  // Dynamics randomisation: what a real robot does wrong, drawn per episode from the episode's
  // seed on a stream of its own (docs/LEARNING.md, "Dynamics randomisation"). Every default is
  // 0, and then nothing is drawn: the study's runs are the paper's perfect robots.
  v.Field("actuation_gain_spread", d.actuation_gain_spread, 0.0, 0.5,
          "each robot tracks its command times U(1 - spread, 1 + spread), per episode (the "
          "twin's worn wheels: gain 0.85, spread 0.08)");
  v.Field("actuation_dead_zone", d.actuation_dead_zone, 0.0, 0.2,
          "metres/second; per episode and robot, a dead zone of U(0, this): commands slower "
          "than it do not move the robot (the twin: 0.015)");
  v.Field("command_latency", d.command_latency, 0.0, 5.0,
          "seconds; per episode and robot, a command takes effect U(0, this) late, rounded "
          "to substeps, at most one decision (the twin: 0.03 s camera latency plus the lag)");
  v.Field("position_noise", d.position_noise, 0.0, 0.2,
          "metres; standard deviation of the noise on every position a robot observes, per "
          "step (the twin's camera: 0.003)");
  v.Field("episode_steps", d.episode_steps, 1, 100000, "decisions per episode (paper: 35)");
  v.Field("decision_dt", d.decision_dt, 0.01, 5.0, "seconds per decision");
  v.Field("substeps", d.substeps, 1, 100,
          "Box2D steps per decision (enough that robots at top speed cannot pass through each "
          "other: checked on load)");
  v.Field("velocity_iterations", d.velocity_iterations, 1, 100, "Box2D velocity iterations");
  v.Field("position_iterations", d.position_iterations, 1, 100, "Box2D position iterations");
  v.Field("max_speed", d.max_speed, 0.01, 10.0,
          "metres/second clamp on the commanded velocity (the paper's robots top out near 0.3)");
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
  // The learning-signal terms below are not in the paper. Episode totals (EpisodeStats) stay
  // the paper's reward, so curves remain comparable with Fig. 13.
  v.Field("hold_bonus", d.hold_bonus, 0.0, 100.0,
          "learning-signal bonus per step a robot ends within reach_tolerance of its assigned "
          "target (not in the paper; episode rewards reported stay the paper's)");
  v.Field("penalty_scale", d.penalty_scale, 0.0, 100.0,
          "learning-signal multiplier on the collision penalties (not in the paper; episode "
          "rewards reported use the unscaled penalties)");
  // Unlike a contact, which is a single event, the proximity ramp tells the learner it is
  // getting close before it touches. A robot holding its target is exempt.
  v.Field("proximity_penalty", d.proximity_penalty, 0.0, 100.0,
          "learning-signal penalty per step and other robot, times (1 - gap / proximity_margin) "
          "while the edge-to-edge gap is under proximity_margin (not in the paper)");
  v.Field("proximity_margin", d.proximity_margin, 0.001, 1.0,
          "metres of edge-to-edge gap between robots below which proximity_penalty applies");
  // The same ramp against the boxes. The default 1 cuts the learned policy's robot-box contacts
  // by a third (docs/LEARNING.md, "A proximity ramp"); a margin under grasp_standoff keeps a
  // robot standing on its target free of it.
  v.Field("box_proximity_penalty", d.box_proximity_penalty, 0.0, 100.0,
          "learning-signal penalty per step and box, times (1 - gap / box_proximity_margin) while "
          "a robot's edge-to-edge gap to the box is under box_proximity_margin (not in the paper; "
          "0 = off)");
  v.Field("box_proximity_margin", d.box_proximity_margin, 0.001, 1.0,
          "metres of edge-to-edge gap between a robot and a box below which box_proximity_penalty "
          "applies (keep it under grasp_standoff)");
}

ArenaDef DefaultArenaDef();
// Cross-field checks (e.g. the no-tunnelling bound); throws ConfigError naming the key.
void ValidateArenaDef(const ArenaDef& def);

}  // namespace ddq
