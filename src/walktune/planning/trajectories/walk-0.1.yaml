# Speed ladder, iCub: 0.10 m/s: 0.6 s swing, 0.2 s double support, 0.17 m strides. The CoM advances half a stride per step,
# so the speed over the walking phase (first lift-off to last touch-down, half strides first and last) is
# (steps - 1) * stride / 2 / walking time. 20 s: the walk ends before 17 s, then the robot stands.
name: walk-0.1
description: "straight walk at 0.10 m/s (0.6 s swing, 0.2 s double support, 0.17 m strides)"
duration_s: 20.0
steps: 20
first_swing_foot: left
stride_m: 0.17
initial_double_support_s: 1.0
double_support_s: 0.2
swing_s: 0.6
swing_height_m: 0.03
path: {kind: straight}
arm_swing_rad: 0.0
