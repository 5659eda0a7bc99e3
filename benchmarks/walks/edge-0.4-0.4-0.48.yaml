# An edge gait for benchmarks/robust_tuning.py: 0.4 s swing, 0.4 s double support, 0.48 m strides (the envelope grid's).
name: edge-0.4-0.4-0.48
description: "straight walk: 0.4 s swing, 0.4 s double support, 0.48 m strides"
duration_s: 20.0
steps: 20
first_swing_foot: left
stride_m: 0.48
initial_double_support_s: 1.0
double_support_s: 0.4
swing_s: 0.4
swing_height_m: 0.03
path: {kind: straight}
arm_swing_rad: 0.0
