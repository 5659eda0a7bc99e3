# The longest strides a trajectory takes, at a walking pace, iCub: 0.5 s swing, 0.4 s double support, 0.50 m
# strides (about 0.28 m/s). With the heading loop as first switched on the default gains fell at 12.9 s; with the
# two-stance loop (iCub's profile) they walk it and 14 of 20 held-out draws of the real robot's error model, and a
# robust `walktune tune --budget 150` finds gains that walk 17 (docs/robust.md, "Measured"). The README's tour moved
# on (now stride-0.48). The same gait as benchmarks/walks/edge-0.5-0.4-0.50.yaml.
name: stride-0.50
description: "straight walk with 0.50 m strides (0.5 s swing, 0.4 s double support, about 0.28 m/s)"
duration_s: 20.0
steps: 18
first_swing_foot: left
stride_m: 0.50
initial_double_support_s: 1.0
double_support_s: 0.4
swing_s: 0.5
swing_height_m: 0.03
path: {kind: straight}
arm_swing_rad: 0.0
