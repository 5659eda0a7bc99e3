# Long strides at a walking pace, iCub: 0.4 s swing, 0.4 s double support, 0.40 m strides (about 0.25 m/s).
# Before the QP bounded joint positions the default gains fell on 9-11 of 20 draws of the real robot's
# error model (`--perturb real`) and a robust `walktune tune --budget 150` found gains that walk 17 of 20 held-out
# draws; then the defaults walked 19 of 20 (docs/robust.md, "Measured"). The README's tour moved on (now stride-0.48).
# The same gait as benchmarks/walks/edge-0.4-0.4-0.40.yaml.
name: stride-0.40
description: "straight walk with 0.40 m strides (0.4 s swing, 0.4 s double support, about 0.25 m/s)"
duration_s: 20.0
steps: 19
first_swing_foot: left
stride_m: 0.40
initial_double_support_s: 1.0
double_support_s: 0.4
swing_s: 0.4
swing_height_m: 0.03
path: {kind: straight}
arm_swing_rad: 0.0
