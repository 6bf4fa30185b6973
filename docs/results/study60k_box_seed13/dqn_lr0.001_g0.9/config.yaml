run:
  seed: 13  # base seed; arena i's episode e uses MixSeed(seed, i, e)
  arenas: 8  # arenas stepped side by side in one process
  threads: 1  # worker threads for the arenas (results do not depend on it)
arena:
  field_width: 4  # metres (x) of the walled field (paper: 4 x 3)
  field_height: 3  # metres (y) of the walled field
  wall_thickness: 0.1  # metres; walls sit outside the field
  robot_diameter: 0.08  # metres; the paper's robot point is 0.08
  target_diameter: 0.06  # metres; drawn only (success uses reach_tolerance)
  reach_tolerance: 0.08  # metres; a target is held when a robot centre is within this distance
  box_small_length: 0.58  # metres
  box_small_width: 0.43  # metres
  box_medium_length: 0.85  # metres
  box_medium_width: 0.43  # metres
  box_big_length: 0.87  # metres
  box_big_width: 0.575  # metres
  grasp_standoff: 0.03  # metres between robot edge and box edge at a grasp point
  obstacle_length: 0.3  # metres, along the gate axis
  obstacle_width: 0.15  # metres
  obstacle_gap: 0.9  # metres of clear gap between the obstacles
  start_noise: 0.015  # metres; start = grasp point + uniform disc noise
  layout_clearance: 0.12  # metres kept free between any two static bodies and the walls
  min_box_distance: 1.2  # metres between box centres
  max_box_distance: 2.2  # metres between box centres; bounds the travel per episode
  box_size_jitter: 0  # each box side is its size class's times U(1 - jitter, 1 + jitter), per layout (0: the paper's three sizes exactly)
  family_gate: 1  # weight of the paper's gate: two obstacle_length x obstacle_width obstacles with obstacle_gap between them
  family_wall: 0  # weight of a wall across the field, between the two boxes, with one door
  family_blocks: 0  # weight of blocks_min..blocks_max scattered rectangular blocks
  family_none: 0  # weight of a field with no obstacles
  divider_thickness: 0.15  # metres; the wall family's wall
  door_width_min: 0.7  # metres; the wall family's door width is U(door_width_min, door_width_max)
  door_width_max: 1  # metres
  divider_end_gap: 0.05  # metres; each end of the wall stops U(0, this) short of the field wall (under the robot diameter, so the door is the only way through)
  divider_tilt_deg: 3e+01  # degrees; the wall is square to the line between the boxes, tilted by U(-this, this)
  door_offset: 0.6  # metres; the door's centre is U(-this, this) along the wall from where the line between the boxes crosses it
  blocks_min: 3  # blocks per layout, at least
  blocks_max: 4  # blocks per layout, at most
  block_length_min: 0.15  # metres; a block's long side
  block_length_max: 0.6  # metres
  block_width_min: 0.1  # metres; a block's short side
  block_width_max: 0.3  # metres
  actuation_gain_spread: 0  # each robot tracks its command times U(1 - spread, 1 + spread), per episode (the twin's worn wheels: gain 0.85, spread 0.08)
  actuation_dead_zone: 0  # metres/second; per episode and robot, a dead zone of U(0, this): commands slower than it do not move the robot (the twin: 0.015)
  command_latency: 0  # seconds; per episode and robot, a command takes effect U(0, this) late, rounded to substeps, at most one decision (the twin: 0.03 s camera latency plus the lag)
  position_noise: 0  # metres; standard deviation of the noise on every position a robot observes, per step (the twin's camera: 0.003)
  episode_steps: 35  # decisions per episode (paper: 35)
  decision_dt: 0.4  # seconds per decision
  substeps: 5  # Box2D steps per decision (enough that robots at top speed cannot pass through each other: checked on load)
  velocity_iterations: 8  # Box2D velocity iterations
  position_iterations: 3  # Box2D position iterations
  max_speed: 0.3  # metres/second clamp on the commanded velocity (the paper's robots top out near 0.3)
  acceleration: 0.3  # metres/second^2 of every non-zero action
  action_directions: 8  # non-zero actions, evenly spaced from +x; action 0 is zero acceleration
  action_magnitudes: 2  # rings of non-zero actions; ring k (1-based) accelerates at acceleration * k / rings
  damping: 0.5  # 1/second; v <- v (1 - damping dt) + a dt, then clamp, then low-pass
  lowpass_time_constant: 0.2  # seconds; first-order filter on the velocity command (0 = none)
  lidar_range: 1  # metres; rays report min(d, range)/range
  lidar: "analytic"  # analytic ray-rectangle lidar, or Box2D world ray casts (same values)
  position_scale: 2  # metres; positions and relative offsets in the observation are divided by this
  target_order: "assigned"  # G1-3 order: own least-cost target first (assigned) or fixed target order (index)
  distance_weight: 1  # reward per metre of distance to the assigned target (negated)
  agent_collision_penalty: 1  # per new robot-robot contact, charged to each robot in it
  object_collision_penalty: 1  # per new robot-box contact
  obstacle_collision_penalty: 1  # per new robot-obstacle contact (not in the paper)
  wall_collision_penalty: 0  # per new robot-wall contact (not in the paper)
  hold_bonus: 1  # learning-signal bonus per step a robot ends within reach_tolerance of its assigned target (not in the paper; episode rewards reported stay the paper's)
  penalty_scale: 3  # learning-signal multiplier on the collision penalties (not in the paper; episode rewards reported use the unscaled penalties)
  proximity_penalty: 3  # learning-signal penalty per step and other robot, times (1 - gap / proximity_margin) while the edge-to-edge gap is under proximity_margin (not in the paper)
  proximity_margin: 0.2  # metres of edge-to-edge gap between robots below which proximity_penalty applies
  box_proximity_penalty: 1  # learning-signal penalty per step and box, times (1 - gap / box_proximity_margin) while a robot's edge-to-edge gap to the box is under box_proximity_margin (not in the paper; 0 = off)
  box_proximity_margin: 0.02  # metres of edge-to-edge gap between a robot and a box below which box_proximity_penalty applies (keep it under grasp_standoff)
