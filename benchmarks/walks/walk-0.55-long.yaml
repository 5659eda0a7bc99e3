# 0.55 m/s with 0.37 m strides (0.3 s swing, 0.03 s double support): the issue's speed aim
# (docs/envelope/stride-ceiling.md). iCub's default gains walk it 20 s at 0.562 m/s with toe-off; an isolated
# gait at the edge: 0.04 s / 0.38 m and 0.05 s / 0.39 m fall (whole-body QP infeasible), flat feet fall at 2.1 s.
name: walk-0.55-long
description: "straight walk at 0.55 m/s (0.3 s swing, 0.03 s double support, 0.37 m strides)"
duration_s: 20.0
steps: 48
first_swing_foot: left
stride_m: 0.37
initial_double_support_s: 1.0
double_support_s: 0.03
swing_s: 0.3
swing_height_m: 0.03
path: {kind: straight}
arm_swing_rad: 0.0
