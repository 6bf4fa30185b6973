# The paper's fixed fields (docs/ARENA.md, "Layout files"). Metres from the field's lower-left
# corner (the default 4 m x 3 m field); angles in degrees; size is [length, width].
#
# paper: the scenario of Figs 1-2. The robots hold the medium box (0.85 x 0.43) on the left, put
# it down, and re-form around the small box (0.58 x 0.43) on the right, through the 0.90 m gate
# between two 0.30 x 0.15 obstacles in the middle.
paper:
  boxes:
    - {size: [0.85, 0.43], center: [0.90, 1.50], angle_deg: 0}
    - {size: [0.58, 0.43], center: [3.10, 1.50], angle_deg: 0}
  obstacles:
    - {size: [0.30, 0.15], center: [2.00, 0.90], angle_deg: 90}
    - {size: [0.30, 0.15], center: [2.00, 2.10], angle_deg: 90}

# layout1: in the spirit of Fig. 30. The start box is turned and low on the left, the target box
# high on the right and turned the other way, and the 0.90 m gate's axis is diagonal.
layout1:
  boxes:
    - {size: [0.85, 0.43], center: [0.95, 1.00], angle_deg: 20}
    - {size: [0.58, 0.43], center: [3.05, 2.10], angle_deg: -15}
  obstacles:
    - {size: [0.30, 0.15], center: [1.63, 2.02], angle_deg: 135}
    - {size: [0.30, 0.15], center: [2.47, 1.18], angle_deg: 135}

# layout2: in the spirit of Fig. 31. The robots start high on the left, re-form around a box low
# on the right turned 30 degrees, and pass a 0.90 m gate at 60 degrees.
layout2:
  boxes:
    - {size: [0.85, 0.43], center: [1.00, 2.20], angle_deg: -10}
    - {size: [0.58, 0.43], center: [3.00, 0.90], angle_deg: 30}
  obstacles:
    - {size: [0.30, 0.15], center: [1.70, 1.03], angle_deg: 60}
    - {size: [0.30, 0.15], center: [2.30, 2.07], angle_deg: 60}