oracle:
  grid_cell: 0.03  # metres per cell of the oracle's planning grid
  clearance: 0.04  # metres between a robot's edge and static bodies
  lookahead: 0.25  # metres along the planned path to aim at
  braking: 0.2  # metres/second^2 assumed when slowing for a target (below acceleration: one decision of lag)
  approach_gain: 1  # fraction of the remaining distance to cover in one decision
  avoid_radius: 0.22  # metres; closer robots repel each other
learner:
  algorithm: "dqn"  # ddq (Deep Dyna-Q) or dqn (the baseline)
  q_hidden: 64  # neurons per hidden layer of the Q-network (paper: 64)
  q_layers: 2  # hidden layers of the Q-network, q_hidden neurons each (paper: 1; the default 2 reaches a better formation, docs/LEARNING.md)
  learning_rate: 0.001  # Adam step size of the Q-network (paper: 0.01)
  learning_rate_end: 0.0001  # Q-network step size at the end of its decay
  learning_rate_decay_episodes: 15000  # episodes over which the Q-network step size falls linearly to learning_rate_end (0 = constant learning_rate)
  discount: 0.9  # discount rate gamma (paper: 0.9)
  batch_size: 128  # transitions per Q update (128 is steadier than 64: docs/LEARNING.md)
  replay_capacity: 100000  # real transitions kept (each robot's step is one)
  learning_starts: 2000  # real transitions before the first update
  updates_per_step: 1  # direct Q updates per environment step
  target_update_interval: 250  # Q updates between target-network copies
  double_dqn: true  # choose a' with the online network, value it with the target
  huber_delta: 1  # TD error where the Huber loss turns linear
  grad_clip: 1e+01  # global gradient-norm clip (0 = off)
  epsilon_start: 1  # exploration rate at episode 0
  epsilon_end: 0.05  # exploration rate after the decay
  epsilon_decay_episodes: 4000  # episodes over which epsilon falls linearly
  planning_steps: 4  # K planning updates per environment step (0 = DQN)
  rollout_horizon: 1  # imagined steps per rollout from a real start state
  imagined_fraction: 0.5  # share of a planning batch that is imagined (the rest is real)
  batched_planning: false  # imagine the K planning batches of a step in one pass, with the policy before their updates (false: each after the previous update, as the paper's Fig. 7 reads)
  planning_thread: false  # update the world model and imagine the planning batches on a second thread while the direct Q updates run, with a copy of the Q-network from the start of the step
  model: "structured"  # world model: structured (own motion learned, lidar and targets recomputed) or full
  model_hidden: 64  # neurons per hidden layer of the model nets (paper: 16)
  model_layers: 2  # hidden layers of the model nets (paper: 1)
  model_learning_rate: 0.001  # Adam step size of the world model
  model_batch_size: 64  # transitions per world-model update
  model_updates_per_step: 1  # world-model updates per environment step
  model_warmup_updates: 500  # world-model updates before planning starts
  model_sample: false  # sample imagined next states from the Gaussian (else its mean)
  min_log_std: -6  # lower clamp of the transition log-deviation
  max_log_std: 1  # upper clamp of the transition log-deviation
