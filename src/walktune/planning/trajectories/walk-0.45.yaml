# Speed ladder, iCub: 0.45 m/s with long strides: 0.3 s swing, 0.1 s double support, 0.38 m strides
# (planned (37 - 1) * 0.38 / 2 / 14.7 s = 0.47 m/s over the walking phase). The default gains walk it (0.473 m/s
# measured) and 20 of 20 draws of the real robot's error model (`--perturb real`) since the swing foot moves over
# 90 % of its swing; before, its hips ran out of speed. 20 s: the walk ends before 17 s, then the robot stands.
name: walk-0.45
description: "straight walk at 0.45 m/s (0.3 s swing, 0.1 s double support, 0.38 m strides)"
duration_s: 20.0
steps: 37
first_swing_foot: left
stride_m: 0.38
initial_double_support_s: 1.0
double_support_s: 0.1
swing_s: 0.3
swing_height_m: 0.03
path: {kind: straight}
arm_swing_rad: 0.0
