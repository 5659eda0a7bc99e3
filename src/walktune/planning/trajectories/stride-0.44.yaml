# Long strides at a walking pace, iCub: 0.6 s swing, 0.2 s double support, 0.44 m strides (about 0.27 m/s): beyond
# the default gains' envelope since the QP bounds joint positions and toe-off waits for the landing foot. The
# default gains fall at 8.4 s in the nominal simulator and walk 2 of 20 draws of the real robot's error model;
# a robust `walktune tune --budget 150` finds gains that walk 20 of 20 held-out draws (docs/robust.md,
# "Measured"): the README's tour. The same gait as benchmarks/walks/edge-0.6-0.2-0.44.yaml.
name: stride-0.44
description: "straight walk with 0.44 m strides (0.6 s swing, 0.2 s double support, about 0.27 m/s)"
duration_s: 20.0
steps: 20
first_swing_foot: left
stride_m: 0.44
initial_double_support_s: 1.0
double_support_s: 0.2
swing_s: 0.6
swing_height_m: 0.03
path: {kind: straight}
arm_swing_rad: 0.0