train:
  episodes: 60000  # episode budget of the run (all arenas together)
  eval_interval: 5000  # episodes between evaluations (0 = at the end)
  eval_episodes: 100  # evaluation episodes on the validation seeds (the test seeds are for reports only)
  early_stop_evals: 0  # stop when this many evaluations in a row have not beaten the best one on the validation seeds (0 = train the whole budget)
  checkpoint_interval: 2000  # episodes between checkpoints (0 = at the end only)
  checkpoint_keep: 3  # newest checkpoints kept on disk
  checkpoint_replay: true  # store the replay buffer in checkpoints (needed for a bit-exact resume)
  moving_average: 500  # episodes in the reward moving average
  progress_seconds: 1e+01  # seconds between progress lines (0 = every episode batch)
  eval_suite: ""  # a generalisation suite (configs/suite.yaml): evaluate on its families' validation draws, eval_episodes shared evenly among them, instead of the training world's validation layouts; it then picks best.ddq and early stopping (empty = the training world)
dds:
  domain: 42  # DDS domain of the training topics (not ROS 2's 0)
  profile: "local"  # local: shared memory + loopback only; cluster: discovery server at discovery_server
  discovery_server: "127.0.0.1:11811"  # host:port of `fastdds discovery` (cluster); the host an IPv4 address or a name
  discovery_server_id: 0  # the discovery server's id (`fastdds discovery -i`)
  interfaces: "127.0.0.1"  # comma-separated allow-list for UDP, IPv4 addresses or host names (cluster; local uses 127.0.0.1)
  initial_peers: ""  # cluster: comma-separated IPv4 addresses or host names of the other hosts, discovered by unicast instead of through discovery_server ("" = use the discovery server)
  shared_memory: true  # also use the shared-memory transport
  shm_segment_kb: 4096  # KiB of each participant's shared-memory segment (Fast DDS's default: 512); it must hold the transition batches in flight, 2 x service.history_depth of them
  transitions_nack_ms: 5  # milliseconds an actor's writer waits before resending transition batches a reader asked for (shorter: more ingest; longer: less resend CPU when the learner is behind)
  security_dir: ""  # DDS Security: the directory `ddq pki init` wrote ("" = no security)
  security_role: ""  # DDS Security: this process's identity in security_dir (learner, actor, launcher, bridge, twin)
service:
  actors: 0  # actor processes `ddq train` starts (0 = one per core)
  batch_steps: 4  # decision steps of all an actor's arenas per transition batch
  epsilon: "linear"  # per-actor exploration: linear = the learner's schedule to the power 1+alpha*i/(N-1); apex = epsilon_base to that power
  epsilon_base: 0.4  # Ape-X base exploration rate (apex mode)
  epsilon_alpha: 1  # per-actor exponent spread alpha (Ape-X used 7 with 360 actors)
  weights_wait_seconds: 1e+01  # seconds an actor waits for its first weights before giving up
  samples_per_insert: 0  # Q samples per inserted transition (0 = the synchronous trainer's: updates_per_step * batch_size / (3 * run.arenas))
  insert_slack: 1024  # transitions inserts may run ahead of the samples-per-insert ratio
  max_policy_lag: 2000  # batches acted on weights older than this many updates are dropped
  publish_interval: 25  # learner Learn calls (1 direct + K planning Q updates each) between weight publications
  history_depth: 8  # transition batches buffered per writer and reader (flow control)
  checkpoint_seconds: 6e+01  # wall seconds between learner checkpoints (0 = only at exit)
  status_seconds: 0.25  # seconds between learner status samples
  learner_probe_seconds: 1  # a starting learner listens this long for another learner on its DDS domain and refuses to start if it hears one (0 = do not check)
  idle_exit_seconds: 0  # a learner that receives nothing for this long exits (0 = never)
  run_id: ""  # the run: a fresh learner takes it ("" = a new id), actors follow only its learner ("" = the first learner heard); letters, digits, . _ - (at most 64)
  learner_id: ""  # actors follow only this learner of the run (16 hex digits, as in <out>/run.json; "" = the first heard, then another after learner_failover_seconds of silence)
  learner_failover_seconds: 1e+01  # an actor follows another learner of its run only after its own has been silent this long (a restart)
  max_clock_ahead_seconds: 6e+02  # weights whose version is stamped further than this ahead of this host's clock are refused
  stall_seconds: 3e+02  # ddq train stops a run with an error when no episode, insert or update happens for this long, or no status arrives (0 = never)
  metrics_host: "127.0.0.1"  # where the learner and the actors serve Prometheus metrics: an address or host name of this host ("" = no metrics); each lists its address in the run's endpoints.json
  metrics_port: 0  # the learner's metrics port (0 = any free)
  actor_metrics_port: 0  # actor i serves metrics on this port + i * actor_metrics_port_stride (0 = any free port)
  actor_metrics_port_stride: 1  # ports between actor i's and actor i+1's (1 on a host with many actors; 0 where each actor has an address of its own, e.g. a Kubernetes pod)
