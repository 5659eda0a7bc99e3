# Long strides with short double supports, iCub: 0.5 s swing, 0.05 s double support, 0.50 m strides (about
# 0.45 m/s). The default gains fall in the nominal simulator (at 7.1 s) and walk 3 of 20 held-out draws of the real
# robot's error model; a robust `walktune tune --budget 150` finds gains that walk 18 of those 20 (docs/robust.md,
# "Measured", short double supports): the README's tour. The same gait as benchmarks/walks/edge-0.5-0.05-0.50.yaml.
name: short-ds-0.50
description: "straight walk with 0.50 m strides and short double supports (0.5 s swing, 0.05 s double support, about 0.45 m/s)"
duration_s: 20.0
steps: 29
first_swing_foot: left
stride_m: 0.50
initial_double_support_s: 1.0
double_support_s: 0.05
swing_s: 0.5
swing_height_m: 0.03
path: {kind: straight}
arm_swing_rad: 0.0
