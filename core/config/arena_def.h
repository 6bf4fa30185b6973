// ArenaDef: every number of the formation-change arena (DESIGN §4), with the paper's setup as
// the defaults. YAML section `arena`; see DescribeArenaDef / `ddq config --doc`.
#pragma once

#include <string>

#include "core/config/config.h"

namespace ddq {

constexpr int kNumRobots = 3;
constexpr int kNumTargets = 3;
constexpr int kNumBoxes = 2;
constexpr int kNumObstacles = 2;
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
  double field_width = 4.0;       // metres (x); the paper's area is 4 m x 3 m
  double field_height = 3.0;      // metres (y)
  double wall_thickness = 0.1;    // metres; walls sit outside the field
  double robot_diameter = 0.08;   // metres; the paper's "robot point" of 80 mm
  double target_diameter = 0.06;  // metres; drawn only, success uses reach_tolerance
  double reach_tolerance = 0.08;  // metres; a target is held when a robot centre is this close
  // Transport boxes (length x width, metres): small, medium, big (paper §2).
  double box_small_length = 0.58, box_small_width = 0.43;
  double box_medium_length = 0.85, box_medium_width = 0.43;
  double box_big_length = 0.87, box_big_width = 0.575;
  double grasp_standoff = 0.03;    // metres between robot edge and box edge at a grasp point
  double obstacle_length = 0.30;   // metres, along the gate axis
  double obstacle_width = 0.15;    // metres
  double obstacle_gap = 0.90;      // metres of clear gap between the two obstacles (paper §2)
  double start_noise = 0.015;      // metres; uniform in a disc around each start grasp point
  double layout_clearance = 0.12;  // metres kept free between static bodies and walls
  double min_box_distance = 1.2;   // metres between box centres
  double max_box_distance = 2.2;   // metres between box centres; bounds the travel per episode

  // --- dynamics (paper §3.1, §5.1) ---
  int episode_steps = 35;              // decisions per episode (paper §4.2)
  double decision_dt = 0.4;            // seconds per decision
  int substeps = 5;                    // Box2D steps per decision; see tunnelling check
  int velocity_iterations = 8;         // Box2D solver
  int position_iterations = 3;         // Box2D solver
  double max_speed = 0.3;              // metres per second; the paper's robots top out near 0.3
  double acceleration = 0.3;           // metres per second^2 of every non-zero action
  int action_directions = 8;           // non-zero actions, evenly spaced; action 0 is zero accel
  int action_magnitudes = 2;           // rings of non-zero actions, at acceleration * k / rings
  double damping = 0.5;                // 1/second; v <- v (1 - damping dt) + a dt before the clamp
  double lowpass_time_constant = 0.2;  // seconds; first-order filter on the command (paper Pn)

  // --- sensing and observation (paper Fig. 8-10) ---
  double lidar_range = 1.0;                    // metres; rays report min(distance, range) / range
  LidarMethod lidar = LidarMethod::kAnalytic;  // exact ray-rectangle, or Box2D ray casts
  double position_scale = 2.0;                 // metres; positions and offsets are divided by this
  // Order of G1-3: kAssigned puts the robot's own target under the least-cost assignment
  // first (then the other two in index order); kIndex keeps the targets' fixed order.
  TargetOrder target_order = TargetOrder::kAssigned;

  // --- reward (paper §3.1) ---
  double distance_weight = 1.0;             // reward per metre to the assigned target (negated)
  double agent_collision_penalty = 1.0;     // per new robot-robot contact, to each robot in it
  double object_collision_penalty = 1.0;    // per new robot-box contact
  double obstacle_collision_penalty = 1.0;  // per new robot-obstacle contact (not in the paper)
  double wall_collision_penalty = 0.0;      // per new robot-wall contact (not in the paper)
  // Learning signal only (not in the paper): added to a robot's reward for every step it ends
  // within reach_tolerance of its assigned target. Episode totals (EpisodeStats) stay the
  // paper's reward, so curves remain comparable with Fig. 13.
  double hold_bonus = 1.0;
  // Learning signal only (not in the paper): the collision penalties are multiplied by this in
  // the reward the learner sees; episode totals keep the paper's unscaled penalties.
  double penalty_scale = 3.0;
  // Learning signal only (not in the paper): a robot not holding its target loses
  // proximity_penalty * (1 - gap / proximity_margin) per step for each other robot whose
  // edge-to-edge gap is under proximity_margin metres. Unlike a contact, which is a single event,
  // this ramp tells the learner it is getting close before it touches.
  double proximity_penalty = 3.0;
  double proximity_margin = 0.20;
  // Learning signal only (not in the paper): the same ramp against the two boxes. A robot loses
  // box_proximity_penalty * (1 - gap / box_proximity_margin) per step for each box whose
  // edge-to-edge gap to it is under box_proximity_margin metres (0 = off). Keep the margin under
  // grasp_standoff, so that a robot standing on its target costs nothing. The default 1 cuts the
  // learned policy's robot-box contacts by a third (docs/LEARNING.md, "A proximity ramp").
  double box_proximity_penalty = 1.0;
  double box_proximity_margin = 0.02;

  int NumActions() const { return 1 + action_directions * action_magnitudes; }
  double SubstepDt() const { return decision_dt / substeps; }
};

ArenaDef DefaultArenaDef();
void VisitArenaDef(ArenaDef& def, FieldVisitor& v);
// Cross-field checks (e.g. the no-tunnelling bound); throws ConfigError naming the key.
void ValidateArenaDef(const ArenaDef& def);

}  // namespace ddq
