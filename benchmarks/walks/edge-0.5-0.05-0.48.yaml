# An edge gait for benchmarks/robust_tuning.py: 0.5 s swing, 0.05 s double support, 0.48 m strides (a short double support at a moderate speed).
name: edge-0.5-0.05-0.48
description: "straight walk: 0.5 s swing, 0.05 s double support, 0.48 m strides"
duration_s: 20.0
steps: 29
first_swing_foot: left
stride_m: 0.48
initial_double_support_s: 1.0
double_support_s: 0.05
swing_s: 0.5
swing_height_m: 0.03
path: {kind: straight}
arm_swing_rad: 0.0
