# An edge gait for benchmarks/robust_tuning.py: 0.3 s swing, 0.05 s double support, 0.44 m strides (the envelope grid's timing).
name: edge-0.3-0.05-0.44
description: "straight walk: 0.3 s swing, 0.05 s double support, 0.44 m strides"
duration_s: 20.0
steps: 45
first_swing_foot: left
stride_m: 0.44
initial_double_support_s: 1.0
double_support_s: 0.05
swing_s: 0.3
swing_height_m: 0.03
path: {kind: straight}
arm_swing_rad: 0.0
