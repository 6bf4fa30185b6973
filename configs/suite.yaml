# The generalisation suite (docs/LEARNING.md, "The generalisation suite"): the worlds a lab has,
# each a family of layouts on seeds of its own. `ddq eval --snapshot S --suite configs/suite.yaml`
# reports every family with the oracle beside it, on the test split; choose anything with
# `--split validation`, never on the test draws. Every family starts from the paper's world
# (arena keys as in configs/paper.yaml) and changes only the keys it names.
episodes: 100
families:
  # The paper's scene: two 0.30 x 0.15 m obstacles with a 0.90 m gate, boxes 1.2-2.2 m apart.
  paper_gate: {}
  # A wall across the field between the boxes, with one door of 0.7-1.0 m.
  wall_door:
    arena: {family_gate: 0, family_wall: 1, door_width_min: 0.7, door_width_max: 1.0}
  # Three or four blocks of 0.15-0.6 x 0.1-0.3 m anywhere, at any angle.
  scattered:
    arena: {family_gate: 0, family_blocks: 1, blocks_min: 3, blocks_max: 4}
  # Two large blocks, 0.6-1.0 x 0.2-0.35 m, at any angle.
  large_rotated:
    arena: {family_gate: 0, family_blocks: 1, blocks_min: 2, blocks_max: 2,
            block_length_min: 0.6, block_length_max: 1.0,
            block_width_min: 0.2, block_width_max: 0.35}
  # The gate, with the boxes 0.9-1.2 m apart (centre to centre).
  boxes_close:
    arena: {min_box_distance: 0.9, max_box_distance: 1.2}
  # The gate, with the boxes 2.8-3.6 m apart: opposite ends of the field.
  far_corners:
    arena: {min_box_distance: 2.8, max_box_distance: 3.6}
  # The fixed fields of configs/layouts/paper.yaml (the paper's scene, its layouts 1 and 2).
  paper_layouts:
    layouts: layouts/paper.yaml