twin:
  wheel_distance: 0.15  # metres from the robot's centre to each omni wheel (d in M, paper eq. 2)
  control_hz: 1e+02  # wheel control loop rate, Hz (the robot's firmware loop; 100 Hz resolves the 0.2 s nominal time constant with 20 steps)
  max_wheel_command: 0.6  # metres/second equivalent: a wheel's drive command saturates here (twice the arena's 0.3 m/s top speed, so a controller has headroom to correct)
  nominal_time_constant: 0.2  # seconds: the nominal model Pn(s) = 1/(T s + 1) on each wheel (paper: 0.2)
  gain: 0.85  # plant DC gain, drive -> speed (1 = nominal; 0.85: worn wheels and a sagging battery lose about 15% of speed)
  gain_spread: 0.08  # each wheel's gain is gain x (1 + U(-spread, spread)), drawn per robot seed (unequal wheels make an uncompensated robot turn and curve)
  time_constant: 0.25  # seconds: the plant's main pole (0.25: a loaded robot is slower than the nominal 0.2)
  extra_lag: 0.03  # seconds: a second pole the nominal model lacks (motor inductance, PWM filtering)
  dead_zone: 0.015  # metres/second equivalent: drive commands smaller than this do not turn the wheel (PWM dead band, static friction)
  coulomb_friction: 0.01  # metres/second equivalent: drive lost to friction against the wheel's motion
  encoder_quantum: 0.002  # metres/second: speed resolution of the wheel encoder at control_hz (0 = exact)
  encoder_noise: 0.002  # metres/second: standard deviation of the encoder's speed reading
  pid_kp: 0.26  # factory wheel PID: proportional gain (paper: 0.26)
  pid_ki: 0.02  # factory wheel PID: integral gain, 1/s (paper: 0.02)
  pid_kd: 0  # factory wheel PID: derivative gain, s (paper: 0)
  mec_kp: 1.3  # MEC compensator C(s): proportional gain (paper: 1.3)
  mec_ki: 5.5  # MEC compensator C(s): integral gain, 1/s (paper: 5.5)
  mec_kd: 0  # MEC compensator C(s): derivative gain, s (paper: 0)
  integral_limit: 0.3  # metres/second equivalent: anti-windup clamp on either controller's integral term
  pose_hz: 3e+01  # ddq twin: poses published per robot per second
  pose_latency: 0.03  # ddq twin: seconds from the camera's capture to the pose's publication
  pose_noise: 0.003  # ddq twin: metres, standard deviation of the camera's x and y
  command_timeout: 0.5  # ddq twin: seconds without a cmd_vel before a robot's firmware stops its wheels
bridge:
  command_hz: 2e+01  # Twist messages per robot per second (a multiple of 1/arena.decision_dt keeps decisions on ticks)
  interpolation: "hold"  # within a decision step: lowpass runs the arena's low-pass filter continuously (it reaches the arena's velocity at the step's end); hold sends that velocity at once
  pose_timeout: 0.5  # seconds: a robot whose newest pose (by arrival) is older stops, and so does its team
  max_speed: 0.35  # metres/second: the linear speed limit
  max_acceleration: 2.5  # metres/second^2: the limit on the change between published commands (stops are immediate)
  max_angular_speed: 0.5  # radians/second
  heading_gain: 1  # 1/second: angular.z = -gain x heading, so a robot that turned turns back (0: off)
  field_margin: 0.05  # metres: the geofence keeps a robot's edge this far inside the field
  body_margin: 0.005  # metres: the geofence keeps a robot's edge this far from a box or obstacle (below arena.grasp_standoff, or grasp points are out of reach)
  geofence_horizon: 0.2  # seconds: the geofence slows a robot that would cross its margin within this time
  status_hz: 2  # rt/bridge/status messages per second
  policy_poll_seconds: 5  # seconds between checks of a model server's latest/best for a new policy (0: never)
  max_decisions: 0  # decisions per layout after which a team stops (0: no limit; ddq fleet: an episode)
