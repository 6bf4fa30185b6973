# The paper's own setup, with every departure this project makes from it turned off
# (docs/RESULTS.md, "The paper's setup as written"). configs/paper.yaml is the project's default
# (the paper's arena with the learning choices measured in docs/LEARNING.md); this file is what
# the paper describes, and nothing more:
#   ddq study --config configs/paper_exact.yaml --out runs/paper_exact --episodes 60000 \
#       --set train.eval_interval=5000
# Every key and its meaning: `build/bin/ddq config --doc`.
#
# Where the paper leaves a choice open, this file keeps what the project uses and says so:
#   - the optimiser: Adam, at the paper's learning rates (the paper names no optimiser);
#   - the action set: 17 discrete accelerations (zero, and 8 directions x 2 magnitudes), since a
#     Q-network needs a finite action set (the paper's Fig. 8 shows a 2-neuron acceleration
#     output, which a DQN cannot take as it stands);
#   - the world model's form: structured (it predicts the robot's own motion and the other
#     robots' offsets, 8 values, and recomputes the lidar and target offsets), the closer of
#     the two forms to the paper's "five states" output; `learner.model: full` predicts all 30;
#   - the DQN machinery: replay 100,000, a target network copied every 250 updates, double DQN,
#     the Huber loss and a gradient-norm clip of 10; epsilon 1 -> 0.05 over 4,000 episodes;
#     K = 4 planning updates per step; 2,000 transitions before learning starts;
#   - the batch: 64 transitions a Q update, the project's value before docs/LEARNING.md tuned
#     it to 128.
run:
  seed: 1
arena:
  field_width: 4.0        # §2: 4 m x 3 m area
  field_height: 3.0
  robot_diameter: 0.08    # §2: robot point 80 mm
  target_diameter: 0.06   # §2: target point 60 mm
  box_small_length: 0.58  # §2: 580 x 430 mm
  box_small_width: 0.43
  box_medium_length: 0.85 # §2: 850 x 430 mm
  box_medium_width: 0.43
  box_big_length: 0.87    # §2: 870 x 575 mm
  box_big_width: 0.575
  obstacle_gap: 0.90      # §2: 900 mm between the static obstacles
  episode_steps: 35       # §4.2: 35 steps per episode
  lowpass_time_constant: 0.2  # §5.2: nominal model 1/(0.2 s + 1)
  # §3.1, the paper's reward and nothing else: minus the distance, -1 per robot-robot contact,
  # -1 per robot-box contact.
  agent_collision_penalty: 1.0
  object_collision_penalty: 1.0
  obstacle_collision_penalty: 0.0  # not in the paper
  wall_collision_penalty: 0.0      # not in the paper
  hold_bonus: 0.0                  # not in the paper
  penalty_scale: 1.0               # not in the paper
  proximity_penalty: 0.0           # not in the paper
  box_proximity_penalty: 0.0       # not in the paper
learner:
  q_layers: 1                      # Fig. 8: 30 -> 64 -> |A|
  q_hidden: 64
  learning_rate: 0.01              # §4.3: the paper's best rate (Table 2 runs all four)
  learning_rate_decay_episodes: 0  # no step-size decay
  discount: 0.9                    # §4.2: the best discount rate (Table 1 runs all three)
  imagined_fraction: 1.0           # planning batches are all imagined (paper Fig. 7)
  model_layers: 1                  # §3.2: transition and reward nets with one hidden layer
  model_hidden: 16                 #       of 16 neurons
  batch_size: 64                   # not given in the paper (see above)
