# The longest strides a trajectory takes, at a walking pace, iCub: 0.5 s swing, 0.4 s double support, 0.50 m
# strides (about 0.28 m/s). With the heading loop (iCub's profile) the default gains fall at 12.9 s in the nominal
# simulator and walk 9 of 20 draws of the real robot's error model; a robust `walktune tune --budget 150` finds
# gains that walk 18 of 20 held-out draws (docs/robust.md, "Measured"): the README's tour. The same gait as
# benchmarks/walks/edge-0.5-0.4-0.50.yaml.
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
