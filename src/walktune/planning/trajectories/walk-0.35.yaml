# Speed ladder, iCub: 0.35 m/s (the real iCub's 0.34): 0.4 s swing, 0.1 s double support, 0.36 m strides. The CoM advances half a stride per step,
# so the speed over the walking phase (first lift-off to last touch-down, half strides first and last) is
# (steps - 1) * stride / 2 / walking time. 20 s: the walk ends before 17 s, then the robot stands.
name: walk-0.35
description: "straight walk at 0.35 m/s (the real iCub's 0.34), 0.4 s swing, 0.1 s double support, 0.36 m strides"
duration_s: 20.0
steps: 32
first_swing_foot: left
stride_m: 0.36
initial_double_support_s: 1.0
double_support_s: 0.1
swing_s: 0.4
swing_height_m: 0.03
path: {kind: straight}
arm_swing_rad: 0.0
