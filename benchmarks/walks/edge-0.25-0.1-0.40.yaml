# An edge gait for benchmarks/robust_tuning.py: 0.25 s swing, 0.1 s double support, 0.40 m strides (the envelope grid's timing).
name: edge-0.25-0.1-0.40
description: "straight walk: 0.25 s swing, 0.1 s double support, 0.40 m strides"
duration_s: 20.0
steps: 46
first_swing_foot: left
stride_m: 0.40
initial_double_support_s: 1.0
double_support_s: 0.1
swing_s: 0.25
swing_height_m: 0.03
path: {kind: straight}
arm_swing_rad: 0.0
