# The paper's validation walk: a parabolic path with swinging arms (held out from tuning).
name: curved
description: parabolic path (0.35 m forward, 0.08 m sideways) with swinging arms
duration_s: 20.0
steps: 8
first_swing_foot: left
stride_m: 0.10
initial_double_support_s: 1.0
double_support_s: 1.0
swing_s: 1.0
swing_height_m: 0.03
path: {kind: parabola, lateral_m: 0.08}
arm_swing_rad: 0.15
