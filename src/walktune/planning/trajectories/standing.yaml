name: standing
description: standing still for the whole duration
duration_s: 20.0
steps: 0
first_swing_foot: left
stride_m: 0.0
initial_double_support_s: 1.0
double_support_s: 1.0
swing_s: 1.0
swing_height_m: 0.0
path: {kind: straight}
arm_swing_rad: 0.0
