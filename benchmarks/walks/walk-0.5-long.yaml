# 0.50 m/s with 0.36 m strides (0.3 s swing, 0.05 s double support): the issue's speed must (docs/envelope/stride-ceiling.md).
# iCub's default gains walk it 20 s at 0.505 m/s with toe-off (the iCub default since this change); with flat feet
# (toe_off_rad 0) they fall at 2.1 s.
name: walk-0.5-long
description: "straight walk at 0.50 m/s (0.3 s swing, 0.05 s double support, 0.36 m strides)"
duration_s: 20.0
steps: 45
first_swing_foot: left
stride_m: 0.36
initial_double_support_s: 1.0
double_support_s: 0.05
swing_s: 0.3
swing_height_m: 0.03
path: {kind: straight}
arm_swing_rad: 0.0
