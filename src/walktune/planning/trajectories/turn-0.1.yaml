# Speed ladder, iCub: a turning walk at 0.10 m/s (the walk-0.1 gait on a parabola that bends 0.5 m to the
# left over 1.6 m, ending 32 degrees off its start heading).
name: turn-0.1
description: "turning walk at 0.10 m/s (0.6 s swing, 0.2 s double support, 0.17 m strides), 32 degrees left"
duration_s: 20.0
steps: 20
first_swing_foot: left
stride_m: 0.17
initial_double_support_s: 1.0
double_support_s: 0.2
swing_s: 0.6
swing_height_m: 0.03
path: {kind: parabola, lateral_m: 0.5}
arm_swing_rad: 0.0
