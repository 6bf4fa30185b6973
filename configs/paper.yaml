# The paper's setup (Deep Dyna-Q for formation change in cooperative transportation).
# Every key and its meaning: `build/bin/ddq config --doc`. Values not given here keep their
# documented defaults, which are the paper's where the paper gives a number.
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
  agent_collision_penalty: 1.0   # §3.1
  object_collision_penalty: 1.0  # §3.1
  # Not in the paper, left at their defaults here (docs/LEARNING.md measures them): the
  # learner's signal adds hold_bonus (1) per step a robot is within reach of its target,
  # scales the penalties by penalty_scale (3), and charges proximity_penalty (3, ramped over a
  # proximity_margin of 0.2 m) to a robot closing on another, and box_proximity_penalty (1,
  # ramped over a box_proximity_margin of 0.02 m) to a robot closing on a box. Reported rewards
  # stay the paper's. Set hold_bonus: 0, penalty_scale: 1, proximity_penalty: 0 and
  # box_proximity_penalty: 0 for the paper's signal.
learner:
  discount: 0.9           # §4.3: the best discount rate
  # q_layers: 1           # Fig. 8: the paper's 30 -> 64 -> |A|; the default adds a second
                          # hidden layer of 64, which reaches a better formation (docs/LEARNING.md)
  # learning_rate_decay_episodes: 0  # the default 15000 decays the Q step size 0.001 -> 0.0001
                                     # (not in the paper; it steadies late evaluations)
  # imagined_fraction: 1  # the paper plans on imagined batches only; the default 0.5 (half
                          # real) reaches the same formation for a third less compute
