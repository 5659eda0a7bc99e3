# The paper's nominal forward walk (t* = 20 s), scaled to iCub: 8 steps, 1 s swing, 1 s double support,
# strides of 0.10 m (half strides first and last), swing height 0.03 m, then standing until 20 s.
name: forward
description: straight forward walk, 8 steps, 0.35 m
duration_s: 20.0
steps: 8
first_swing_foot: left
stride_m: 0.10
initial_double_support_s: 1.0
double_support_s: 1.0
swing_s: 1.0
swing_height_m: 0.03
path: {kind: straight}
arm_swing_rad: 0.0
