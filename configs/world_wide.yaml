# The paper's wider world (§6: "various random layouts, positions, and obstacle sizes") with
# imperfect robots: what a policy for a lab it has never seen trains on (docs/LEARNING.md, "The
# world as a distribution"). The paper's own setup, and the study's, is configs/paper.yaml.
run:
  seed: 1
arena:
  # Obstacle families, in proportion: the paper's gate, a wall with one door, scattered blocks,
  # an empty field.
  family_gate: 1
  family_wall: 1
  family_blocks: 1
  family_none: 0.25
  door_width_min: 0.6
  door_width_max: 1.1
  blocks_min: 1
  blocks_max: 4
  block_length_min: 0.15
  block_length_max: 1.0
  block_width_min: 0.1
  block_width_max: 0.35
  # Boxes: each side within 15% of its size class; centres 0.9-3.4 m apart.
  box_size_jitter: 0.15
  min_box_distance: 0.9
  max_box_distance: 3.4
  # Robots that do not do exactly what they are told (the twin's model errors, twin/).
  actuation_gain_spread: 0.15   # the twin: gain 0.85, wheel spread 0.08
  actuation_dead_zone: 0.015    # the twin: 0.015 m/s
  command_latency: 0.08         # the twin: 0.03 s camera latency, plus its lag; one substep
  position_noise: 0.003         # the twin's camera: 3 mm
learner:
  # Two hidden layers of 128, not the paper world's 64: on the suite's validation draws it lifts
  # the suite (overall 87% -> 91%, walls with a door 70% -> 81%) for 0.46x the Learn
  # calls per second (docs/LEARNING.md, "The wider world").
  q_hidden: 128
