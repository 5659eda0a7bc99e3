# Speed ladder, iCub: 0.4 m/s: 0.3 s swing, 0.1 s double support, 0.32 m strides (walk-0.35's cadence with
# longer strides: the fastest gait of the envelope grid that a shipped gain set walks, icub-walk-0.3 at
# 0.394 m/s; the default gains fall at 3.5 s). The CoM advances half a stride per step, so the speed over the
# walking phase (first lift-off to last touch-down, half strides first and last) is
# (steps - 1) * stride / 2 / walking time = 39 * 0.32 / 2 / 15.9 s = 0.392 m/s. 20 s: the walk ends before
# 17 s, then the robot stands.
name: walk-0.4
description: "straight walk at 0.4 m/s (0.3 s swing, 0.1 s double support, 0.32 m strides)"
duration_s: 20.0
steps: 40
first_swing_foot: left
stride_m: 0.32
initial_double_support_s: 1.0
double_support_s: 0.1
swing_s: 0.3
swing_height_m: 0.03
path: {kind: straight}
arm_swing_rad: 0.0
