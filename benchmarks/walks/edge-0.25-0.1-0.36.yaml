# An edge gait for benchmarks/robust_tuning.py: 0.25 s swing, 0.1 s double support, 0.36 m strides, about 0.51 m/s planned.
name: edge-0.25-0.1-0.36
description: "straight walk: 0.25 s swing, 0.1 s double support, 0.36 m strides"
duration_s: 20.0
steps: 42
first_swing_foot: left
stride_m: 0.36
initial_double_support_s: 1.0
double_support_s: 0.1
swing_s: 0.25
swing_height_m: 0.03
path: {kind: straight}
arm_swing_rad: 0.0
