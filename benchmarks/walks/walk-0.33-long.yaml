# A held-out gait for benchmarks/held_out.py: 0.33 m/s with longer steps than any task walks (0.4 s
# swing, 0.1 s double support, 0.32 m strides). The default gains fall at 6.4 s; 3 of 40 random gain
# vectors walk it 20 s.
name: walk-0.33-long
description: "straight walk at 0.33 m/s (0.4 s swing, 0.1 s double support, 0.32 m strides)"
duration_s: 20.0
steps: 32
first_swing_foot: left
stride_m: 0.32
initial_double_support_s: 1.0
double_support_s: 0.1
swing_s: 0.4
swing_height_m: 0.03
path: {kind: straight}
arm_swing_rad: 0.0
