# Long strides with long double supports, iCub: 0.4 s swing, 0.6 s double support, 0.48 m strides (about 0.24 m/s).
# The default gains walk it in the nominal simulator and 9 of 20 draws of the real robot's error model; a robust
# `walktune tune --budget 150` finds gains that walk 19 of 20 held-out draws (docs/robust.md, "Measured"). The same
# gait as benchmarks/walks/edge-0.4-0.6-0.48.yaml.
name: stride-0.48
description: "straight walk with 0.48 m strides (0.4 s swing, 0.6 s double support, about 0.24 m/s)"
duration_s: 20.0
steps: 16
first_swing_foot: left
stride_m: 0.48
initial_double_support_s: 1.0
double_support_s: 0.6
swing_s: 0.4
swing_height_m: 0.03
path: {kind: straight}
arm_swing_rad: 0.0
